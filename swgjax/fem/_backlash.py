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

from .._backlash import Backlash
from .._design import Design
from ._adjoint import host_newton_state, solution
from ._mesh import Resolution, build_mesh, check_design, node_coordinates, validate_inputs
from ._model import FE
from ._post import MeshIndex, flank_clearances, neutral
from ._system import check_support, fe_system, to_global


@functools.lru_cache(maxsize=16)
def topology(z_flex: int, z_circular: int, wave_generator: str, resolution: Resolution, support: str):
    """(mesh, system, index) of one static configuration, meshed at the seed's real
    fields; :func:`node_coordinates` moves the nodes to any design with these counts."""
    reference = Design.unchecked(z_flex=z_flex, z_circular=z_circular, wave_generator=wave_generator)
    with jax.ensure_compile_time_eval():  # concrete even when first asked for under a trace
        mesh = build_mesh(reference, resolution)
        return mesh, fe_system(mesh, support), MeshIndex.of(mesh)


def _concrete(design) -> bool:
    return not any(isinstance(a, jax.core.Tracer) for a in jax.tree_util.tree_leaves(design))


def check_inputs(design, options: FE) -> str:
    """Check what ``options`` fixes for ``design`` before any computation (tooth count a
    multiple of 4, the support for its generator); returns the support. One-line errors."""
    validate_inputs(design, options.mesh_resolution)
    return check_support(design, options.support)


def backlash(design, options: FE = FE()) -> Backlash:
    """Per-tooth FE clearances and neutral-layer fields of ``design`` (a
    :class:`swgjax.Backlash` over the quarter's tooth angles φ_k = 2πk/z_f, 0 ≤ φ_k ≤ π/2).

    The nonlinear (or linear) FE model of the quarter ring, meshed at
    ``options.resolution`` for the design's tooth counts, its nodes placed by the design,
    supported by ``options.support``; clearances by ``options.metric`` over the deformed
    flanks. Differentiable in every real field of the design (``jax.grad``, ``jacrev``,
    ``jvp``, ``jit``) by the adjoint method. Example::

        b = swgjax.backlash(swgjax.seed_design(), model=swgjax.FE(resolution="coarse"))
        g = jax.grad(lambda d: jnp.nansum(swgjax.backlash(d, model=swgjax.FE()).j_plus))(swgjax.seed_design())

    A concrete design is checked for the FE model first (tooth count a multiple of 4, a
    meshable tooth, positive element Jacobians) with one-line errors, and a Newton
    failure raises :class:`ConvergenceError`; a traced one is checked on the host before
    its solve, and a failure comes as JAX's runtime error naming ConvergenceError
    (:func:`convergence_errors` turns it back into one).
    """
    support = check_inputs(design, options)
    resolution = options.mesh_resolution
    mesh, system, index = topology(design.z_flex, design.z_circular, design.wave_generator, resolution, support)
    if not _concrete(design):
        return _backlash(design, options, support, None, None)
    check_design(design, mesh)
    o = options
    z, info = host_newton_state(design, system, o.material, o.nonlinear, _steps(o), o.tol, o.max_iterations)
    return _backlash(design, options, support, z, info)


def _steps(o: FE) -> int:
    return o.load_steps if o.nonlinear else 1


@functools.partial(jax.jit, static_argnums=(1, 2))
def _backlash(design, o: FE, support: str, z, info) -> Backlash:
    """The FE backlash from the converged state (z, info) solved on the host, or (None)
    solved by the Newton program (a traced design)."""
    mesh, system, index = topology(design.z_flex, design.z_circular, design.wave_generator, o.mesh_resolution, support)
    z, info = solution(design, system, o.material, o.nonlinear, _steps(o), o.tol, o.max_iterations, z, info)
    X = node_coordinates(design, system.recipe)
    u = to_global(z[:-1], X, system)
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
