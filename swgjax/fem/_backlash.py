"""The FE backlash: per-tooth clearances of the FE model as a differentiable function.

``backlash(design, options)`` meshes a fixed topology (tooth counts, resolution), places
its nodes by :func:`node_coordinates` of the (possibly traced) design, solves by Newton
and differentiates by the adjoint (:mod:`swgjax.fem._adjoint`), and post-processes the
deformed flanks in JAX (:mod:`swgjax.fem._post`). It works under ``jax.grad``,
``jax.jacrev``, ``jax.jvp`` and ``jit`` with respect to every real field of the design.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .._design import Design
from .._units import integer, number
from ._adjoint import host_newton_state, solution
from ._mesh import LEVELS, Resolution, build_mesh, check_design, layout, node_coordinates, validate_inputs
from ._post import FE_METRICS, FLANK_SAMPLES, SOFTMIN_TAU, MeshIndex, flank_clearances, neutral
from ._solve import Material
from ._system import SUPPORTS, check_support, fe_system, to_global


@dataclasses.dataclass(frozen=True)
class Options:
    """Settings of the FE backlash (hashable: a static argument under ``jit``).

    Attributes:
        resolution: a key of :data:`LEVELS` (``coarse``, ``default``, ``fine``) or a
            :class:`Resolution`.
        nonlinear: geometrically nonlinear (total Lagrangian) or small-strain model.
        support: ``rollers`` or ``surface``; ``None`` is rollers for roller generators
            and surface for the cosine cam (formulation §7).
        metric: ``tip``, ``min`` or ``softmin`` over the deformed flank.
        tau: softmin temperature, mm.
        flank_samples: samples of the flank window (``min``, ``softmin``).
        steps: load steps of the nonlinear solve.
        tol: Newton tolerance on ‖F_free‖/F_scale.
        max_iterations: Newton iterations per load step before ``ConvergenceError``.
        material: the FS material (u does not depend on E with displacement loading).
        masked: NaN clearances where a flank is not engaged (``False``: the finite,
            continuous extension, for objectives).
    """

    resolution: str | Resolution = "default"
    nonlinear: bool = True
    support: str | None = None
    metric: str = "min"
    tau: float = SOFTMIN_TAU
    flank_samples: int = FLANK_SAMPLES
    steps: int = 2
    tol: float = 1e-10
    max_iterations: int = 20
    material: Material = Material()
    masked: bool = True

    def __post_init__(self):
        if isinstance(self.resolution, str) and self.resolution not in LEVELS:
            raise ValueError(f"resolution={self.resolution!r} is invalid: allowed are {', '.join(LEVELS)} or a Resolution")
        if not isinstance(self.resolution, (str, Resolution)):
            raise ValueError(f"resolution={self.resolution!r} is invalid: allowed are {', '.join(LEVELS)} or a Resolution")
        if self.support is not None and self.support not in SUPPORTS:
            raise ValueError(f"support={self.support!r} is invalid: allowed are {', '.join(SUPPORTS)} or None")
        if self.metric not in FE_METRICS:
            raise ValueError(f"metric={self.metric!r} is invalid: allowed are {', '.join(FE_METRICS)}")
        number("tau", self.tau, low=0.0, low_open=True, unit="mm")
        integer("flank_samples", self.flank_samples, minimum=3)
        integer("steps", self.steps)
        number("tol", self.tol, low=0.0, low_open=True)
        integer("max_iterations", self.max_iterations)
        self.material.validate()

    @property
    def mesh_resolution(self) -> Resolution:
        return LEVELS[self.resolution] if isinstance(self.resolution, str) else self.resolution


class FEBacklash(NamedTuple):
    """Per-tooth FE results over the modelled tooth angles φ_k = Θ_k = 2πk/z_f + δ: for
    δ = 0 and δ = π/z_f those with 0 ≤ φ_k ≤ π/2 (the quarter), otherwise the z_f/2 of the
    half ring, −π/2 ≤ φ_k < π/2, ascending (shape (T,) each; the last three are scalars).
    Lengths in mm, angles in rad. Each tooth meets its CS space centred at φ_k z_f/z_b.

    Fields: ``phi``; ``j_plus``, ``j_minus`` (clearance of the flank facing increasing φ
    and of the other, by the metric; NaN where not engaged if ``masked``); ``engaged``,
    ``engaged_plus``, ``engaged_minus`` (radial overlap with the CS band [r_a2, r_f2]);
    ``overlap``, ``overlap_plus``, ``overlap_minus`` (its signed depth, mm); from the
    tooth-axis node on r_m: ``w`` = u·e_r, ``v`` = u·e_θ, ``theta_v`` = angle(x) − φ,
    ``phi1`` = angle(x), ``mu`` (tilt of the deformed neutral-line normal from the radius
    vector), ``rho`` = |x|; ``residual`` (relative Newton residual ‖F_free‖/F_scale of the
    last iterate), ``iterations`` (Newton iterates in total), ``scale`` (the support scale
    s: prescribed values s·w(Θ); 1 for the surface support).
    """

    phi: jax.Array  # undeformed FS tooth axis angle, rad
    j_plus: jax.Array  # clearance of the + flank by the metric, mm
    j_minus: jax.Array  # clearance of the − flank, mm
    engaged: jax.Array  # both flanks engaged
    engaged_plus: jax.Array
    engaged_minus: jax.Array
    overlap: jax.Array  # signed radial overlap depth of the tooth (both flanks), mm
    overlap_plus: jax.Array  # mm
    overlap_minus: jax.Array  # mm
    w: jax.Array  # u·e_r at the tooth-axis node on r_m, mm
    v: jax.Array  # u·e_θ there, mm
    theta_v: jax.Array  # angle(x) − φ there, rad
    phi1: jax.Array  # angle(x), rad
    mu: jax.Array  # tilt of the deformed neutral-line normal, rad
    rho: jax.Array  # |x| of the axis node, mm
    residual: jax.Array  # () relative Newton residual ‖F_free‖/F_scale of the last iterate
    iterations: jax.Array  # () Newton iterates in total
    scale: jax.Array  # () support scale s (prescribed values s·w(Θ); 1 for surface)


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


def check_offset(offset, z_flex: int) -> float:
    """The tooth offset δ as a float, rad; a one-line ``ValueError`` unless it is a
    concrete real number with 0 ≤ δ < 2π/z_f."""
    pitch = 2 * math.pi / z_flex
    allowed = f"allowed is a concrete float with 0 <= offset < 2*pi/z_flex = {pitch:.9g} rad"
    if isinstance(offset, bool) or not isinstance(offset, numbers.Real):
        raise ValueError(f"offset={offset!r} is invalid: {allowed}")
    if not (math.isfinite(offset) and 0.0 <= offset < pitch):
        raise ValueError(f"offset={float(offset)!r} rad is invalid: {allowed}")
    return float(offset)


def _concrete(design) -> bool:
    return not any(isinstance(a, jax.core.Tracer) for a in jax.tree_util.tree_leaves(design))


def check_inputs(design, options: Options) -> str:
    """Check what ``options`` fixes for ``design`` before any computation (tooth count a
    multiple of 4, the support for its generator); returns the support. One-line errors."""
    validate_inputs(design, options.mesh_resolution)
    return check_support(design, options.support)


def backlash(design, options: Options = Options(), offset: float = 0.0) -> FEBacklash:
    """Per-tooth FE clearances and neutral-layer fields of ``design`` (:class:`FEBacklash`).

    The nonlinear (or linear) FE model of the ring with its teeth at Θ_k = 2πk/z_f +
    ``offset`` (δ, rad, a concrete float with 0 ≤ δ < 2π/z_f; static): the quarter ring
    for δ = 0 and δ = π/z_f, the π-tied half ring otherwise (docs/fem.md, "The FE at any
    WG angle"). Meshed at ``options.resolution`` for the design's tooth counts, its nodes
    placed by the design, supported by ``options.support``; clearances by
    ``options.metric`` over the deformed flanks. Differentiable in every real field of the design (``jax.grad``, ``jacrev``,
    ``jvp``, ``jit``) by the adjoint method. Example::

        b = fem.backlash(swgjax.seed_design(), fem.Options(resolution="coarse"))
        g = jax.grad(lambda d: jnp.nansum(fem.backlash(d).j_plus))(swgjax.seed_design())

    A concrete design is checked for the FE model first (tooth count a multiple of 4, a
    meshable tooth, positive element Jacobians) with one-line errors, and a Newton
    failure raises :class:`ConvergenceError`; a traced one is checked on the host before
    its solve, and a failure comes as JAX's runtime error naming ConvergenceError
    (:func:`convergence_errors` turns it back into one).
    """
    return _backlash_at(design, options, check_offset(offset, design.z_flex), False)


def _backlash_at(design, options: Options, offset: float, half_ring: bool) -> FEBacklash:
    """:func:`backlash` at the checked ``offset``; ``half_ring`` forces the half ring."""
    support = check_inputs(design, options)
    lay = layout(design.z_flex, offset, half_ring)
    resolution = options.mesh_resolution
    mesh, system, index = topology(design.z_flex, design.z_circular, design.wave_generator, resolution, support, *lay)
    if not _concrete(design):
        return _backlash(design, options, support, lay, None, None)
    check_design(design, mesh)
    o = options
    z, info = host_newton_state(design, system, o.material, o.nonlinear, _steps(o), o.tol, o.max_iterations)
    return _backlash(design, options, support, lay, z, info)


def _steps(o: Options) -> int:
    return o.steps if o.nonlinear else 1


@functools.partial(jax.jit, static_argnums=(1, 2, 3))
def _backlash(design, o: Options, support: str, lay, z, info) -> FEBacklash:
    """The FE backlash of the layout ``lay`` from the converged state (z, info) solved on
    the host, or (None) solved by the Newton program (a traced design)."""
    mesh, system, index = topology(design.z_flex, design.z_circular, design.wave_generator, o.mesh_resolution, support, *lay)
    z, info = solution(design, system, o.material, o.nonlinear, _steps(o), o.tol, o.max_iterations, z, info)
    X = node_coordinates(design, system.recipe)
    u = to_global(z[: system.n_dofs], X, system)
    flanks = flank_clearances(design, X + u, index, o.metric, o.flank_samples, o.tau)
    neu = neutral(index, X, u)
    engaged = flanks.overlap >= 0
    j = jnp.where(engaged, flanks.j, jnp.nan) if o.masked else flanks.j
    return FEBacklash(
        phi=index.phi,
        j_plus=j[:, 1],
        j_minus=j[:, 0],
        engaged=engaged.all(-1),
        engaged_plus=engaged[:, 1],
        engaged_minus=engaged[:, 0],
        overlap=flanks.overlap.min(-1),
        overlap_plus=flanks.overlap[:, 1],
        overlap_minus=flanks.overlap[:, 0],
        **neu._asdict(),
        residual=info[0],
        iterations=info[1],
        scale=info[2],
    )
