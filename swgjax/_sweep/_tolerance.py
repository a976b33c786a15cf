"""Tolerance Monte Carlo: normal manufacturing and assembly deviations around a design.

Deviations (each normal with mean 0 and the given σ, independent):

- ``w0``: the wave-generator size, mm (w0* changes by Δw0/m);
- ``thickness_flex`` / ``space_circular``: FS tooth thickness on r_1 and CS space width
  on r_2, mm, applied as profile shifts Δx = Δs / (2 m tan α) (so the tip and root radii
  move with them, as for a shift);
- ``pitch_flex`` / ``pitch_circular``: single pitch deviations, mm of arc on r_1 / r_2: an
  angular offset ε_k = Δ/r_1 of every FS tooth and ζ_k = Δ/r_2 of every CS space,
  positive toward increasing φ, drawn per tooth;
- ``roller_angle``: the four-roller contact angle β, rad (one value for all rollers).

With pitch errors the gear is no longer doubly symmetric, so each sample evaluates all z_f
FS teeth at one wave-generator position. Tooth k at φ_k = 2πk/z_f is reduced to the
quarter 0 ≤ φ ≤ π/2 by the gear's symmetries (rotation by π, mirror about the minor
axis); a mirrored tooth has its offsets negated and its two flanks swapped. Its root is
placed at φ + ε and it meets the CS space centred at φ z_f/z_b + ζ, via
:func:`swgjax.position` and the flank metric of :mod:`swgjax._clearance`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from scipy import stats

from .._backlash import backlash, parse_method
from .._clearance import flank_clearance
from .._design import Design
from .._geometry import geometry
from .._positioning import Solver, position
from .._summary import CONTACT_TOL
from ._batch import all_leaves, invalid_designs, static_fields, traced_design
from ._evaluate import batch_map


@dataclasses.dataclass(frozen=True)
class Tolerances:
    """Standard deviations of the deviations (mm, except ``roller_angle`` in rad)."""

    w0: float = 0.0  # wave-generator radial deformation w0, mm
    thickness_flex: float = 0.0  # FS tooth thickness on r_1, mm (via shift_flex)
    space_circular: float = 0.0  # CS space width on r_2, mm (via shift_circular)
    pitch_flex: float = 0.0  # FS single pitch deviation, mm of arc on r_1
    pitch_circular: float = 0.0  # CS single pitch deviation, mm of arc on r_2
    roller_angle: float = 0.0  # four-roller β, rad

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0):
                raise ValueError(f"tolerance {f.name}={value!r} is invalid: allowed is a finite sigma >= 0")


class Interval(NamedTuple):
    """An estimate with a two-sided confidence interval."""

    estimate: float
    low: float
    high: float


def wilson(k: int, n: int, confidence: float = 0.95) -> Interval:
    """Wilson score interval of a binomial proportion k/n."""
    z = stats.norm.ppf(0.5 + confidence / 2)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low = 0.0 if k == 0 else float(max(0.0, centre - half))  # exact ends, no round-off
    high = 1.0 if k == n else float(min(1.0, centre + half))
    return Interval(p, low, high)


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> Interval:
    """Exact (Clopper–Pearson) interval of a binomial proportion k/n."""
    a = 1 - confidence
    low = 0.0 if k == 0 else float(stats.beta.ppf(a / 2, k, n - k + 1))
    high = 1.0 if k == n else float(stats.beta.ppf(1 - a / 2, k + 1, n - k))
    return Interval(k / n, low, high)


def quantile_interval(x: np.ndarray, q: float, confidence: float = 0.95) -> Interval:
    """Sample q-quantile with a distribution-free interval from binomial order statistics."""
    x = np.sort(x)
    n = len(x)
    a = 1 - confidence
    lo = int(stats.binom.ppf(a / 2, n, q))  # rank (1-based) of the lower bound
    hi = int(stats.binom.ppf(1 - a / 2, n, q)) + 1
    low = x[lo - 1] if lo >= 1 else -np.inf
    high = x[hi - 1] if hi <= n else np.inf
    return Interval(float(np.quantile(x, q)), float(low), float(high))


def full_circle(design: Design) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All z_f teeth: (φ_k in [0, 2π), reduced angle in [0, π/2], mirror sign ±1)."""
    phi = 2 * math.pi * np.arange(design.z_flex) / design.z_flex
    half = np.mod(phi, math.pi)
    mirrored = half > math.pi / 2 + 1e-12
    return phi, np.where(mirrored, math.pi - half, half), np.where(mirrored, -1.0, 1.0)


@functools.lru_cache(maxsize=16)
def _row_fn(static: tuple, reduced: tuple, sign: tuple, method: str, options: tuple):
    """Per-sample clearances of all z_f teeth with their pitch offsets (cached)."""
    positioning, metric = parse_method(method)
    opts = dict(options)
    samples, tau = opts.get("flank_samples", 32), opts.get("tau", 1e-4)
    solver = Solver(opts.get("newton_iterations", 6), opts.get("quadrature_nodes", 24))
    reduced, sign = jnp.asarray(reduced), jnp.asarray(sign)

    def row(x):
        design = traced_design(static, x)
        rm = geometry(design).rm
        ratio = design.z_circular / design.z_flex

        def tooth(phi, s, eps, zeta):
            root = position(design, rm, phi + s * eps, positioning, solver)
            cs = phi + s * zeta * ratio  # CS space centre φ z_f/z_b + s ζ
            plus = flank_clearance(design, root, cs, 1.0, metric, samples, tau)
            minus = flank_clearance(design, root, cs, -1.0, metric, samples, tau)
            return plus.j, plus.engaged, minus.j, minus.engaged

        jp, ep, jm, em = jax.vmap(tooth)(reduced, sign, x["eps"], x["zeta"])
        mirrored = sign < 0  # physical + flank is the reduced − flank
        j_plus, e_plus = jnp.where(mirrored, jm, jp), jnp.where(mirrored, em, ep)
        j_minus, e_minus = jnp.where(mirrored, jp, jm), jnp.where(mirrored, ep, em)
        min_plus = jnp.min(jnp.where(e_plus, j_plus, jnp.inf))
        min_minus = jnp.min(jnp.where(e_minus, j_minus, jnp.inf))
        bad = (e_plus & (jnp.where(e_plus, j_plus, 0.0) < -CONTACT_TOL)) | (
            e_minus & (jnp.where(e_minus, j_minus, 0.0) < -CONTACT_TOL)
        )
        return {
            "j_plus": jnp.where(e_plus, j_plus, jnp.nan),
            "j_minus": jnp.where(e_minus, j_minus, jnp.nan),
            "min_plus": jnp.where(jnp.isfinite(min_plus), min_plus, jnp.nan),
            "min_minus": jnp.where(jnp.isfinite(min_minus), min_minus, jnp.nan),
            "interfering": jnp.sum(bad),
        }

    return row


@dataclasses.dataclass(frozen=True)
class ToleranceResult:
    """Monte Carlo of n samples around ``design`` (NaN / −1 rows for invalid samples).

    Attributes:
        design, tolerances, method, confidence: the inputs.
        phi: (z_f,) FS tooth angles over the full circle, rad.
        deviations: ``{name: (n,)}`` sampled Δw0, Δs_1, Δe_2 (mm), Δβ (rad), and
            ``pitch_flex``/``pitch_circular``: (n, z_f) angular offsets ε, ζ (rad).
        valid, invalid: which samples were evaluated; (index, reason) of the others.
        min_plus, min_minus, min_clearance: (n,) smallest clearance per flank / overall, mm.
        interfering: (n,) teeth with interference on an engaged flank (−1 if invalid).
        j_plus, j_minus: (n, z_f) per-tooth clearances, mm (NaN where not engaged).
        nominal: the same quantities for zero deviations, as a dict.
        probability: interference probability over valid samples, Wilson interval.
        probability_exact: the same with the Clopper–Pearson interval.
        mean: mean min clearance with a normal-theory interval (mm), over the valid
            samples that have an engaged flank.
        quantiles: ``{q: Interval}`` of the min clearance (order-statistic intervals).
    """

    design: Design
    tolerances: Tolerances
    method: str
    confidence: float
    phi: np.ndarray
    deviations: dict
    valid: np.ndarray
    invalid: list
    min_plus: np.ndarray
    min_minus: np.ndarray
    min_clearance: np.ndarray
    interfering: np.ndarray
    j_plus: np.ndarray
    j_minus: np.ndarray
    nominal: dict
    probability: Interval
    probability_exact: Interval
    mean: Interval
    quantiles: dict


QUANTILES = (0.001, 0.01, 0.05, 0.5, 0.95)


def tolerance_study(
    design: Design,
    tolerances: Tolerances,
    samples: int = 1000,
    *,
    seed: int = 0,
    method: str = "arclength",
    confidence: float = 0.95,
    chunk_size: int = 1024,
    devices=None,
    progress: bool = False,
    backlash_options=None,
) -> ToleranceResult:
    """Monte Carlo of the min clearance and the interference probability under tolerances.

    Args:
        design: the nominal design (concrete, unbatched).
        tolerances: the σ of each deviation (:class:`Tolerances`).
        samples: number of Monte Carlo samples n ≥ 1.
        seed: seed of the normal deviates (numpy ``default_rng``).
        method: backlash method (preset or ``"POSITIONING:METRIC"``).
        confidence: level of every interval, in (0, 1).
        chunk_size, devices, progress: as for :func:`swgjax.sweep`.
        backlash_options: ``flank_samples``, ``tau``, ``newton_iterations``,
            ``quadrature_nodes``.

    Samples whose deviated design is invalid (e.g. a pointed tooth) are reported by index
    and reason and left out of the statistics.
    """
    if not isinstance(tolerances, Tolerances):
        raise ValueError(f"tolerances={tolerances!r} is invalid: allowed is a swgjax.Tolerances")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples={samples!r} is invalid: allowed is an integer >= 1")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence={confidence!r} is invalid: allowed is 0 < confidence < 1")
    parse_method(method)
    options = dict(backlash_options or {})
    unknown = set(options) - {"flank_samples", "tau", "newton_iterations", "quadrature_nodes"}
    if unknown:
        raise ValueError(f"backlash_options {sorted(unknown)}: allowed are flank_samples, tau, newton_iterations, quadrature_nodes")
    jax.eval_shape(lambda: backlash(design, [0.0], method=method, **options))  # their values, now

    n, z = int(samples), design.z_flex
    geom = geometry(design, np)
    m, tan_a = float(design.module), math.tan(float(design.pressure_angle))
    rng = np.random.default_rng(seed)
    t = tolerances
    dev = {
        "w0": rng.normal(0.0, t.w0, n),
        "thickness_flex": rng.normal(0.0, t.thickness_flex, n),
        "space_circular": rng.normal(0.0, t.space_circular, n),
        "roller_angle": rng.normal(0.0, t.roller_angle, n),
        "pitch_flex": rng.normal(0.0, t.pitch_flex, (n, z)) / float(geom.r1),
        "pitch_circular": rng.normal(0.0, t.pitch_circular, (n, z)) / float(geom.r2),
    }
    values = {
        "deformation": design.deformation + dev["w0"] / m,
        "shift_flex": design.shift_flex + dev["thickness_flex"] / (2 * m * tan_a),
        "shift_circular": design.shift_circular + dev["space_circular"] / (2 * m * tan_a),
        "roller_angle": design.roller_angle + dev["roller_angle"],
    }
    phi, reduced, sign = full_circle(design)
    row = _row_fn(static_fields(design), tuple(reduced.tolist()), tuple(sign.tolist()), method, tuple(sorted(options.items())))

    invalid = invalid_designs(design, values)
    valid = np.ones(n, bool)
    valid[[i for i, _ in invalid]] = False
    rows = np.flatnonzero(valid)
    leaves = all_leaves(design, values, n)
    # Row 0 is the nominal design (zero deviations), evaluated by the same compiled call.
    inputs = {k: np.concatenate([[float(getattr(design, k))], v[rows]]) for k, v in leaves.items()}
    inputs["eps"] = np.concatenate([np.zeros((1, z)), dev["pitch_flex"][rows]])
    inputs["zeta"] = np.concatenate([np.zeros((1, z)), dev["pitch_circular"][rows]])
    out = batch_map(row, inputs, chunk_size=chunk_size, devices=devices, progress=progress, desc="tolerance")
    nominal = {k: v[0] for k, v in out.items()}
    nominal["min_clearance"] = float(np.fmin(nominal["min_plus"], nominal["min_minus"]))

    def full(name, fill, dtype=float):
        a = np.full((n,) + out[name].shape[1:], fill, dtype)
        a[rows] = out[name][1:]
        return a

    res = {k: full(k, np.nan) for k in ("min_plus", "min_minus", "j_plus", "j_minus")}
    res["interfering"] = full("interfering", -1, np.int64)
    res["min_clearance"] = np.fmin(res["min_plus"], res["min_minus"])

    good = res["min_clearance"][rows]
    good = good[np.isfinite(good)]  # a sample without any engaged flank has no minimum
    k_bad = int(np.sum(res["interfering"][rows] > 0))
    n_ok = max(len(rows), 1)
    if len(good):
        z_ = stats.norm.ppf(0.5 + confidence / 2)
        sem = float(np.std(good, ddof=1) / math.sqrt(len(good))) if len(good) > 1 else math.inf
        mean = Interval(float(np.mean(good)), float(np.mean(good) - z_ * sem), float(np.mean(good) + z_ * sem))
        quantiles = {q: quantile_interval(good, q, confidence) for q in QUANTILES}
    else:
        mean, quantiles = Interval(math.nan, math.nan, math.nan), {}
    if len(rows):
        prob, exact = wilson(k_bad, n_ok, confidence), clopper_pearson(k_bad, n_ok, confidence)
    else:
        prob = exact = Interval(math.nan, math.nan, math.nan)
    return ToleranceResult(
        design=design,
        tolerances=tolerances,
        method=method,
        confidence=confidence,
        phi=phi,
        deviations=dev,
        valid=valid,
        invalid=invalid,
        nominal=nominal,
        probability=prob,
        probability_exact=exact,
        mean=mean,
        quantiles=quantiles,
        **res,
    )
