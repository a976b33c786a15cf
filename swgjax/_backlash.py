"""The public entry point: per-tooth backlash of a design by a named method."""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ._clearance import METRICS, flank_clearance
from ._geometry import geometry
from ._positioning import POSITIONINGS, Solver, position
from ._runtime_check import checked
from ._validate import is_concrete, validate_design

PRESETS = {
    "ivanov": ("ivanov", "centerline"),
    "shen": ("linear", "min"),
    "displacement": ("displacement", "tip"),
    "arclength": ("arclength", "min"),
}
"""The seed's four methods as (positioning, metric)."""


class Backlash(NamedTuple):
    """Per-tooth backlash; every field has the shape of ``phi``.

    Clearances are NaN where the flank is not engaged (out of radial overlap): mask them
    with ``engaged_plus``/``engaged_minus``. The NaN is a constant, so gradients of masked
    expressions (``jnp.where(engaged, j, 0)``) stay finite. ``overlap`` is the signed
    depth by which the metric's flank span reaches into the CS radial band [r_a2, r_f2]
    (engaged iff ≥ 0 on both flanks): a smooth measure for engagement weights.
    """

    phi: jax.Array  # undeformed FS tooth axis angle, rad
    j_plus: jax.Array  # clearance of the flank facing increasing φ, mm
    j_minus: jax.Array  # clearance of the other flank, mm
    engaged: jax.Array  # both flanks engaged
    engaged_plus: jax.Array  # the + flank is in radial overlap with the CS
    engaged_minus: jax.Array  # the − flank is in radial overlap with the CS
    overlap: jax.Array  # signed radial overlap depth of the tooth (both flanks), mm
    overlap_plus: jax.Array  # signed radial overlap depth of the + flank, mm
    overlap_minus: jax.Array  # signed radial overlap depth of the − flank, mm
    rho: jax.Array  # polar radius of the tooth root point, mm
    phi1: jax.Array  # polar angle of the tooth root point, rad
    mu: jax.Array  # tilt of the tooth axis from the radius vector, rad
    residual: jax.Array  # arc-length root residual |A(φ_1) − r_m φ|, mm (0 for others)


def parse_method(method: str) -> tuple[str, str]:
    """(positioning, metric) of a preset name or a ``"POSITIONING:METRIC"`` string."""
    if method in PRESETS:
        return PRESETS[method]
    positioning, sep, metric = method.partition(":")
    if not sep or positioning not in POSITIONINGS or metric not in METRICS:
        raise ValueError(
            f"method={method!r} is invalid: allowed is a preset ({', '.join(PRESETS)}) or "
            f"POSITIONING:METRIC with POSITIONING in {{{', '.join(POSITIONINGS)}}} and "
            f"METRIC in {{{', '.join(METRICS)}}}"
        )
    return positioning, metric


def tooth_angles(design) -> np.ndarray:
    """Undeformed FS tooth axis angles φ_k = 2πk/z_f with 0 ≤ φ_k ≤ π/2, rad."""
    return 2 * math.pi * np.arange(design.z_flex // 4 + 1) / design.z_flex


def backlash(
    design,
    phi=None,
    *,
    method: str = "arclength",
    flank_samples: int = 32,
    tau: float = 1e-4,
    newton_iterations: int = 4,
    quadrature_nodes: int = 16,
    implicit: bool = True,
    check: bool = True,
    masked: bool = True,
) -> Backlash:
    """Backlash of ``design`` at FS tooth angles ``phi`` by ``method``.

    Args:
        design: a :class:`swgjax.Design` (may be traced: works under ``jit``, ``vmap``
            and ``grad``).
        phi: undeformed tooth axis angles, rad, any shape; default the tooth positions
            0 ≤ φ_k ≤ π/2. The backlash is π-periodic in φ (φ is reduced into
            [−π/2, π/2] first) and φ → −φ mirrors it (j₊ and j₋ swap).
        method: a preset (``ivanov``, ``shen``, ``displacement``, ``arclength``) or
            ``"POSITIONING:METRIC"``, e.g. ``"arclength:tip"``.
        flank_samples: samples along the flank window for ``min`` and ``softmin``
            (window ends included; ``min`` refines the sampled minimum by Newton).
        tau: softmin temperature, mm; ``softmin`` ≥ ``min`` − τ·log(flank_samples).
        newton_iterations, quadrature_nodes: settings of the arc-length root solve.
        implicit: arc-length gradients by the implicit function theorem (else unrolled).
        check: validate a traced design at run time (raises an error naming the
            parameter; a concrete design is always validated before tracing).
        masked: NaN where a flank is not engaged (default). With ``False`` the fields
            hold the metric's continuous extension there instead (finite, smooth across
            the engagement boundary, but not a clearance): for smooth objectives.

    Returns:
        A :class:`Backlash` with per-tooth clearances (mm) and root positions.
    """
    positioning, metric = parse_method(method)
    if flank_samples < 2:
        raise ValueError(f"flank_samples={flank_samples} is invalid: allowed is an integer >= 2")
    if newton_iterations < 0 or quadrature_nodes < 1:
        raise ValueError(
            f"newton_iterations={newton_iterations}, quadrature_nodes={quadrature_nodes} are "
            "invalid: allowed are newton_iterations >= 0 and quadrature_nodes >= 1"
        )
    if not isinstance(tau, jax.core.Tracer) and not float(tau) > 0:
        raise ValueError(f"tau={tau} is invalid: allowed is tau > 0 mm")
    if phi is None:
        phi = tooth_angles(design)
    elif not isinstance(phi, jax.core.Tracer) and not np.all(np.isfinite(phi)):
        raise ValueError("phi contains non-finite values: allowed are finite angles in rad")
    if is_concrete(design):
        validate_design(design)  # e.g. built by tree_map, which skips the constructor
        check = False
    return _backlash(
        design,
        jnp.asarray(phi, dtype=float),
        tau,
        positioning=positioning,
        metric=metric,
        flank_samples=flank_samples,
        solver=Solver(newton_iterations, quadrature_nodes, implicit),
        check=check,
        masked=masked,
    )


@functools.partial(
    jax.jit, static_argnames=("positioning", "metric", "flank_samples", "solver", "check", "masked")
)
def _backlash(design, phi, tau, *, positioning, metric, flank_samples, solver, check, masked):
    if check:
        design = checked(design)
    rm = geometry(design).rm

    def one_tooth(p):
        # Double symmetry with z_b − z_f even: the tooth at φ + π meets the same
        # configuration (its CS space shifted by whole CS pitches), so reduce φ first.
        q = p - math.pi * jnp.round(p / math.pi)
        root = position(design, rm, q, positioning, solver)
        # both flanks through one traced flank function (half the compile time)
        both = jax.vmap(lambda side: flank_clearance(design, root, q, side, metric, flank_samples, tau))(
            jnp.asarray([1.0, -1.0])
        )
        engaged = both.engaged
        j = jnp.where(engaged, both.j, jnp.nan) if masked else both.j
        return Backlash(
            phi=p,
            j_plus=j[0],
            j_minus=j[1],
            engaged=engaged[0] & engaged[1],
            engaged_plus=engaged[0],
            engaged_minus=engaged[1],
            overlap=jnp.min(both.overlap),
            overlap_plus=both.overlap[0],
            overlap_minus=both.overlap[1],
            rho=root.rho,
            phi1=root.phi1,
            mu=root.mu,
            residual=root.residual,
        )

    flat = jax.vmap(one_tooth)(phi.reshape(-1))
    return jax.tree_util.tree_map(lambda x: x.reshape(phi.shape), flat)
