"""Per-tooth clearances without the engagement mask, for smooth objectives.

:func:`swgjax.backlash` returns NaN where a flank is out of radial overlap, which is right
for reporting but makes a weighted sum jump when a tooth enters or leaves engagement. An
objective needs the continuous extension: the same metric on the (possibly collapsed)
flank window, finite everywhere and equal to the backlash where engaged.

Workaround, to delete when the core is fixed: ``swgjax._clearance`` takes polar radii with
``jnp.hypot``, whose gradient goes through ``max``/``min``. Under ``jit`` XLA may round the
two copies of an operand differently, and the ``max`` JVP (bitwise-equality test, jax
issue #40564) then drops the gradient: the Newton steps that find the flank window divide
by a zero derivative and return NaN (the seed design, tooth 24, under
``jit(grad(...))``), and reverse-mode gradients can be silently wrong. So this module
evaluates the same formulas (§6: window, g_s, softmin / tip) with r = √(x² + y²), reusing
the core's positioning, placement and profiles.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

import swgjax
from swgjax._clearance import place
from swgjax._profiles import cs_half_angle, fs_flank_point

UM = 1e3  # µm per mm
OBJECTIVE_METRICS = ("softmin", "tip")


class Teeth(NamedTuple):
    """Per-tooth clearances of one design, in µm; every field has the shape of ``phi``."""

    phi: jax.Array  # undeformed FS tooth axis angle, rad
    j_plus: jax.Array  # clearance of the working flank (facing increasing φ), µm
    j_minus: jax.Array  # clearance of the other flank, µm
    overlap_plus: jax.Array  # signed radial overlap depth of the + flank, µm (engaged iff ≥ 0)
    overlap_minus: jax.Array  # the same for the − flank, µm


def _radius(x, y):
    return jnp.sqrt(x * x + y * y)  # points are ~r_1 from the centre: never 0


def _flank(design, geom, root, phi_b, side, metric, samples, tau):
    """(clearance g_s by ``metric``, signed radial overlap depth), mm, of one flank."""
    alpha = design.pressure_angle

    def point(r_local):
        return place(root, geom.rm, *fs_flank_point(geom, alpha, r_local, side))

    def gap(r_local):
        x, y = point(r_local)
        r = _radius(x, y)
        return side * r * (phi_b + side * cs_half_angle(geom, alpha, r) - jnp.arctan2(x, y))

    def radius(r_local):
        return _radius(*point(r_local))

    if metric == "tip":
        r_tip = radius(geom.ra1)
        return gap(geom.ra1), jnp.minimum(r_tip - geom.ra2, geom.rf2 - r_tip)

    def local_radius_at(target):
        # Newton without gradients, then one differentiable step (as the core does).
        def step(_, r):
            f, df = jax.value_and_grad(lambda s: radius(s) - target)(r)
            return jnp.clip(r - f / df, geom.rff1, geom.ra1)

        guess = jnp.clip(target - (root.rho - geom.rm), geom.rff1, geom.ra1)
        return step(0, jax.lax.stop_gradient(jax.lax.fori_loop(0, 6, step, guess)))

    overlap = jnp.minimum(radius(geom.ra1) - geom.ra2, geom.rf2 - radius(geom.rff1))
    r_lo = local_radius_at(geom.ra2)
    r_hi = jnp.maximum(local_radius_at(geom.rf2), r_lo)
    g = jax.vmap(gap)(r_lo + (r_hi - r_lo) * jnp.linspace(0.0, 1.0, samples))
    return -tau * jax.nn.logsumexp(-g / tau), overlap


def teeth(design, phi, method: str, flank_samples: int, tau: float, solver=swgjax.Solver()) -> Teeth:
    """Unmasked per-tooth clearances (µm) of ``design`` at tooth angles ``phi`` (rad).

    ``method`` is ``POSITIONING:softmin`` or ``POSITIONING:tip``; where engaged the values
    equal ``swgjax.backlash(design, phi, method=method, ...)``.
    """
    positioning, metric = swgjax.parse_method(method)
    if metric not in OBJECTIVE_METRICS:
        raise ValueError(f"method={method!r} is invalid in an objective: allowed metrics are " + ", ".join(OBJECTIVE_METRICS))
    geom = swgjax.geometry(design)

    def one_tooth(p):
        root = swgjax.position(design, geom.rm, p, positioning, solver)
        phi_b = p * design.z_flex / design.z_circular
        sides = jnp.array([1.0, -1.0])  # one traced flank for both sides: half the compile time
        j, o = jax.vmap(lambda s: _flank(design, geom, root, phi_b, s, metric, flank_samples, tau))(sides)
        return Teeth(p, j[0] * UM, j[1] * UM, o[0] * UM, o[1] * UM)

    return jax.vmap(one_tooth)(jnp.asarray(phi, dtype=float))
