"""One equilibrium of the contact FE at a hub rotation ψ (docs/contact.md §2).

Unknowns y = (q, ν, s, λ): the local nodal dofs q (2N) of :mod:`swgjax.fem._system`,
the cup's multiplier ν (:mod:`swgjax.contact._problem`), the support scale s and one
multiplier λ_j (N per mm of thickness) per candidate point. Equations:

- force rows: the FE's, minus the contact forces Σ_j λ_j ∂c_j/∂q (free rows; the
  prescribed, tie and symmetry rows as in the FE);
- the cup's row E·Σ W_i u_θ,i − (π E²/(k_t r_in))·ν = 0;
- the support row: the FE's scale gauge while the generator is put on (u·e_r = w0 at
  (r_m, 0)), s = s_0 after (the wave generator is rigid);
- contact: λ_j ≥ 0, c_j ≥ 0, λ_j c_j = 0 on the candidates (held fixed within a solve,
  then updated and solved again if the converged state has others).

Each iterate: the FE tangent with the cup (without the contact's curvature term
Σ λ_j ∂²c_j/∂q², with which the iterates cycle at the FS tip corners), the step without
contact forces, then the contact forces of the step from the linearized complementarity
problem on the candidates near contact, solved exactly (:func:`_lcp`). Converged when
‖R_free‖/F_scale ≤ tol and no candidate penetrates and no loaded point is open by more
than 1e-10 mm; a failure is a :class:`ConvergenceError` with the history.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import nnls

from ..fem._solve import PERMUTATION, ConvergenceError, Step
from ..fem._system import free_rows, state, tangent, to_global
from ._problem import PointData, Problem, cup_compliance, point_data

PENETRATION = 1e-10
"""mm: the largest penetration of a converged state (1e-4 µm is the requirement)."""

NEAR = 0.02
"""mm: candidate points with a clearance below this enter each step's complementarity problem."""


class Equilibrium(NamedTuple):
    """A converged state at hub rotation ψ."""

    psi: float  # rad
    q: np.ndarray  # (2N,) local dofs
    nu: float  # the cup's multiplier: its traction t = −E ν / r_in, N/mm²
    s: float  # support scale
    lam: np.ndarray  # (P,) multipliers, N per mm (0 off contact)
    active: np.ndarray  # (P,) bool
    points: PointData  # at the converged state
    u: np.ndarray  # (N, 2) displacements in the hub frame, mm
    history: tuple  # fem Step per iterate (its ``load`` field holds ψ, rad)
    iterations: int


def tie_matrix(system):
    n2 = system.n_dofs
    P = sp.identity(n2, format="csr")
    if system.rotation:
        P = P + sp.csr_matrix((system.sign, (system.master, system.slave)), shape=(n2, n2))
    return P


def _global(prob: Problem, q):
    """Nodal displacements (N, 2) of the local dofs (the inner nodes are polar)."""
    return np.asarray(to_global(jnp.asarray(q), jnp.asarray(prob.X), prob.system))


def _contact_gradient(prob: Problem, pd: PointData):
    """G = ∂c/∂q (2N × P), sparse (the flank nodes' local dofs are Cartesian)."""
    n2, P = prob.system.n_dofs, len(pd.c)
    dofs = (2 * prob.points.nodes[:, :, None] + np.arange(2)).reshape(P, 6)
    return sp.csr_matrix((pd.grad.ravel(), (dofs.ravel(), np.repeat(np.arange(P), 6))), shape=(n2, P))


def _lcp(M, b):
    """λ ≥ 0 with w = b + Mλ ≥ 0, λ·w = 0, for M symmetric positive semidefinite: the
    convex QP min ½λᵀMλ + bᵀλ over λ ≥ 0, as non-negative least squares (Lawson–Hanson,
    finite) on M = A ᵀA."""
    vals, vecs = np.linalg.eigh((M + M.T) / 2)
    keep = vals > vals.max(initial=0.0) * 1e-12
    A = np.sqrt(vals[keep])[:, None] * vecs[:, keep].T
    y = -(vecs[:, keep].T @ b) / np.sqrt(vals[keep])
    lam = nnls(A, y, maxiter=50 * len(b))[0]
    on = lam > 0  # the active set found; its multipliers to round-off: M_AA λ_A = −b_A
    exact = np.linalg.lstsq(M[np.ix_(on, on)], -b[on], rcond=None)[0]
    if np.all(exact > 0):
        lam[on] = exact
    return lam


def residual(prob: Problem, psi: float, q, nu: float, s: float, scale: float | None, load: float = 1.0):
    """(FE state, free-row mask (2N,), displacements (N, 2), :class:`PointData`, G = ∂c/∂q,
    the residual without the contact forces) at hub rotation ψ (rad); ``scale`` as for
    :func:`solve`."""
    c, system = prob.contact, prob.system
    n2 = system.n_dofs
    st = state(np.concatenate([q, [nu, s]]), prob.design, system, c.material, c.nonlinear, load, phase=psi)
    free = np.asarray(free_rows(st.mask, system))[:n2]
    u = _global(prob, q)
    pd = point_data(prob, u, psi)
    F0 = np.array(st.F)
    F0[n2] -= cup_compliance(prob) * nu  # the cup (the rotation gauge made compliant)
    if scale is not None:
        F0[-1] = c.material.E * (s - scale)
    return st, free, u, pd, _contact_gradient(prob, pd), F0


def factor(prob: Problem, st, scale: float | None):
    """The sparse LU of the tangent with the cup (and s held unless ``scale`` is None),
    without the contact's curvature term Σλ∂²c/∂q² (with it the iterates cycle at the FS
    tip corners)."""
    system, E = prob.system, prob.contact.material.E
    n2 = system.n_dofs
    J = tangent(st, system, prob.contact.material).tocsr()
    n = J.shape[0]
    J = J + sp.csr_matrix(([-cup_compliance(prob)], ([n2], [n2])), shape=(n, n))
    if scale is not None:  # the last row: E·(s − s_0)
        J = sp.diags(np.r_[np.ones(n - 1), 0.0]) @ J + sp.csr_matrix(([E], ([n - 1], [n - 1])), shape=(n, n))
    return spla.splu(J.tocsc(), permc_spec=PERMUTATION)


def condense(lu, free, tie, G):
    """(W, M): the response W = J⁻¹ [free·(tie·G); 0] (n × k) of the unknowns to unit
    forces along the gap gradients G (2N × k), and M = Gᵀ W[:2N] (k × k), the change of
    the k gaps per unit multipliers (the condensed compliance, mm per N/mm)."""
    n2 = G.shape[0]
    Gc = (sp.diags(free.astype(float)) @ tie @ G).toarray()
    W = lu.solve(np.vstack([Gc, np.zeros((2, Gc.shape[1]))]))
    return W, np.asarray(G.T @ W[:n2])


def solve(prob: Problem, psi: float, q, nu, s, lam, *, scale: float | None, load: float = 1.0, contact: bool = True) -> Equilibrium:
    """The :class:`Equilibrium` at hub rotation ``psi`` (rad) from the start (q, ν, s, λ).

    ``scale`` None: the assembly (s from the FE's gauge at load factor ``load``); else s is
    held at ``scale``. ``contact`` False: the FE alone (the ring before it meets the CS).
    Raises :class:`ConvergenceError` with the history on failure.
    """
    c = prob.contact
    n2, P = prob.system.n_dofs, len(prob.points.xi)
    Pt = tie_matrix(prob.system)
    q, lam = np.array(q, float), np.array(lam, float) * contact
    history, previous, same, cand, updates = [], None, False, None, 0
    for it in range(c.max_iterations + 1):
        st, free, u, pd, G, F0 = residual(prob, psi, q, nu, s, scale, load)
        if cand is None:  # the candidates are held within a Newton solve (no switching between iterates)
            cand = pd.candidate
        active = lam > 0
        F = F0.copy()
        F[:n2] -= free * (Pt @ (G @ lam))
        rel = float(np.linalg.norm(F[:n2][free])) / st.scale if st.scale > 0 else 0.0  # 0 at the unloaded start
        penetration = float(np.max(-pd.c[cand], initial=0.0)) if contact else 0.0
        separation = float(np.max(np.abs(pd.c[active]), initial=0.0))  # a loaded point must touch
        history.append(Step(float(psi), it, rel, st.scale))
        same = previous is not None and np.array_equal(active, previous)
        if it > 0 and rel <= c.tol and max(penetration, separation) <= PENETRATION:
            moved = contact and not np.array_equal(cand, pd.candidate | active)
            if moved and updates < 3:  # the converged state has other candidates: solve again with them
                cand, updates = pd.candidate | active, updates + 1
                continue
            return Equilibrium(float(psi), q, float(nu), float(s), lam, active, pd, u, tuple(history), it)
        if it == c.max_iterations:
            break
        previous = active
        lu = factor(prob, st, scale)
        # The residual without the contact forces, then the contact forces of this step
        # from the linearized complementarity problem on the candidate points near contact.
        d0 = -lu.solve(F0)
        near = np.flatnonzero(cand & (pd.c < NEAR)) if contact else np.zeros(0, int)
        lam = np.zeros(P)
        dq = d0
        if len(near):
            W, M = condense(lu, free, Pt, G[:, near])
            b = pd.c[near] + G[:, near].T @ d0[:n2]
            lam[near] = _lcp(np.asarray(M), np.asarray(b).ravel())
            dq = d0 + W @ lam[near]
        q, nu, s = q + dq[:n2], nu + dq[n2], s + dq[n2 + 1]
    raise ConvergenceError(
        f"the contact Newton did not converge at psi={psi:.6e} rad in {c.max_iterations} iterations "
        f"(active points {int(active.sum())}, active set repeated: {same}, penetration {penetration:.3e} mm, "
        f"gap at loaded points {separation:.3e} mm)",
        history,
    )
