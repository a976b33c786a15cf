"""The reduced contact model: the contact FE condensed onto its candidate points
(docs/contact.md §7).

Built once from the contact FE at the ring on its rollers (ψ = 0, no CS): the K candidate
points within ``cutoff`` of the CS and, about that state, linear in the multipliers λ
(N per mm of thickness) and the hub rotation ψ (rad), the nodes e (K, 3, 2) of each
point's flank edge, its torque and its roller loads:

    nodes     e = e₀ + v ψ + E λ      (mm)
    torque    T = t₀ + k ψ + h·λ      (N·m)
    rollers   R = R₀ + B λ            (N)
    stress    σ = σ₀ + S λ            (MPa, on the rim's inner surface)

with E the nodes' response to unit forces along the points' gap gradients, v their
motion with ψ, h the arm of each force and k the ring's torsional stiffness without
contact (the cup); σ is the Cauchy stress at the Gauss points of the inner surface,
where the preload's stress limit is judged. The gaps are the FE's own functions of the
nodes, not linearized (a point that slides under the CS tooth's tip meets the tip
circle, as in the FE), plus an
offset from a clearance model (:func:`reduced_gaps`): g = c(e, ψ) + o. The contact is the
complementarity problem λ ≥ 0, g ≥ 0, λ·g = 0 (:mod:`swgjax.contact._complementarity`).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .._backlash import tooth_backlash
from .._geometry import geometry
from .._infra._units import number
from .._model import tooth_by_tooth
from ..fem._post import inner_surface
from ..fem._system import local_forces, to_global
from ._curve import on_rollers
from ._measure import _moment, _roller_groups
from ._newton import condense, factor, residual, tie_matrix
from ._problem import corner_gap, corner_near, fs_gap, problem
from ._settings import Contact

CUTOFF = 0.1
"""mm: the points with a gap below this at ψ = 0 are kept (the others stay open up to
T_R: on the seed optimum no point closes that was more than 83 µm open)."""

FAR = 1.0
"""mm: the gap of a CS tip corner off its FS edge (as in the FE, it is no candidate)."""

STEP = 1e-5
"""rad: the central difference of the nodes' motion v = de/dψ."""


class ReducedContact(NamedTuple):
    """The condensed contact FE of one design (a pytree; K kept points, T teeth of the
    half ring, R rollers). Lengths mm, λ in N per mm of thickness."""

    design: object  # the design it was built of (its CS flanks)
    nodes: jax.Array  # (K, 3, 2) e₀: each point's edge nodes, mm
    motion: jax.Array  # (K, 3, 2) v = ∂e/∂ψ, mm/rad
    response: jax.Array  # (K, 3, 2, K) E = ∂e/∂λ, mm per N/mm
    xi: jax.Array  # (K,) the point's edge parameter (an FS point)
    corner: jax.Array  # (K,) bool: the CS tip corner against the edge
    phi_b: jax.Array  # (K,) centre of the point's CS space at ψ = 0, rad
    side: jax.Array  # (K,) +1 or −1: the flank
    tooth: jax.Array  # (K,) int: the point's tooth (into ``phi``)
    compliance: jax.Array  # (K, K) C = ∂g/∂λ at λ = 0 (symmetric), mm per N/mm
    arm: jax.Array  # (K,) h = ∂T/∂λ, N·m per N/mm
    stiffness: jax.Array  # k = ∂T/∂ψ without contact (the cup), N·m/rad
    torque: jax.Array  # t₀: the torque at ψ = 0 without contact, N·m
    rollers: jax.Array  # (R,) R₀: the radial roller loads without contact, N
    roller_load: jax.Array  # (R, K) B = ∂R/∂λ, N per N/mm
    stress: jax.Array  # (P, 2, 2) σ₀: the Cauchy stress at the inner surface's Gauss points without contact, MPa
    stress_load: jax.Array  # (P, 2, 2, K) S = ∂σ/∂λ, MPa per N/mm
    conversion: jax.Array  # (K,) |n·e_θ|: a circumferential clearance j moves the gap by conversion·j
    reference: jax.Array  # (T, 2) the FE's flank clearances (− flank, + flank): min over the flank of g/conversion, mm
    phi: jax.Array  # (T,) the teeth's axis angles, rad
    width: jax.Array  # b, mm (λ b is the force on a point, N)


def point_gap(design, e, t, corner, pb, s):
    """The gap (mm) of one point with edge nodes e (3, 2) against the CS space centred at
    pb: the contact FE's gap functions (an FS point at edge parameter t, or the CS tip
    corner of side s: ``FAR`` while it is no candidate)."""
    geom = geometry(design)
    at, near = jax.lax.stop_gradient(corner_near(design, geom, e, pb, s))
    return jnp.where(corner, jnp.where(near, corner_gap(design, geom, e, pb, s, at), FAR), fs_gap(design, geom, e, t, pb, s))


def reduced_contact(design, contact: Contact = Contact(), cutoff: float = CUTOFF) -> ReducedContact:
    """The :class:`ReducedContact` of ``design`` (a concrete design): one FE solve of the
    ring on its rollers, one sparse factorization and K back-substitutions."""
    number("cutoff", cutoff, low=0.0, low_open=True, unit="mm")
    prob, free = on_rollers(problem(design, contact))
    n2, N = prob.system.n_dofs, len(prob.X)
    st, rows, u, pd, G, _ = residual(prob, 0.0, free.q, free.nu, free.s, free.s)
    keep = np.flatnonzero(pd.c < cutoff)
    if not len(keep):
        raise ValueError(f"cutoff={cutoff!r} mm is invalid: no flank point is that close to the CS (allowed: above {pd.c.min():.4g} mm)")
    lu = factor(prob, st, free.s)
    W, C = condense(lu, rows, tie_matrix(prob.system), G[:, keep])
    ends = [residual(prob, d * STEP, free.q, free.nu, free.s, free.s) for d in (1, -1)]
    dy = -lu.solve((ends[0][5] - ends[1][5]) / (2 * STEP))
    nodes = prob.points.nodes[keep]  # flank nodes: their local dofs are Cartesian
    # the torque: the cup's moment, linear in its multiplier ν (docs/contact.md §1)
    inner = prob.system.inner
    theta = np.arctan2(prob.X[inner, 0], prob.X[inner, 1])
    e_t = np.stack([np.cos(theta), -np.sin(theta)], -1)
    b = contact.face_width.width
    per_nu = _moment((prob.X + u)[inner], (-contact.material.E * prob.weights)[:, None] * e_t) * 2 * b / 1000.0
    # the roller loads: the internal forces' radial rows on each roller patch
    forces = lambda q: local_forces(q, jnp.asarray(prob.X), prob.system, contact.material, contact.nonlinear)[0]
    F0, linear = jax.linearize(forces, jnp.asarray(free.q))
    dF = np.asarray(jax.vmap(linear, in_axes=1, out_axes=1)(jnp.asarray(W[:n2])))
    groups = _roller_groups(prob) if prob.system.support == "rollers" else []
    R0 = np.array([float(np.sum(np.asarray(F0)[2 * inner[g]])) * b for g in groups])
    B = np.array([dF[2 * inner[g]].sum(0) * b for g in groups]).reshape(len(groups), len(keep))
    # the inner surface's stress, linearized in λ like the nodes
    elements, _, cauchy = inner_surface(prob.mesh, contact.material, contact.nonlinear)
    X = jnp.asarray(prob.X)
    on_inner = lambda q: cauchy(to_global(q, X, prob.system)[prob.mesh.elements[elements]]).reshape(-1, 2, 2)
    sigma0, dsigma = jax.linearize(on_inner, jnp.asarray(free.q))
    S = np.asarray(jax.vmap(dsigma, in_axes=1, out_axes=-1)(jnp.asarray(W[:n2])))
    x, n = pd.x[keep], pd.normal[keep]
    r = np.hypot(x[:, 0], x[:, 1])
    conversion = np.abs(n[:, 0] * x[:, 1] / r - n[:, 1] * x[:, 0] / r)
    tooth = prob.points.tooth[keep]
    plus = (prob.points.side[keep] > 0).astype(int)
    reference = np.full((len(prob.phi), 2), np.inf)
    np.minimum.at(reference, (tooth, plus), pd.c[keep] / np.maximum(conversion, 0.1))
    p = prob.points
    return ReducedContact(
        design, *(jnp.asarray(v) for v in (
            (prob.X + u)[nodes], dy[:n2].reshape(N, 2)[nodes], W[:n2].reshape(N, 2, -1)[nodes], p.xi[keep], p.corner[keep],
            p.phi_b[keep], p.side[keep], tooth, 0.5 * (C + C.T), per_nu * W[n2], per_nu * dy[n2], per_nu * free.nu, R0, B,
            sigma0, S, conversion, reference, prob.phi, b)))


def reduced_gaps(red: ReducedContact, design=None, model=None, root_offset=0.0, space_offset=0.0, *, as_built=None) -> jax.Array:
    """The K gap offsets o (mm): zero (``model`` None: the FE's gaps), or each flank moved
    by its clearance from ``model`` (a :class:`swgjax.Analytic` or :class:`swgjax.Corrected`
    evaluated by :func:`swgjax.tooth_backlash` at the teeth ``red.phi``, with its offsets
    (scalars or (T,)) and ``as_built``) against the FE's: o = conversion·(j − j_FE).
    Traced in ``design`` (``grad``, ``vmap``); the π-image of each tooth is taken equal."""
    if model is None:
        return jnp.zeros_like(red.xi)
    if not tooth_by_tooth(model):
        raise ValueError(f"model={model!r} is invalid: allowed is a swgjax.Analytic or a swgjax.Corrected (or None: the FE's gaps)")
    ro, so = (jnp.broadcast_to(jnp.asarray(o, float), red.phi.shape) for o in (root_offset, space_offset))
    b = jax.vmap(lambda p, r, s: tooth_backlash(design, p, model, r, s, as_built=as_built))(red.phi, ro, so)
    plus = (red.side > 0).astype(int)
    j = jnp.stack([b.j_minus, b.j_plus], -1)[red.tooth, plus]
    ok = jnp.isfinite(j)  # a flank the model finds disengaged keeps the FE's gaps
    return red.conversion * (jnp.where(ok, j, 0.0) - jnp.where(ok, red.reference[red.tooth, plus], 0.0))
