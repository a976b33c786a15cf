"""Figure of an optimization run: clearances before and after, and convergence (no pyplot)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from swgjax.figures import figure_legend, finish, flank_panels, panels

from ._verify import Verification
from ._result import Result


def optimization_figure(result: Result, before: Verification, after: Verification) -> Figure:
    """j₊, j₋ [µm] against φ before and after; objective − final and ‖∇_u f‖ per step (log).

    The objective is in the µm-based units of docs/optim.md; u are the unconstrained
    variables. Steps where the objective equals its final value are left out of the log plot.
    """
    fig, axes = panels(1, 4, (18, 4.6))
    curves = [
        (label, c.backlash.phi, c.backlash.j_plus, c.backlash.j_minus, fmt, {"ms": 3})
        for label, c, fmt in (("before", before, "o--"), ("after", after, "o-"))
    ]
    flank_panels(axes[0, :2], curves, titles=("$j_+$ (working flank)", "$j_-$"))
    steps = np.arange(1, len(result.history["objective"]) + 1)
    gap = np.asarray(result.history["objective"]) - result.objective  # ≥ 0; the objective may be < 0
    gap_ax, grad_ax = axes[0, 2:]
    gap_ax.semilogy(steps[gap > 0], gap[gap > 0], "C2.-")
    grad_ax.semilogy(steps, result.history["grad_norm"], "C3.-")
    finish(gap_ax, "step [-]", "objective − final [objective units]", "convergence: objective", zero=False)
    finish(grad_ax, "step [-]", r"$\|\nabla_u f\|$ [objective units]", "convergence: gradient norm", zero=False)
    figure_legend(fig, ncols=2)
    return fig
