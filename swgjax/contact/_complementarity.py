"""The reduced model's contact problem (docs/contact.md §7): λ ≥ 0, g ≥ 0, λ·g = 0 with
g = c(e₀ + v ψ + E λ, ψ) + o, and ψ given or the torque T = t₀ + k ψ + h·λ given.

A smoothed Fischer–Burmeister Newton on the unknowns (w = κλ, ψ), κ the mean diagonal
of C (so w is in mm like g): Φ_i = w_i + g_i − √(w_i² + g_i² + 2μ²) = 0, the smoothing μ
falling geometrically from ``MU[0]`` to ``MU[1]``, a fixed number of iterations (no
branch on convergence: ``vmap`` runs every sample the same), each step the best of a few
lengths on ‖Φ‖. Derivatives are implicit: the solution is the fixed point of one Newton
step whose Jacobian is held, so ``grad``/``jvp`` see −J⁻¹ ∂Φ/∂(inputs) and never the
iterations.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ._reduced import point_gap

ITERATIONS = 24
"""Newton iterations of every solve."""

MU = (1e-4, 1e-11)
"""mm: the smoothing of the first and the last iterations."""

LENGTHS = np.array([1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125])
"""The step lengths tried each iteration (the best on ‖Φ‖ is taken)."""


class ReducedState(NamedTuple):
    """One equilibrium of the reduced model."""

    psi: jax.Array  # hub rotation, rad
    lam: jax.Array  # (K,) multipliers, N per mm of thickness
    gap: jax.Array  # (K,) g, mm
    torque: jax.Array  # N·m
    residual: jax.Array  # max |min(λ κ, g)| and the torque (or ψ) equation, mm: the unsmoothed complementarity error


def _scales(red):
    """(κ mm per N/mm, the mean closing rate mm/rad, the torque row's scale mm per N·m)."""
    kappa = jnp.mean(jnp.diag(red.compliance))
    closing = -_gaps(red, 0.0, jnp.zeros_like(red.xi), 1.0)[2]
    stiffness = jnp.max(jnp.abs(red.arm * closing) / jnp.diag(red.compliance))  # one point's
    rate = jnp.mean(jnp.abs(closing))
    return kappa, rate, rate / stiffness


def _gaps(red, psi, w, kappa):
    """(g, ∂g/∂w (K, K), ∂g/∂ψ): the gaps at ψ (rad) and w = κλ (mm), without offset."""
    nodes = red.nodes + red.motion * psi + red.response @ w / kappa
    g, (ge, gpb) = jax.vmap(jax.value_and_grad(point_gap, argnums=(1, 4)), (None, 0, 0, 0, 0, 0))(
        red.design, nodes, red.xi, red.corner, red.phi_b - psi, red.side)
    return g, jnp.einsum("kab,kabj->kj", ge, red.response) / kappa, jnp.einsum("kab,kab->k", ge, red.motion) - gpb


def _equations(z, red, offset, target, torque_given, mu, scales):
    """(Φ (K+1,), ∂Φ/∂z, g, T): the smoothed complementarity rows and the ψ or torque
    row, mm, and their Jacobian."""
    kappa, rate, sigma = scales
    w, psi = z[:-1], z[-1]
    g, dw, dpsi = _gaps(red, psi, w, kappa)
    g = g + offset
    torque = red.torque + red.stiffness * psi + red.arm @ w / kappa
    r = jnp.sqrt(w * w + g * g + 2.0 * mu * mu)
    fw, fg = 1.0 - w / r, 1.0 - g / r
    last = jnp.where(torque_given, sigma * (torque - target), rate * (psi - target))
    row = jnp.where(torque_given, sigma * jnp.concatenate([red.arm / kappa, red.stiffness[None]]),
                    jnp.zeros(len(z)).at[-1].set(rate))
    J = jnp.concatenate([jnp.concatenate([jnp.diag(fw) + fg[:, None] * dw, (fg * dpsi)[:, None]], 1), row[None]], 0)
    return jnp.concatenate([w + g - r, last[None]]), J, g, torque


def _iterate(red, offset, target, torque_given, z0, scales):
    def merit(z, mu):
        return jnp.sum(_equations(z, red, offset, target, torque_given, mu, scales)[0] ** 2)

    def body(k, z):
        mu = jnp.maximum(MU[0] * (MU[1] / MU[0]) ** (k / (ITERATIONS / 2)), MU[1])
        phi, J = _equations(z, red, offset, target, torque_given, mu, scales)[:2]
        trial = z[None] + LENGTHS[:, None] * jnp.linalg.solve(J, -phi)[None]
        return trial[jnp.argmin(jax.vmap(merit, (0, None))(trial, mu))]

    return jax.lax.fori_loop(0, ITERATIONS, body, z0)


def reduced_state(red, offset, target, *, torque: bool = False, start=0.0, lam=None) -> ReducedState:
    """The :class:`ReducedState` at the hub rotation ψ = ``target`` (rad) or, with
    ``torque``, at the torque ``target`` (N·m), from the hub rotation ``start`` (rad)
    and the multipliers ``lam`` (K,) (None: zero; a preloaded gear starts best from
    its state at ψ = 0); ``offset`` (K,) mm is added to every gap
    (:func:`swgjax.reduced_gaps`). Traced (``jit`` with ``torque`` static, ``vmap``,
    ``grad``: implicit derivatives; none through the start)."""
    if jnp.shape(offset) != red.xi.shape:
        raise ValueError(f"offset has shape {jnp.shape(offset)}: allowed is {red.xi.shape}, one per point of the ReducedContact")
    torque_given = torque
    held = jax.lax.stop_gradient((red, offset, target))
    scales = _scales(held[0])
    w0 = jnp.zeros_like(offset) if lam is None else jax.lax.stop_gradient(lam) * scales[0]
    z0 = jnp.concatenate([w0, jnp.asarray(start, offset.dtype)[None]])
    z = jax.lax.stop_gradient(_iterate(*held, torque_given, z0, scales))
    J = _equations(z, *held, torque_given, MU[1], scales)[1]
    z = z - jnp.linalg.solve(J, _equations(z, red, offset, target, torque_given, MU[1], scales)[0])
    phi, _, g, torque = _equations(z, red, offset, target, torque_given, 0.0, scales)
    return ReducedState(z[-1], z[:-1] / scales[0], g, torque, jnp.max(jnp.abs(phi)))
