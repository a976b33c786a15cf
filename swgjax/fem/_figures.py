"""Figures of the theory-vs-FEM study (:class:`swgjax.fem.Study`), built without pyplot."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..figures import PHI, UM, figure_legend, finish, flank_panels, panels
from ._study import OWN_FEM_METRIC

FIELDS = (
    ("w", UM, "$w$", "µm"),
    ("v", UM, "$v$", "µm"),
    ("theta_v", 1.0, r"$\theta_v$", "rad"),
    ("phi1", 1.0, r"$\varphi_1 - \varphi$", "rad"),
    ("mu", 1.0, r"$\mu$", "rad"),
)
"""(ToothResults field, scale, name, unit) of the neutral-layer panels; φ_1 is shown as φ_1 − φ."""
FIELD_METHODS = ("displacement", "arclength", "shen")


MODEL_STYLE = ({"color": "k", "fmt": "o-"}, {"color": "tab:brown", "fmt": "x--"})
"""Per support model (in the order given): the FEM's colour, the error curves' marker and line."""


def study_figures(*studies) -> dict[str, Figure]:
    """{"fem_backlash", "fem_backlash_error", "fem_fields"}: clearances, errors, fields of
    one :class:`~swgjax.fem.Study` per support model (same design and mesh)."""
    return {
        "fem_backlash": clearance_figure(*studies),
        "fem_backlash_error": error_figure(*studies),
        "fem_fields": fields_figure(*studies),
    }


def clearance_figure(*studies) -> Figure:
    """j₊ and j₋ [µm] of every method and, per support model, of the FEM (nonlinear tip
    and min, linear tip)."""
    curves = [(n, r.phi, r.j_plus, r.j_minus, "o-", {"ms": 3, "lw": 1}) for n, r in studies[0].methods.items()]
    for study, style in zip(studies, MODEL_STYLE):
        fem, lin, c = study.fem["nonlinear"], study.fem["linear"], style["color"]
        curves += [
            (f"FEM {study.support}, nonlinear, tip", fem.phi, fem.j_plus, fem.j_minus, "-", {"lw": 2, "color": c}),
            (f"FEM {study.support}, nonlinear, min", fem.phi, fem.j_plus_min, fem.j_minus_min, "--", {"lw": 1.5, "color": c}),
            (f"FEM {study.support}, linear, tip", lin.phi, lin.j_plus, lin.j_minus, ":", {"lw": 1.5, "color": c}),
        ]
    fig, axes = panels(1, 2, (12, 4.8 + 0.3 * len(studies)))
    flank_panels(axes[0], curves)
    figure_legend(fig)
    return fig


def error_figure(*studies) -> Figure:
    """j_method − j_FEM [µm] per flank, each method against the nonlinear FEM of its own
    metric, per support model (marker and line style)."""
    curves = []
    for study, style in zip(studies, MODEL_STYLE):
        fem = study.fem["nonlinear"]
        for i, (n, r) in enumerate(study.methods.items()):
            suffix = "" if OWN_FEM_METRIC[n] == "tip" else "_min"
            jp, jm = (getattr(r, j) - getattr(fem, j + suffix) for j in ("j_plus", "j_minus"))
            label = f"{n} vs FEM {study.support} {OWN_FEM_METRIC[n]}"
            curves.append((label, r.phi, jp, jm, style["fmt"], {"ms": 3, "color": f"C{i}"}))
    fig, axes = panels(1, 2, (12, 4.6 + 0.3 * len(studies)))
    flank_panels(axes[0], curves, "$j_{method} - j_{FEM}$ [µm]", ("$j_+$ error", "$j_-$ error"))
    figure_legend(fig)
    return fig


def fields_figure(*studies) -> Figure:
    """Neutral-layer fields of three methods and, per support model, of the nonlinear FEM
    (top) and theory − FEM (bottom; marker and line style per model)."""
    deg = np.degrees(studies[0].fem["nonlinear"].phi)
    fig, axes = panels(2, len(FIELDS), (18, 7.5 + 0.3 * len(studies)))
    for col, (field, scale, name, unit) in enumerate(FIELDS):
        base = studies[0].fem["nonlinear"].phi if field == "phi1" else 0.0
        top, bottom = axes[:, col]
        for i, n in enumerate(FIELD_METHODS):
            t = getattr(studies[0].methods[n], field)
            top.plot(deg, (t - base) * scale, "-", color=f"C{i}", label=n)
        for study, style in zip(studies, MODEL_STYLE):
            fem = study.fem["nonlinear"]
            top.plot(deg, (getattr(fem, field) - base) * scale, ".", color=style["color"], label=f"FEM {study.support}, nonlinear")
            for i, n in enumerate(FIELD_METHODS):
                d = getattr(study.methods[n], field) - getattr(fem, field)
                bottom.plot(deg, d * scale, style["fmt"], color=f"C{i}", ms=3, label=f"{n} − FEM {study.support}")
        finish(top, PHI, f"{name} [{unit}]", name, zero=False)
        finish(bottom, PHI, f"{name}: theory − FEM [{unit}]")
    # one legend for both rows: the top row's curves, then the bottom row's
    handles, labels = (sum(p, []) for p in zip(*(a.get_legend_handles_labels() for a in axes[:, 0])))
    fig.legend(handles, labels, loc="outside lower center", ncols=min(5, len(labels)), frameon=False)
    return fig
