"""The converged FE state z*(design) as a differentiable function of the design.

Forward: for a concrete design, Newton driven from Python
(:func:`swgjax.fem._solve.host_newton`), its converged state passed in; for a traced one,
the Newton program (:func:`swgjax.fem._solve.newton`), whose sparse solves run on the
host through ``jax.pure_callback`` (scipy only inside the callbacks). Derivatives: never through the Newton loop. At
the converged state F(z*, p) = 0, so the tangent is

    ż = −(∂F/∂z)⁻¹ (∂F/∂p) ṗ,

written with ``jax.lax.custom_linear_solve``: ∂F/∂p ṗ and the matrix-free ∂F/∂z v are
JAX derivatives of the one residual, and the solve is SuperLU on the assembled tangent
at z* (its factorization cached for the solves that follow). Reverse mode transposes
this: one transposed solve (∂F/∂z)ᵀ λ = z̄ with the same factorization, then the VJP of
the residual with respect to the design (node coordinates, prescribed values, w0).
So ``jax.jvp``, ``jax.grad``, ``jacfwd``/``jacrev`` and ``jit`` all work, with
``vmap`` running the host calls one after another.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse.linalg as spla

from .._small_linalg import det2
from ._element import jacobian
from ._mesh import node_coordinates
from ._solve import PERMUTATION, ConvergenceError, Newton, _not_converged, host_newton, newton, steps_of
from ._system import State, element_state, residual, tangent

INFO = ("residual", "iterations", "scale")
"""The entries of the info vector of :func:`solution`: relative residual of the last
Newton iterate, number of iterates, the support scale s."""


class _Factorizations:
    """SuperLU factorizations of ∂F/∂z at converged states, by state (a small cache)."""

    def __init__(self, size: int = 4):
        self.size, self.items = size, {}

    def get(self, z, make):
        key = np.asarray(z).tobytes()
        if key not in self.items:
            if len(self.items) >= self.size:
                self.items.pop(next(iter(self.items)))
            self.items[key] = make()
        return self.items[key]


@functools.lru_cache(maxsize=16)
def _solution_map(system, material, nonlinear: bool, steps: int, tol: float, max_iterations: int):
    """The custom-JVP function design ↦ (z*, info) of one static configuration."""
    factors = _Factorizations()

    def host_linear(trans, z, F, ke, mask, g, theta, gauge, b):  # scipy only: no JAX in a callback
        z, F, ke, mask, g, theta, gauge, b = (np.asarray(a) for a in (z, F, ke, mask, g, theta, gauge, b))

        def make():
            return spla.splu(tangent(State(F, 0.0, mask, g, theta, ke, gauge), system, material), permc_spec=PERMUTATION)

        return factors.get(z, make).solve(b, trans="T" if trans else "N")

    def check(converged, residual, scale):
        converged, residual, scale = (np.asarray(a) for a in (converged, residual, scale))
        if not converged:
            history = steps_of(Newton(None, residual, scale, converged))
            raise ConvergenceError(_not_converged(tol, max_iterations, history), history)

    def check_mesh(det_min):
        det_min = float(np.asarray(det_min))
        if not det_min > 0:
            raise ValueError(
                f"the design's FE mesh has a non-positive Jacobian det J = {det_min:.3e} mm^2: "
                "allowed is det J > 0 (check the tooth geometry)"
            )

    def primal(design):
        X = node_coordinates(design, system.recipe)
        jax.debug.callback(check_mesh, jnp.min(det2(jax.vmap(jacobian)(X[system.elements]))))
        out = newton(design, system, material, nonlinear, steps, tol, max_iterations)
        jax.debug.callback(check, out.converged, out.residual, out.scale)
        done = jnp.isfinite(out.residual)
        last = jnp.max(jnp.where(done, jnp.arange(out.residual.size).reshape(out.residual.shape), -1))
        info = jnp.stack([out.residual.ravel()[last], jnp.sum(done).astype(out.z.dtype), out.z[-1]])
        return out.z, info

    def tangent_of(design, d_design, z):
        """ż = −(∂F/∂z)⁻¹ (∂F/∂p) ṗ at the converged z (module docstring)."""
        F, _, mask, g, theta, ke, gauge = element_state(z, design, system, material, nonlinear, 1.0)

        def residual_of(z_, design_):
            return residual(z_, design_, system, material, nonlinear)

        rhs = jax.jvp(lambda p: residual_of(z, p), (design,), (d_design,))[1]

        def matvec(v):
            return jax.jvp(lambda z_: residual_of(z_, design), (z,), (v,))[1]

        def linear(trans):
            def solve(_, b):
                fn = functools.partial(host_linear, trans)
                out = jax.ShapeDtypeStruct(b.shape, b.dtype)
                return jax.pure_callback(fn, out, z, F, ke, mask, g, theta, gauge, b, vmap_method="sequential")

            return solve

        return jax.lax.custom_linear_solve(matvec, -rhs, linear(False), transpose_solve=linear(True))

    @jax.custom_jvp
    def solved(design):
        return primal(design)

    @solved.defjvp
    def solved_jvp(primals, tangents):
        z, info = primal(primals[0])
        return (z, info), (tangent_of(primals[0], tangents[0], z), jnp.zeros_like(info))

    @jax.custom_jvp
    def given(design, z, info):
        return z, info

    @given.defjvp
    def given_jvp(primals, tangents):
        design, z, info = primals
        return (z, info), (tangent_of(design, tangents[0], z), jnp.zeros_like(info))

    return solved, given


def solution(design, system, material, nonlinear: bool, steps: int = 2, tol: float = 1e-10, max_iterations: int = 20, z=None, info=None):
    """(z* (n,), info (3,)) of ``design`` (may be traced); see :data:`INFO`.

    Differentiable with respect to every real field of the design by the adjoint method
    (module docstring). With ``z``, ``info`` (a converged state solved on the host for
    this design, :func:`host_newton_state`) the Newton program is not run. Non-convergence
    raises :class:`ConvergenceError` from the host (under ``jit`` wrapped by JAX's runtime
    error, whose message names it).
    """
    solved, given = _solution_map(system, material, nonlinear, steps, float(tol), max_iterations)
    return solved(design) if z is None else given(design, z, info)


def host_newton_state(design, system, material, nonlinear: bool, steps: int, tol: float, max_iterations: int):
    """(z, info) of a concrete design by :func:`swgjax.fem._solve.host_newton` (no callbacks)."""
    z, history, _ = host_newton(system, design, material, nonlinear, steps, tol, max_iterations)
    return z, np.array([history[-1].residual, len(history), z[-1]])
