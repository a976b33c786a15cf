"""Tooth-root positioning on the deformed neutral line (formulation §4).

A FS tooth with undeformed axis angle φ has its root point at polar (ρ, φ_1) on the
deformed neutral line, and its axis makes the angle μ with the radius vector (pointing at
γ = φ_1 − μ). Four positionings:

- ``linear``: ρ = r_m + w(φ), φ_1 = φ + v/r_m, μ = arctan(w′/ρ);
- ``ivanov``: as ``linear`` but with Ivanov's small-angle μ ≈ w′/r_m;
- ``displacement``: ρ = r_m + w(φ), φ_1 = φ + arcsin(v/ρ), μ = arctan(w′/ρ);
- ``arclength``: φ_1 solves A(φ_1) = r_m φ with A the arc length of the polar curve
  ρ(t) = r_m + w(t); then ρ = r_m + w(φ_1), μ = arctan(w′(φ_1)/ρ).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ._options import POSITIONINGS, Options
from ._safe import safe_arcsin
from ._wave_generator import displacement


class Root(NamedTuple):
    """Root point of one tooth on the deformed neutral line."""

    rho: jax.Array  # polar radius of the root point, mm
    phi1: jax.Array  # polar angle of the root point, rad
    mu: jax.Array  # tilt of the tooth axis from the radius vector, rad
    residual: jax.Array  # |A(φ_1) − r_m φ| of the arc-length solve, mm (0 otherwise)


_STEP_NODES = 4  # Gauss–Legendre nodes for the arc length over one Newton step


@functools.lru_cache(maxsize=None)
def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    nodes, weights = np.polynomial.legendre.leggauss(n)
    return nodes, weights


def _integrate(f, a, b, n: int):
    """∫_a^b f by n-point Gauss–Legendre (exact to machine precision for smooth f)."""
    nodes, weights = _gauss_legendre(n)
    half = (b - a) / 2
    t = (a + b) / 2 + half * jnp.asarray(nodes)
    return half * jnp.sum(jnp.asarray(weights) * f(t))


def _speed(design, rm, t):
    """|dC/dt| = √(ρ² + ρ′²) of the polar curve ρ(t) = r_m + w(t), mm/rad."""
    d = displacement(design, t)
    rho = rm + d.w
    return jnp.sqrt(rho * rho + d.dw * d.dw)


def arc_length(design, rm, phi1, nodes: int):
    """A(φ_1) = ∫₀^{φ_1} √(ρ² + ρ′²) dt (mm), split where the field has a kink.

    The four-roller field is only C² at |t| = β, so the integral is split there (and the
    split point is clipped into [−|φ_1|, |φ_1|] so that each piece is smooth).
    """
    f = functools.partial(_speed, design, rm)
    if design.wave_generator != "four_roller":
        return _integrate(f, 0.0, phi1, nodes)
    split = jnp.clip(phi1, -design.roller_angle, design.roller_angle)
    return _integrate(f, 0.0, split, nodes) + _integrate(f, split, phi1, nodes)


def _arclength_phi1(design, rm, phi, options: Options):
    """φ_1 with A(φ_1) = r_m φ by fixed-iteration Newton; returns (φ_1, residual)."""
    v = displacement(design, phi).v
    speed = functools.partial(_speed, design, rm)

    def residual_fn(phi1):
        return arc_length(design, rm, phi1, options.quadrature_nodes) - rm * phi

    def newton(f, x0):
        # The full quadrature runs once, at x0; each step then adds the arc length over
        # the (tiny) step, A(x_{k+1}) = A(x_k) + ∫_{x_k}^{x_{k+1}}, by a short rule that
        # is exact to round-off there. The reported residual is the full one.
        def step(_, state):
            x, fx = state
            x_new = x - fx / _speed(design, rm, x)
            return x_new, fx + _integrate(speed, x, x_new, _STEP_NODES)

        return jax.lax.fori_loop(0, options.newton_iterations, step, (x0, f(x0)))[0]

    x0 = phi + v / rm
    if options.implicit:
        phi1 = jax.lax.custom_root(residual_fn, x0, newton, lambda g, y: y / g(1.0))
    else:
        phi1 = newton(residual_fn, x0)
    return phi1, jnp.abs(residual_fn(phi1))


def position(design, rm, phi, options: Options = Options()) -> Root:
    """Root point of the tooth at undeformed axis angle ``phi`` (rad, scalar) by the
    positioning of ``options.method`` (its Newton and quadrature settings for arc length)."""
    positioning = options.positioning
    if positioning == "arclength":
        phi1, residual = _arclength_phi1(design, rm, phi, options)
        d = displacement(design, phi1)
        rho = rm + d.w
        return Root(rho, phi1, jnp.arctan2(d.dw, rho), residual)
    d = displacement(design, phi)
    rho = rm + d.w
    zero = jnp.zeros_like(rho)
    if positioning == "displacement":
        return Root(rho, phi + safe_arcsin(d.v / rho), jnp.arctan2(d.dw, rho), zero)
    phi1 = phi + d.v / rm
    if positioning == "linear":
        return Root(rho, phi1, jnp.arctan2(d.dw, rho), zero)
    if positioning == "ivanov":
        return Root(rho, phi1, d.dw / rm, zero)
    raise AssertionError(f"unhandled positioning {positioning!r} of {POSITIONINGS}")

