"""The review at a glance: one figure (built without pyplot, :mod:`swgjax.figures`)."""

from __future__ import annotations

import textwrap

import numpy as np
from matplotlib.figure import Figure

from ..figures import FLANKS, PHI, finish, panels
from ._report import LABELS
from ._review import Review

COLOURS = {True: "tab:green", False: "tab:red", None: "0.5"}


def _values(xs) -> np.ndarray:
    return np.array([np.nan if x is None else x for x in xs], dtype=float)


def _quarter(phi, j_plus, j_minus):
    """FE teeth of the half ring seen on the quarter: φ < 0 mirrored to −φ with the
    flanks swapped (φ → −φ mirrors the gear). Returns (φ deg, j₊ µm, j₋ µm) arrays."""
    phi, jp, jm = np.asarray(phi, float), _values(j_plus), _values(j_minus)
    neg = phi < 0
    return np.where(neg, -phi, phi), np.where(neg, jm, jp), np.where(neg, jp, jm)


def review_figure(r: Review) -> Figure:
    """j₊ and j₋ (µm) against φ by the analytic model over the cycle, at the tooth angles
    and by the FE at each offset (its half ring seen on the quarter); the as-built worst
    clearance over the full cycle; and the verdicts, each PASS/FAIL with its figure."""
    fig, axes = panels(2, 2, (13, 9))
    teeth, cycle, fe = r.verdict("analytic, tooth"), r.verdict("analytic, every"), r.verdict("FE")
    fe_curves = [_quarter(*args) for args in zip(fe.data["phi_deg"], fe.data["j_plus_um"], fe.data["j_minus_um"])]
    for col, (ax, key, title) in enumerate(zip(axes[0], ("j_plus_um", "j_minus_um"), FLANKS)):
        line = _values(cycle.data[key])
        ax.plot(cycle.data["phi_deg"], line, "-", color="tab:blue", lw=1.2, label=f"analytic, {r.settings.positions} WG positions per pitch")
        ax.plot(teeth.data["phi_deg"], _values(teeth.data[key]), "o", color="tab:blue", ms=3.5, label="analytic, tooth angles")
        for k, curve in enumerate(fe_curves):
            offset = fe.data["offsets_deg"][k]
            ax.plot(curve[0], curve[1 + col], "s" if k == 0 else "^", mfc="none", ms=5, color=f"C{1 + k}", label=f"FE, offset {offset:.3f} deg")
        shown = np.concatenate([line, *(c[1 + col] for c in fe_curves)])
        shown = shown[np.isfinite(shown)]
        if shown.size:  # the contact region: 0 and the smallest clearance, at most 30 µm above it
            low = min(float(np.min(shown)), 0.0)
            high = min(float(np.max(shown)), max(float(np.min(shown)), 0.0) + 30.0)
            pad = 0.05 * max(high - low, 1.0)
            ax.set_ylim(low - pad, high + pad)
        engaged = np.asarray(cycle.data["phi_deg"])[np.isfinite(line)]
        ax.set_xlim(0.0, min(90.0, float(engaged.max()) + 3.0) if engaged.size else 90.0)
        finish(ax, PHI, "clearance [µm]", title)
    ax = axes[1][0]
    built = r.verdict("as built")
    if built.passed is None:
        ax.text(0.5, 0.5, "as built: not judged (no tolerances)", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
    else:
        worst = np.asarray(built.data["worst_um"])
        ax.hist(worst, bins=80, color="tab:blue", alpha=0.7)
        ax.axvline(0.0, color="k", lw=1.0)
        q = built.data["quantile_worst_um"]
        ax.axvline(q, color="tab:red", ls="--", lw=1.0, label=f"{built.data['p_max']:g}-quantile {q:+.2f} µm")
        ax.legend(fontsize=8)
        finish(ax, "worst clearance over the full mesh cycle [µm]", "as-built gears", f"{built.data['samples']} as-built gears", zero=False)
    ax = axes[1][1]
    ax.set_axis_off()
    ax.set_title("verdicts")
    texts = [_wrap(v.figure) for v in r.verdicts]
    steps = np.array([0.075 + 0.04 * (text.count("\n") + 1) for text in texts])
    y, steps = 1.0, steps * min(1.0, 1.0 / steps.sum())  # the gaps narrowed to fit the panel
    for v, text, step in zip(r.verdicts, texts, steps):
        ax.text(0.0, y, LABELS[v.passed], color=COLOURS[v.passed], weight="bold", transform=ax.transAxes, va="top", fontsize=10)
        ax.text(0.1, y, v.name, transform=ax.transAxes, va="top", fontsize=9, weight="bold")
        ax.text(0.1, y - 0.045, text, transform=ax.transAxes, va="top", fontsize=7.5)
        y -= step
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(6, len(labels)), frameon=False, fontsize=8)
    fig.suptitle(f"design review: {'PASS' if r.passed else 'FAIL'}", color=COLOURS[r.passed], weight="bold")
    return fig


def _wrap(text: str, width: int = 95) -> str:
    return "\n".join(textwrap.wrap(text, width))
