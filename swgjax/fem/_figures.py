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


def study_figures(study) -> dict[str, Figure]:
    """{"fem_backlash", "fem_backlash_error", "fem_fields"}: clearances, errors, fields."""
    return {"fem_backlash": clearance_figure(study), "fem_backlash_error": error_figure(study), "fem_fields": fields_figure(study)}


def clearance_figure(study) -> Figure:
    """j₊ and j₋ [µm] of every method and of the FEM (nonlinear tip and min, linear tip)."""
    fem, lin = study.fem["nonlinear"], study.fem["linear"]
    curves = [(n, r.phi, r.j_plus, r.j_minus, "o-", {"ms": 3, "lw": 1}) for n, r in study.methods.items()]
    curves += [
        ("FEM nonlinear, tip", fem.phi, fem.j_plus, fem.j_minus, "k-", {"lw": 2}),
        ("FEM nonlinear, min", fem.phi, fem.j_plus_min, fem.j_minus_min, "k--", {"lw": 1.5}),
        ("FEM linear, tip", lin.phi, lin.j_plus, lin.j_minus, "k:", {"lw": 1.5}),
    ]
    fig, axes = panels(1, 2, (12, 4.8))
    flank_panels(axes[0], curves)
    figure_legend(fig)
    return fig


def error_figure(study) -> Figure:
    """j_method − j_FEM [µm] per flank, each method against the nonlinear FEM of its own metric."""
    fem = study.fem["nonlinear"]
    curves = []
    for n, r in study.methods.items():
        suffix = "" if OWN_FEM_METRIC[n] == "tip" else "_min"
        jp, jm = (getattr(r, j) - getattr(fem, j + suffix) for j in ("j_plus", "j_minus"))
        curves.append((f"{n} vs FEM {OWN_FEM_METRIC[n]}", r.phi, jp, jm, "o-", {"ms": 3}))
    fig, axes = panels(1, 2, (12, 4.6))
    flank_panels(axes[0], curves, "$j_{method} - j_{FEM}$ [µm]", ("$j_+$ error", "$j_-$ error"))
    figure_legend(fig)
    return fig


def fields_figure(study) -> Figure:
    """Neutral-layer fields of three methods and the FEM (top) and theory − FEM (bottom)."""
    fem = study.fem["nonlinear"]
    deg = np.degrees(fem.phi)
    fig, axes = panels(2, len(FIELDS), (18, 7.5))
    for col, (field, scale, name, unit) in enumerate(FIELDS):
        base = fem.phi if field == "phi1" else 0.0
        top, bottom = axes[:, col]
        for n in FIELD_METHODS:
            t = getattr(study.methods[n], field)
            top.plot(deg, (t - base) * scale, "-", label=n)
            bottom.plot(deg, (t - getattr(fem, field)) * scale, "o-", ms=3, label=n)
        top.plot(deg, (getattr(fem, field) - base) * scale, "k.", label="FEM nonlinear")
        finish(top, PHI, f"{name} [{unit}]", name, zero=False)
        finish(bottom, PHI, f"{name}: theory − FEM [{unit}]")
    figure_legend(fig)
    return fig
