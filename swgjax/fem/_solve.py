"""The linear and nonlinear solves of the FE system (formulation §7).

The unknowns, supports and residual are those of :mod:`swgjax.fem._system`. Newton on
F(z) = 0 with the sparse tangent ∂F/∂z factorized by SuperLU (``scipy.sparse.linalg``,
chosen by measurement against KLU, UMFPACK and PARDISO: ``benchmarks/bench_fem_solvers.py``);
the linear solve is one such step of the small-strain system.

Nonlinear convergence: the relative residual is ‖F_free‖ / F_scale over the force rows,
with F_scale = ‖(f_e)_e‖, the Euclidean norm of all element internal-force vectors
stacked (before assembly) at the current iterate. Unlike the reactions alone it does not
cancel, so the target 1e-10 is meaningful: the floor, set by the conditioning of the
thin ring's stiffness (SuperLU's solve) and the round-off of the assembled forces, is
measured at ≈ 3e-12. The prescribed rows and the support equation are linear, exact
after the first step.
"""

from __future__ import annotations

import time
from typing import Callable, NamedTuple

import jax.numpy as jnp
import numpy as np
import scipy.sparse.linalg as spla

from .._units import integer, number
from ._mesh import node_coordinates
from ._system import PATCH_HALF_WIDTH, State, check_support, fe_system, free_rows, state, tangent, to_global


PERMUTATION = "MMD_AT_PLUS_A"
"""SuperLU's column ordering: 33–42 % less fill than its default COLAMD on this system
(``benchmarks/bench_fem_solvers.py``), same residuals."""


class Material(NamedTuple):
    """Linear elastic FS material; with displacement loading u does not depend on E."""

    E: float = 206000.0  # Young's modulus, MPa (N/mm²)
    nu: float = 0.3  # Poisson's ratio

    def validate(self) -> None:
        if not self.E > 0:
            raise ValueError(f"E={self.E} is invalid: allowed is E > 0 MPa")
        if not -1 < self.nu < 0.5:
            raise ValueError(f"nu={self.nu} is invalid: allowed is -1 < nu < 0.5")


class Step(NamedTuple):
    """One Newton iterate of the history."""

    load: float  # load factor λ of the prescribed displacements, 0 < λ ≤ 1
    iteration: int  # Newton iteration within the load step (0 = after the predictor)
    residual: float  # ‖R_free‖ / F_scale
    force_scale: float  # F_scale, N


class Solution(NamedTuple):
    """Nodal displacements and how they were obtained."""

    u: np.ndarray  # (N, 2) displacements in S_w, mm
    nonlinear: bool
    history: tuple  # tuple[Step, ...]; the linear solve has one entry
    timings: dict  # seconds: "assembly", "solve", "total"
    support: str  # "rollers" or "surface"
    scale: float  # s: the prescribed inner-surface values are s·w(Θ) (1 for surface)
    z: np.ndarray  # (2N + 1,) converged unknowns (local dofs q, then s)


class ConvergenceError(RuntimeError):
    """Newton did not reach the tolerance; ``history`` holds every iterate."""

    def __init__(self, message, history):
        super().__init__(message + "\n" + format_history(history))
        self.history = tuple(history)


def format_history(history) -> str:
    return "\n".join(
        f"  load {s.load:.3f} iteration {s.iteration:2d}: relative residual {s.residual:.3e} "
        f"(F_scale {s.force_scale:.4e} N)"
        for s in history
    )


def _report(progress, message):
    if progress is not None:
        progress(message)


def _displacements(system, design, z):
    return np.asarray(to_global(jnp.asarray(z[:-1]), node_coordinates(design, system.recipe, np), system))


def solve_linear(
    mesh,
    design,
    material: Material = Material(),
    *,
    support: str | None = None,
    patch_half_width: float = PATCH_HALF_WIDTH,
    progress: Callable | None = None,
) -> Solution:
    """Small-strain solve with ``support`` (default: rollers for roller generators,
    surface for the cam) and the rollers' patch half-width (rad). ``progress(str)``
    receives status lines."""
    return _solve(mesh, design, material, support, patch_half_width, False, 1, 1e-10, 1, progress)


def solve_nonlinear(
    mesh,
    design,
    material: Material = Material(),
    *,
    support: str | None = None,
    patch_half_width: float = PATCH_HALF_WIDTH,
    steps: int = 2,
    tol: float = 1e-10,
    max_iterations: int = 20,
    progress: Callable | None = None,
) -> Solution:
    """Total-Lagrangian St Venant–Kirchhoff solve by Newton with ``steps`` load steps.

    ``support`` and ``patch_half_width`` (rad) as for :func:`solve_linear`. Each load
    step raises the load factor to λ = i/steps (the prescribed values, or the rollers'
    w0), takes a tangent predictor, then Newton iterations until
    ‖F_free‖/F_scale ≤ ``tol`` (see module docstring). Raises :class:`ConvergenceError`
    with the full history if a step needs more than ``max_iterations``.
    """
    integer("steps", steps)
    number("tol", tol, low=0.0, low_open=True)
    integer("max_iterations", max_iterations)
    return _solve(mesh, design, material, support, patch_half_width, True, steps, tol, max_iterations, progress)


def _solve(mesh, design, material, support, patch_half_width, nonlinear, steps, tol, max_iterations, progress) -> Solution:
    material.validate()
    support = check_support(design, support)
    t0 = time.perf_counter()
    system = fe_system(mesh, support, patch_half_width)
    z, history, timings = newton(system, design, material, nonlinear, steps, tol, max_iterations, progress)
    timings["total"] = time.perf_counter() - t0
    return Solution(_displacements(system, design, z), nonlinear, history, timings, support, float(z[-1]), z)


def newton(system, design, material, nonlinear: bool, steps: int, tol: float, max_iterations: int, progress=None):
    """(z, history, timings) of Newton on F(z) = 0 for the :class:`System` ``system``.

    One step for the linear model (exact); ``steps`` load steps for the nonlinear one.
    """
    name = "nonlinear" if nonlinear else "linear"
    _report(progress, f"{name}: {len(system.elements)} elements, {system.n} unknowns, {system.support} support")
    z = np.zeros(system.n)
    history: list[Step] = []
    t_asm = t_sol = 0.0
    for i in range(1, steps + 1):
        load = i / steps
        iteration = 0
        while True:
            ta = time.perf_counter()
            st: State = state(z, design, system, material, nonlinear, load)
            tb = time.perf_counter()
            t_asm += tb - ta
            if iteration > 0:
                rel = float(np.linalg.norm(st.F[free_rows(st, system)])) / st.scale
                history.append(Step(load, iteration - 1, rel, st.scale))
                _report(progress, f"{name}: load {load:.3f} iteration {iteration - 1}: relative residual {rel:.3e}")
                if rel <= tol or not nonlinear:
                    break
                if iteration > max_iterations:
                    raise ConvergenceError(
                        f"Newton did not reach the relative residual {tol:.1e} in {max_iterations} "
                        f"iterations at load {load:.3f}",
                        history,
                    )
            J = tangent(st, system, material)
            tc = time.perf_counter()
            t_asm += tc - tb
            z = z - spla.splu(J, permc_spec=PERMUTATION).solve(st.F)
            t_sol += time.perf_counter() - tc
            iteration += 1
    return z, tuple(history), {"assembly": t_asm, "solve": t_sol}
