"""Boundary conditions (formulation §7) and the linear and nonlinear solves.

Boundary conditions, in the frame S_w (Θ from +y toward +x):

- inner surface r = r_in: u·e_r(Θ) = w(Θ) from ``swgjax.displacement(design, Θ).w``, the
  tangential component u·e_θ free, with e_r = (sin Θ, cos Θ), e_θ = (cos Θ, −sin Θ);
- Θ = 0 (x = 0): u_x = 0; Θ = π/2 (y = 0): u_y = 0.

The radial condition is imposed by a local rotation: the dofs of every inner-surface node
are (u·e_r, u·e_θ), u = T q with T orthogonal and block diagonal, and the prescribed local
dofs are eliminated (K_q = Tᵀ K T, only free rows are solved). On the two inner corner
nodes u·e_θ = ∓u_x or u_y, so symmetry fixes that local dof.

Nonlinear convergence: the relative residual is ‖R_free‖ / F_scale with
F_scale = ‖(f_e)_e‖, the Euclidean norm of all element internal-force vectors stacked
(before assembly) at the current iterate. Unlike the reactions alone it does not cancel,
so round-off sits near 1e-15 of it and the target 1e-10 is meaningful.
"""

from __future__ import annotations

import time
from typing import Callable, NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._wave_generator import displacement
from .._units import integer, number
from ._assembly import assemble, assembler, element_state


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


class Constraints(NamedTuple):
    """Local-frame transform and prescribed local dofs."""

    T: sp.csr_matrix  # (2N, 2N) u = T q
    fixed: np.ndarray  # prescribed local dof indices
    values: np.ndarray  # their values at full load, mm
    free: np.ndarray  # the other local dofs


def constraints(mesh, design) -> Constraints:
    """The §7 boundary conditions of ``mesh`` for ``design``'s wave generator."""
    n = len(mesh.nodes)
    inner = np.asarray(mesh.inner)
    theta = np.arctan2(mesh.nodes[inner, 0], mesh.nodes[inner, 1])
    c, s = np.cos(theta), np.sin(theta)
    # Columns (e_r, e_θ) for the inner nodes; identity elsewhere.
    rows = np.concatenate([2 * inner, 2 * inner, 2 * inner + 1, 2 * inner + 1])
    cols = np.concatenate([2 * inner, 2 * inner + 1, 2 * inner, 2 * inner + 1])
    vals = np.concatenate([s, c, c, -s])
    other = np.setdiff1d(np.arange(2 * n), np.concatenate([2 * inner, 2 * inner + 1]))
    T = sp.csr_matrix(
        (np.concatenate([vals, np.ones(len(other))]), (np.concatenate([rows, other]), np.concatenate([cols, other]))),
        shape=(2 * n, 2 * n),
    )
    w = np.asarray(displacement(design, theta, xp=np).w, float)
    on_inner = np.zeros(n, bool)
    on_inner[inner] = True
    sym_x, sym_y = np.asarray(mesh.sym_x), np.asarray(mesh.sym_y)
    # Symmetry: u_x (local 0) off the inner surface; u·e_θ (local 1) on it.
    fixed = np.concatenate([2 * inner, 2 * sym_x + on_inner[sym_x], 2 * sym_y + 1])
    values = np.concatenate([w, np.zeros(len(sym_x) + len(sym_y))])
    fixed, first = np.unique(fixed, return_index=True)
    return Constraints(T, fixed, values[first], np.setdiff1d(np.arange(2 * n), fixed))


def _report(progress, message):
    if progress is not None:
        progress(message)


def _local_system(asm, con, u, material, nonlinear):
    fe, ke = element_state(asm, u, material, nonlinear)
    f, K = assemble(asm, fe, ke)
    Kq = (con.T.T @ K @ con.T).tocsr()
    return con.T.T @ f, Kq, float(np.linalg.norm(fe))


def solve_linear(mesh, design, material: Material = Material(), *, progress: Callable | None = None) -> Solution:
    """Small-strain solve: K_ff q_f = −K_fc q_c. ``progress(str)`` receives status lines."""
    material.validate()
    t0 = time.perf_counter()
    asm = assembler(mesh)
    con = constraints(mesh, design)
    n = len(mesh.nodes)
    _report(progress, f"linear: assembling {len(mesh.elements)} elements, {2 * n} dofs")
    _, Kq, _ = _local_system(asm, con, np.zeros((n, 2)), material, False)
    t1 = time.perf_counter()
    _report(progress, f"linear: assembly {t1 - t0:.2f} s; solving")
    q = np.zeros(2 * n)
    q[con.fixed] = con.values
    Kff = Kq[con.free][:, con.free]
    q[con.free] = spla.spsolve(Kff.tocsc(), -(Kq[con.free][:, con.fixed] @ con.values))
    u = (con.T @ q).reshape(n, 2)
    t2 = time.perf_counter()
    fe, _ = element_state(asm, u, material, False)
    r, scale = (con.T.T @ assemble(asm, fe, np.zeros((len(fe), 16, 16)))[0])[con.free], float(np.linalg.norm(fe))
    history = (Step(1.0, 0, float(np.linalg.norm(r)) / scale, scale),)
    _report(progress, f"linear: solve {t2 - t1:.2f} s, relative residual {history[0].residual:.2e}")
    return Solution(u, False, history, {"assembly": t1 - t0, "solve": t2 - t1, "total": t2 - t0})


def solve_nonlinear(
    mesh,
    design,
    material: Material = Material(),
    *,
    steps: int = 2,
    tol: float = 1e-10,
    max_iterations: int = 20,
    progress: Callable | None = None,
) -> Solution:
    """Total-Lagrangian St Venant–Kirchhoff solve by Newton with ``steps`` load steps.

    Each load step raises the prescribed displacements to λ = i/steps, takes a
    tangent predictor (the increment of the prescribed dofs times −K_fc), then Newton
    iterations until ‖R_free‖/F_scale ≤ ``tol`` (see module docstring). Raises
    :class:`ConvergenceError` with the full history if a step needs more than
    ``max_iterations``.
    """
    material.validate()
    integer("steps", steps)
    number("tol", tol, low=0.0, low_open=True)
    t0 = time.perf_counter()
    asm = assembler(mesh)
    con = constraints(mesh, design)
    n = len(mesh.nodes)
    free, fixed = con.free, con.fixed
    q = np.zeros(2 * n)
    history = []
    t_asm = t_sol = 0.0
    for i in range(1, steps + 1):
        load = i / steps
        iteration = 0
        while True:
            ta = time.perf_counter()
            rq, Kq, scale = _local_system(asm, con, (con.T @ q).reshape(n, 2), material, True)
            tb = time.perf_counter()
            t_asm += tb - ta
            d_fixed = load * con.values - q[fixed]
            if iteration > 0:
                rel = float(np.linalg.norm(rq[free])) / scale
                history.append(Step(load, iteration - 1, rel, scale))
                _report(progress, f"nonlinear: load {load:.3f} iteration {iteration - 1}: relative residual {rel:.3e}")
                if rel <= tol:
                    break
                if iteration > max_iterations:
                    raise ConvergenceError(
                        f"Newton did not reach the relative residual {tol:.1e} in {max_iterations} "
                        f"iterations at load {load:.3f}",
                        history,
                    )
            Kff = Kq[free][:, free].tocsc()
            rhs = -rq[free] - Kq[free][:, fixed] @ d_fixed
            q[free] += spla.spsolve(Kff, rhs)
            q[fixed] += d_fixed
            t_sol += time.perf_counter() - tb
            iteration += 1
    u = (con.T @ q).reshape(n, 2)
    total = time.perf_counter() - t0
    return Solution(u, True, tuple(history), {"assembly": t_asm, "solve": t_sol, "total": total})
