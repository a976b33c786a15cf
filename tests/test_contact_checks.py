"""Independent checks of the contact FE (docs/contact.md §2–3): first contact and the
small-load stiffness, each against a value computed by another code path.

The profile optimum (clear everywhere at assembly) on the coarse mesh, assembled once.
The other path is the linear response of the FE at a converged state to the hub rotation ψ,
assembled here with scipy.sparse from the FE's tangent and the gap gradients and solved as
one saddle-point system, with the points of a given set tied (c_j held at its value) and
every other point free: no Newton, no complementarity, no root finding.

1. First contact: the closing of the closest flank point from the assembled state's gaps
   c_j and their rate ċ_j = dc_j/dψ (the CS's rigid turn plus the ring's deformation as the
   wave passes), ψ_s ≈ min_j c_j/(−d ċ_j); and the bracketed root (Brent) of the smallest
   gap of the contact-free FE.
2. The small-load stiffness: dT/dψ just after first contact, with the closing point tied,
   against the contact FE's torque a little beyond ψ_s.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import brentq

import swgjax
from swgjax.contact._curve import ARCMIN, assemble, first_contact
from swgjax.contact._measure import measure
from swgjax.contact._newton import solve
from swgjax.contact._problem import cup_compliance, problem
from swgjax.fem._system import free_rows, state, supports, tangent

COARSE = swgjax.Contact(resolution="coarse")
RATED = swgjax.Rating().rated
STEP = 1e-3
"""The states before and after first contact: ψ_s·(1 ∓ STEP)."""


def linear_response(prob, eq, tied):
    """(dy/dψ (n,), dλ_tied/dψ, ċ (P,)) of the FE at ``eq`` with the points ``tied`` held
    at their gap: [J  −D P G_A; G_Aᵀ  0] [dy; dλ] = −[∂F/∂ψ; ∂c_A/∂ψ], with J the FE's
    tangent with the cup and the held support scale, G = ∂c/∂q, D the free force rows,
    P the π-tie; ∂F/∂ψ from the roller values w(Θ + ψ), ∂c/∂ψ from the CS's turn (a turn
    of the CS by −ψ is one of the edge nodes by +ψ about the axis)."""
    c, system = prob.contact, prob.system
    E, n2 = c.material.E, system.n_dofs
    st = state(np.concatenate([eq.q, [eq.nu, eq.s]]), prob.design, system, c.material, c.nonlinear, 1.0, phase=eq.psi)
    J = tangent(st, system, c.material).tolil()
    n = J.shape[0]
    J[n2, n2] -= cup_compliance(prob)  # the cup's row
    J[n - 1, :] = 0.0
    J[n - 1, n - 1] = E  # the support scale held: E·(s − s_0)
    X = jnp.asarray(prob.X)
    mask = np.asarray(supports(prob.design, X, system, eq.psi)[0])
    dg = np.asarray(jax.jvp(lambda a: supports(prob.design, X, system, a)[1], (eq.psi,), (1.0,))[1])
    dF = np.zeros(n)
    dF[system.radial] = -mask * E * eq.s * dg  # the rows E·(q_i − s·g_i(ψ))
    pd, nodes = eq.points, prob.points.nodes
    x = (prob.X + eq.u)[nodes]  # (P, 3, 2)
    dc = np.einsum("pak,pak->p", pd.grad.reshape(-1, 3, 2), np.stack([x[..., 1], -x[..., 0]], -1))
    P = len(pd.c)
    G = sp.csr_matrix((pd.grad.ravel(), ((2 * nodes[:, :, None] + np.arange(2)).ravel(), np.repeat(np.arange(P), 6))), shape=(n, P))
    tie = sp.identity(n, format="csr")
    if system.rotation:
        tie = tie + sp.csr_matrix((system.sign, (system.master, system.slave)), shape=(n, n))
    D = sp.diags(np.asarray(free_rows(st.mask, system)).astype(float))
    GA = G[:, tied]
    A = sp.bmat([[J.tocsr(), -D @ tie @ GA], [GA.T, None]], format="csc")
    sol = spla.spsolve(A, -np.concatenate([dF, dc[tied]]))
    return sol[:n], sol[n:], dc + G.T @ sol[:n]


def torque_rate(prob, eq, dnu):
    """dT (N·m) of a change dν of the cup's multiplier at ``eq`` (ν ≈ 0 before contact, so
    the change of the positions does not count): the moment of the uniform traction
    −E dν/r_in on the deformed inner surface, both halves, face width b."""
    inner = prob.system.inner
    theta = np.arctan2(prob.X[inner, 0], prob.X[inner, 1])
    x = (prob.X + eq.u)[inner]
    radial = x[:, 0] * np.sin(theta) + x[:, 1] * np.cos(theta)
    return -prob.contact.material.E * dnu * np.sum(prob.weights * radial) * 2 * prob.contact.face_width.width / 1000.0


def side_gap(prob, eq, d):
    """The smallest gap of the d-flanks' candidates, mm, and its point."""
    on = np.flatnonzero((prob.points.side == d) & eq.points.candidate)
    j = on[np.argmin(eq.points.c[on])]
    return eq.points.c[j], j


@pytest.fixture(scope="module")
def gear():
    """The assembly, its gap rates, and per direction d: (ψ_s, its state, the states at
    ψ_s·(1 ∓ STEP) solved from it by the contact Newton)."""
    prob = problem(swgjax.load_design("examples/profile_optimum.toml"), COARSE)
    prob, _, eq0 = assemble(prob)
    _, _, rate = linear_response(prob, eq0, np.zeros(0, int))
    sides = {}
    for d in (1, -1):
        psi, eq = first_contact(prob, eq0, d)
        near = [solve(prob, psi * (1 + k * STEP), eq.q, eq.nu, eq.s, eq.lam, scale=eq.s) for k in (-1, 1)]
        sides[d] = (psi, eq, *near)
    return prob, eq0, rate, sides


@pytest.mark.parametrize("d", [1, -1])
def test_first_contact_is_the_closing_of_the_closest_point(gear, d):
    prob, eq0, rate, sides = gear
    psi_s, eq_s, _, _ = sides[d]
    pd = eq0.points
    assert pd.c[pd.candidate].min() > 1e-3  # mm: clear at assembly, so ψ_s ≠ 0
    on = (prob.points.side == d) & pd.candidate & (d * rate < 0)
    closing = np.where(on, pd.c / np.where(on, -d * rate, 1.0), np.inf)  # |ψ| at which each point closes, first order
    j = int(np.argmin(closing))
    assert abs(psi_s) * ARCMIN == pytest.approx(closing[j] * ARCMIN, abs=1e-3)  # measured: 4.7e-5′ (second order in ψ)
    assert np.sign(psi_s) == d and side_gap(prob, eq_s, d)[1] == j  # the same point closes
    # the ring's deformation as the wave passes counts: the CS's rigid turn alone is 1.5 % off
    x = (prob.X + eq0.u)[prob.points.nodes]
    rigid = np.einsum("pak,pak->p", pd.grad.reshape(-1, 3, 2), np.stack([x[..., 1], -x[..., 0]], -1))
    assert abs(pd.c[j] / (-d * rigid[j]) - abs(psi_s)) * ARCMIN > 5e-3


@pytest.mark.parametrize("d", [1, -1])
def test_first_contact_is_the_root_of_the_contact_free_gap(gear, d):
    # Brent's bracketed root on the smallest d-gap of the FE without contact (the same
    # state before contact), against the contact solve's secant steps
    prob, eq0, _, sides = gear
    psi_s = sides[d][0]

    def gap(psi):
        return side_gap(prob, solve(prob, psi, eq0.q, eq0.nu, eq0.s, 0 * eq0.lam, scale=eq0.s, contact=False), d)[0]

    root = brentq(gap, 0.0, 1.2 * psi_s, xtol=1e-15, rtol=1e-14)
    assert root * ARCMIN == pytest.approx(psi_s * ARCMIN, abs=1e-6)  # ψ_s is located to 1e-9 mm / |ċ| ≈ 3e-7′


@pytest.mark.parametrize("d", [1, -1])
def test_no_torque_before_first_contact(gear, d):
    prob, _, _, sides = gear
    psi_s, eq_s, before, after = sides[d]
    for eq in (before, eq_s):
        assert not eq.active.any() and abs(measure(prob, eq).torque) <= 1e-6 * RATED
    assert side_gap(prob, before, d)[0] > 0
    assert after.active.sum() == 1 and d * measure(prob, after).torque > 0  # the closest point alone carries it


@pytest.mark.parametrize("d", [1, -1])
def test_small_load_stiffness_of_the_tied_linear_solve(gear, d):
    prob, _, _, sides = gear
    psi_s, eq_s, _, after = sides[d]
    tied = np.flatnonzero(after.active)
    assert list(tied) == [side_gap(prob, eq_s, d)[1]]  # the point that closed at ψ_s
    dy, dlam, rate = linear_response(prob, eq_s, tied)
    assert d * dlam[0] > 0 and abs(rate[tied[0]]) <= 1e-9  # it loads; the tie holds
    stiffness = torque_rate(prob, eq_s, dy[prob.system.n_dofs])
    secant = (measure(prob, after).torque - measure(prob, eq_s).torque) / (after.psi - psi_s)
    # the secant over STEP·ψ_s differs from the tangent by the curvature of T(ψ), linear in
    # the step: measured 2.7e-6 relative (8.2e-6 at three times the step, 2.7e-5 at ten
    # times), so the Newton tolerance adds less than 1e-7
    assert secant == pytest.approx(stiffness, rel=1e-5)
    assert 300 < stiffness < 340  # N·m/rad: one point (and its π-image) in contact, coarse mesh
