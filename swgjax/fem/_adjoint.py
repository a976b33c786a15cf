"""The converged FE state z*(design) as a differentiable function of the design.

Forward: Newton with the sparse direct solver (:func:`swgjax.fem._solve.newton`), run on
the host through ``jax.pure_callback``. Derivatives: never through the Newton loop. At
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

from ._mesh import check_jacobians, node_coordinates
from ._solve import PERMUTATION, newton
from ._system import residual, state, tangent

INFO = ("residual", "iterations", "scale")
"""The entries of the info vector of :func:`solution`: relative residual of the last
Newton iterate, number of iterates, the support scale s."""


def _design(treedef, leaves):
    return jax.tree_util.tree_unflatten(treedef, [np.asarray(a) for a in leaves])


class _Factorizations:
    """SuperLU factorizations of ∂F/∂z at converged states, by state (a small cache)."""

    def __init__(self, size: int = 4):
        self.size, self.items = size, {}

    def get(self, system, material, nonlinear, z, design):
        key = (np.asarray(z).tobytes(), tuple(np.asarray(a).tobytes() for a in jax.tree_util.tree_leaves(design)))
        if key not in self.items:
            if len(self.items) >= self.size:
                self.items.pop(next(iter(self.items)))
            self.items[key] = spla.splu(tangent(state(z, design, system, material, nonlinear), system, material), permc_spec=PERMUTATION)
        return self.items[key]


@functools.lru_cache(maxsize=16)
def _solution_map(system, material, nonlinear: bool, steps: int, tol: float, max_iterations: int):
    """The custom-JVP function design ↦ (z*, info) of one static configuration."""
    factors = _Factorizations()
    shapes = (jax.ShapeDtypeStruct((system.n,), jnp.float64), jax.ShapeDtypeStruct((len(INFO),), jnp.float64))

    def host_solve(treedef, *leaves):
        design = _design(treedef, leaves)
        check_jacobians(node_coordinates(design, system.recipe, np), system.elements)
        z, history, _ = newton(system, design, material, nonlinear, steps, tol, max_iterations)
        return z, np.array([history[-1].residual, len(history), z[-1]])

    def host_linear(treedef, trans, z, b, *leaves):
        lu = factors.get(system, material, nonlinear, z, _design(treedef, leaves))
        return lu.solve(np.asarray(b), trans="T" if trans else "N")

    def primal(design):
        leaves, treedef = jax.tree_util.tree_flatten(design)
        return jax.pure_callback(functools.partial(host_solve, treedef), shapes, *leaves, vmap_method="sequential")

    @jax.custom_jvp
    def solution(design):
        return primal(design)

    @solution.defjvp
    def solution_jvp(primals, tangents):
        (design,), (d_design,) = primals, tangents
        z, info = primal(design)
        leaves, treedef = jax.tree_util.tree_flatten(design)

        def F(z_, design_):
            return residual(z_, design_, system, material, nonlinear)

        rhs = jax.jvp(lambda p: F(z, p), (design,), (d_design,))[1]

        def matvec(v):
            return jax.jvp(lambda z_: F(z_, design), (z,), (v,))[1]

        def linear(trans):
            def solve(_, b):
                out = jax.ShapeDtypeStruct(b.shape, b.dtype)
                fn = functools.partial(host_linear, treedef, trans)
                return jax.pure_callback(fn, out, z, b, *leaves, vmap_method="sequential")

            return solve

        dz = jax.lax.custom_linear_solve(matvec, -rhs, linear(False), transpose_solve=linear(True))
        return (z, info), (dz, jnp.zeros_like(info))

    return solution


def solution(design, system, material, nonlinear: bool, steps: int = 2, tol: float = 1e-10, max_iterations: int = 20):
    """(z* (2N + 1,), info (3,)) of ``design`` (may be traced); see :data:`INFO`.

    Differentiable with respect to every real field of the design by the adjoint method
    (module docstring). Non-convergence raises :class:`ConvergenceError` from the host.
    """
    return _solution_map(system, material, nonlinear, steps, float(tol), max_iterations)(design)
