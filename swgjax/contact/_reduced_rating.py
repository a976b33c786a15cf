"""The catalogue quantities of the reduced model (docs/contact.md §7), as the contact FE
reports them (:class:`swgjax.LoadCurve`), traced: ``jit``, ``vmap`` over gap offsets
(tolerance samples, sweeps) and ``grad``."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..fem._element import von_mises
from ._complementarity import reduced_state
from ._reduced import ReducedContact, point_gap
from ._settings import Rating

FIRST_CONTACT_ITERATIONS = 8
"""Newton iterations on each point's gap for its closing angle."""


class ReducedRating(NamedTuple):
    """The reduced model's load curve at the catalogue torques (rad, N·m, N)."""

    first_contact: jax.Array  # (2,) ψ_+, ψ_− ≥ 0: the no-load play on each side (0 with preload)
    twist: jax.Array  # (2, 4) ψ at d·T for d = +1, −1 and T = T_LM, T_1, T_2, T_R (signed)
    lost_motion: jax.Array  # ψ(+T_LM) − ψ(−T_LM)
    stiffness: jax.Array  # (2, 3) K_1, K_2, K_3 of each direction, N·m/rad
    share: jax.Array  # (2, 4) the most loaded tooth's part of the contact torque at each twist
    preload: jax.Array  # the total contact force at ψ = 0 (both halves), N
    roller_load: jax.Array  # (R,) the radial roller loads at ψ = 0, N
    stress: jax.Array  # the largest von Mises stress on the rim's inner surface at ψ = 0, MPa
    residual: jax.Array  # the largest complementarity residual of the solves, mm


def first_contact(red: ReducedContact, offset) -> jax.Array:
    """(ψ_+, ψ_−) ≥ 0, rad: the hub rotations that close the first + and − flank
    without load (each point's closing angle by Newton on its gap; 0 where a flank
    touches at ψ = 0)."""

    def one(e, v, t, corner, pb, s, o, psi):
        return point_gap(red.design, e + v * psi, t, corner, pb - psi, s) + o

    gap = jax.vmap(jax.value_and_grad(one, argnums=7))
    args = (red.nodes, red.motion, red.xi, red.corner, red.phi_b, red.side, offset)
    g0, rate = gap(*args, jnp.zeros_like(offset))
    closes = red.side * rate < 0  # the flank closes as ψ turns its way
    psi = jnp.zeros_like(offset)
    for _ in range(FIRST_CONTACT_ITERATIONS):  # each point on its own
        g, dg = gap(*args, psi)
        psi = jnp.where(closes, psi - g / jnp.where(closes, dg, 1.0), 0.0)
    g = gap(*args, psi)[0]
    out = []
    for d in (1, -1):
        on = red.side == d
        root = closes & on & (d * psi > 0) & (jnp.abs(g) < 1e-9)
        out.append(jnp.where(jnp.any(on & (g0 <= 0)), 0.0, jnp.min(jnp.where(root, d * psi, jnp.inf))))
    return jnp.stack(out)


def _share(red: ReducedContact, lam) -> jax.Array:
    """The most loaded tooth's part of the contact torque of the multipliers λ (K,)."""
    moment = jnp.zeros(red.phi.shape).at[red.tooth].add(red.arm * lam)
    return jnp.max(jnp.abs(moment)) / jnp.maximum(jnp.sum(jnp.abs(moment)), 1e-300)


def reduced_rating(red: ReducedContact, offset, rating: Rating = Rating()) -> ReducedRating:
    """The :class:`ReducedRating` of ``red`` with the gap offsets ``offset`` (K,) mm
    (:func:`swgjax.reduced_gaps`)."""
    if not isinstance(rating, Rating):
        raise ValueError(f"rating={rating!r} is invalid: allowed is a swgjax.Rating")
    psi_s = first_contact(red, offset)
    torques = jnp.array([rating.lost_motion_torque, rating.knee_1, rating.knee_2, rating.rated])
    d = jnp.array([1.0, -1.0])[:, None]
    targets = (d * torques).ravel()
    starts = jnp.repeat(d[:, 0] * psi_s, 4)
    zero = reduced_state(red, offset, 0.0)
    states = jax.vmap(lambda t, s: reduced_state(red, offset, t, torque=True, start=s, lam=zero.lam))(targets, starts)
    twist = states.psi.reshape(2, 4)
    p = jnp.abs(twist)
    stiffness = jnp.stack([torques[1] / p[:, 1], (torques[2] - torques[1]) / (p[:, 2] - p[:, 1]),
                           (torques[3] - torques[2]) / (p[:, 3] - p[:, 2])], -1)
    share = jax.vmap(lambda lam: _share(red, lam))(states.lam).reshape(2, 4)
    return ReducedRating(
        first_contact=psi_s,
        twist=twist,
        lost_motion=twist[0, 0] - twist[1, 0],
        stiffness=stiffness,
        share=share,
        preload=2 * red.width * jnp.sum(zero.lam),
        roller_load=red.rollers + red.roller_load @ zero.lam,
        stress=jnp.max(von_mises(red.stress + red.stress_load @ zero.lam)),
        residual=jnp.maximum(jnp.max(states.residual), zero.residual),
    )
