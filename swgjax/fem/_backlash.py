"""The FE backlash: per-tooth clearances of the FE model as a differentiable function.

``backlash(design, model)`` (reached through :func:`swgjax.backlash` with an
:class:`swgjax.FE` model) meshes a fixed topology (tooth counts, resolution), places
its nodes by :func:`node_coordinates` of the (possibly traced) design, solves by Newton
and differentiates by the adjoint (:mod:`swgjax.fem._adjoint`), and post-processes the
deformed flanks in JAX (:mod:`swgjax.fem._post`). It works under ``jax.grad``,
``jax.jacrev``, ``jax.jvp`` and ``jit`` with respect to every real field of the design.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from .._backlash import Backlash, check_offset
from .._design import Design
from ._adjoint import host_newton_state, solution
from ._mesh import Resolution, build_mesh, check_design, layout, node_coordinates, validate_inputs
from ._model import FE
from ._post import MeshIndex, flank_clearances, neutral
from ._system import check_support, fe_system, to_global


@functools.lru_cache(maxsize=16)
def topology(z_flex: int, z_circular: int, wave_generator: str, resolution: Resolution, support: str, offset: float = 0.0, half_ring: bool = False):
    """(mesh, system, index) of one static configuration, meshed at the seed's real
    fields; :func:`node_coordinates` moves the nodes to any design with these counts.
    ``offset`` δ (rad, checked) places the teeth at 2πk/z_f + δ; ``half_ring`` models the
    half ring also at δ = 0 and π/z_f (where the quarter is exact: for tests)."""
    reference = Design.unchecked(z_flex=z_flex, z_circular=z_circular, wave_generator=wave_generator)
    with jax.ensure_compile_time_eval():  # concrete even when first asked for under a trace
        mesh = build_mesh(reference, resolution, layout=layout(z_flex, offset, half_ring))
        return mesh, fe_system(mesh, support), MeshIndex.of(mesh)


def _concrete(design) -> bool:
    return not any(isinstance(a, jax.core.Tracer) for a in jax.tree_util.tree_leaves(design))


def check_inputs(design, model: FE) -> str:
    """Check what ``model`` fixes for ``design`` before any computation (tooth count a
    multiple of 4, the support for its generator); returns the support. One-line errors."""
    validate_inputs(design, model.mesh_resolution)
    return check_support(design, model.support)


def backlash(design, model: FE = FE(), offset: float = 0.0) -> Backlash:
    """Per-tooth FE clearances and neutral-layer fields of ``design`` (a
    :class:`swgjax.Backlash`), reached through :func:`swgjax.backlash` with an FE model.

    The nonlinear (or linear) FE model of the ring with its teeth at Θ_k = 2πk/z_f +
    ``offset`` (δ, rad, a concrete float with 0 ≤ δ < 2π/z_f; static): the quarter ring
    for δ = 0 and δ = π/z_f (the teeth 0 ≤ φ_k ≤ π/2), the π-tied half ring otherwise (the
    z_f/2 teeth −π/2 ≤ φ_k < π/2; docs/fem.md, "The FE at any WG angle"). Meshed at
    ``model.resolution`` for the design's tooth counts, its nodes placed by the design,
    supported by ``model.support``; clearances by ``model.metric`` over the deformed
    flanks. Differentiable in every real field of the design (``jax.grad``, ``jacrev``,
    ``jvp``, ``jit``) by the adjoint method. Example::

        b = swgjax.backlash(swgjax.seed_design(), model=swgjax.FE(resolution="coarse"), offset=0.01)
        g = jax.grad(lambda d: jnp.nansum(swgjax.backlash(d, model=swgjax.FE()).j_plus))(swgjax.seed_design())

    A concrete design is checked for the FE model first (tooth count a multiple of 4, a
    meshable tooth, positive element Jacobians) with one-line errors, and a Newton
    failure raises :class:`ConvergenceError`; a traced one is checked on the host before
    its solve, and a failure comes as JAX's runtime error naming ConvergenceError
    (:func:`convergence_errors` turns it back into one).
    """
    return _backlash_at(design, model, check_offset(offset, design.z_flex), False)


def _backlash_at(design, model: FE, offset: float, half_ring: bool) -> Backlash:
    """:func:`backlash` at the checked ``offset``; ``half_ring`` forces the half ring."""
    support = check_inputs(design, model)
    lay = layout(design.z_flex, offset, half_ring)
    mesh, system, index = topology(design.z_flex, design.z_circular, design.wave_generator, model.mesh_resolution, support, *lay)
    if not _concrete(design):
        return _backlash(design, model, support, lay, None, None)
    check_design(design, mesh)
    o = model
    z, info = host_newton_state(design, system, o.material, o.nonlinear, _steps(o), o.tol, o.max_iterations)
    return _backlash(design, model, support, lay, z, info)


def _steps(o: FE) -> int:
    return o.load_steps if o.nonlinear else 1


@functools.partial(jax.jit, static_argnums=(1, 2, 3))
def _backlash(design, o: FE, support: str, lay, z, info) -> Backlash:
    
    mesh, system, index = topology(design.z_flex, design.z_circular, design.wave_generator, o.mesh_resolution, support, *lay)
    z, info = solution(design, system, o.material, o.nonlinear, _steps(o), o.tol, o.max_iterations, z, info)
    X = node_coordinates(design, system.recipe)
    u = to_global(z[: system.n_dofs], X, system)
    flanks = flank_clearances(design, X + u, index, o.metric, o.flank_samples, o.tau)
    neu = neutral(index, X, u)
    engaged = flanks.overlap >= 0
    j = jnp.where(engaged, flanks.j, jnp.nan) if o.masked else flanks.j
    return Backlash(
        phi=jnp.asarray(index.phi),
        j_plus=j[:, 1],
        j_minus=j[:, 0],
        engaged=engaged.all(-1),
        engaged_plus=engaged[:, 1],
        engaged_minus=engaged[:, 0],
        overlap=flanks.overlap.min(-1),
        overlap_plus=flanks.overlap[:, 1],
        overlap_minus=flanks.overlap[:, 0],
        rho=neu.rho,
        phi1=neu.phi1,
        mu=neu.mu,
        w=neu.w,
        v=neu.v,
        theta_v=neu.theta_v,
        residual=jnp.full(index.phi.shape, info[0]),
    )
