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
FS teeth at one wave-generator position, through the one per-tooth function
:func:`swgjax.tooth_backlash` with the offsets ε_k (root) and ζ_k (CS space) as inputs.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import jax
import numpy as np

from .._backlash import tooth_backlash
from .._design import Design
from .._geometry import geometry
from .._options import Options
from .._summary import flank_summary, interfering
from .._units import integer, number
from .._validate import validate_design
from ._batch import all_leaves, invalid_designs, static_fields
from ._batch_map import batch_map
from ._statistics import NAN_INTERVAL, Interval, clopper_pearson, mean_interval, quantile_interval, wilson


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
            try:
                number(f.name, getattr(self, f.name), low=0.0)
            except ValueError:
                raise ValueError(f"tolerance {f.name}={getattr(self, f.name)!r} is invalid: allowed is a finite sigma >= 0") from None


@dataclasses.dataclass(frozen=True)
class ToleranceResult:
    """Monte Carlo of n samples around ``design`` (NaN / −1 rows for invalid samples).

    Attributes:
        design, tolerances, options, confidence: the inputs.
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
    options: Options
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


def full_circle(design: Design) -> np.ndarray:
    """All z_f FS tooth angles φ_k = 2πk/z_f, rad."""
    return 2 * math.pi * np.arange(design.z_flex) / design.z_flex


@functools.lru_cache(maxsize=16)
def _row_fn(static: tuple, options: Options):
    """Per-sample clearances of all z_f teeth with their pitch offsets (cached per config).

    A row holds the real design leaves and (z_f,) arrays ``phi`` (tooth angles, passed as
    data so that nothing is constant-folded differently from :func:`swgjax.backlash`),
    ``eps`` (FS root offsets) and ``zeta`` (CS space offsets), rad.
    """

    def row(x):
        design = Design.unchecked(**dict(static), **{k: v for k, v in x.items() if k not in ("phi", "eps", "zeta")})
        b = jax.vmap(lambda p, e, z: tooth_backlash(design, p, options, e, z))(x["phi"], x["eps"], x["zeta"])
        plus = flank_summary(b.phi, b.j_plus, b.engaged_plus)
        minus = flank_summary(b.phi, b.j_minus, b.engaged_minus)
        bad = interfering(b.j_plus, b.engaged_plus) | interfering(b.j_minus, b.engaged_minus)
        return {"j_plus": b.j_plus, "j_minus": b.j_minus, "min_plus": plus.min, "min_minus": minus.min, "interfering": bad.sum()}

    return row


def draw_deviations(design: Design, tolerances: Tolerances, n: int, seed: int) -> dict:
    """Normal deviates of every tolerance (``numpy.random.default_rng(seed)``).

    Pitch deviations are returned as angular offsets (rad): (n, z_f) arrays.
    """
    rng = np.random.default_rng(seed)
    t, z = tolerances, design.z_flex
    g = geometry(design, np)
    return {
        "w0": rng.normal(0.0, t.w0, n),
        "thickness_flex": rng.normal(0.0, t.thickness_flex, n),
        "space_circular": rng.normal(0.0, t.space_circular, n),
        "roller_angle": rng.normal(0.0, t.roller_angle, n),
        "pitch_flex": rng.normal(0.0, t.pitch_flex, (n, z)) / float(g.r1),
        "pitch_circular": rng.normal(0.0, t.pitch_circular, (n, z)) / float(g.r2),
    }


def deviated_fields(design: Design, dev: dict) -> dict:
    """``{design field: (n,)}`` of the deviated designs (w0, thickness/space as shifts, β)."""
    m, tan_a = float(design.module), math.tan(float(design.pressure_angle))
    return {
        "deformation": design.deformation + dev["w0"] / m,
        "shift_flex": design.shift_flex + dev["thickness_flex"] / (2 * m * tan_a),
        "shift_circular": design.shift_circular + dev["space_circular"] / (2 * m * tan_a),
        "roller_angle": design.roller_angle + dev["roller_angle"],
    }


def _check_inputs(design, tolerances, samples, options, confidence) -> None:
    if not isinstance(design, Design) or any(np.ndim(getattr(design, f)) for f in ("module", "deformation")):
        raise ValueError(f"design={design!r} is invalid: allowed is one concrete swgjax.Design")
    validate_design(design)
    if not isinstance(tolerances, Tolerances):
        raise ValueError(f"tolerances={tolerances!r} is invalid: allowed is a swgjax.Tolerances")
    if not any(getattr(tolerances, f.name) > 0 for f in dataclasses.fields(Tolerances)):
        raise ValueError(
            "tolerances are all 0: the study would evaluate the nominal design n times; allowed is at "
            "least one sigma > 0 (see swgjax.Tolerances)"
        )
    integer("samples", samples)
    if not isinstance(options, Options) or not options.masked:
        raise ValueError(f"options={options!r} is invalid: allowed is a swgjax.Options with masked=True")
    if not (isinstance(confidence, (int, float)) and 0 < confidence < 1):
        raise ValueError(f"confidence={confidence!r} is invalid: allowed is 0 < confidence < 1")


def _statistics(min_clearance, interfering_teeth, rows, confidence) -> dict:
    """Interference probability (Wilson, Clopper–Pearson), mean and quantiles of the min."""
    good = min_clearance[rows]
    good = good[np.isfinite(good)]  # a sample without any engaged flank has no minimum
    k_bad = int(np.sum(interfering_teeth[rows] > 0))
    out = {"probability": NAN_INTERVAL, "probability_exact": NAN_INTERVAL, "mean": NAN_INTERVAL, "quantiles": {}}
    if len(rows):
        out["probability"] = wilson(k_bad, len(rows), confidence)
        out["probability_exact"] = clopper_pearson(k_bad, len(rows), confidence)
    if len(good):
        out["mean"] = mean_interval(good, confidence)
        out["quantiles"] = {q: quantile_interval(good, q, confidence) for q in QUANTILES}
    return out


def tolerance_study(
    design: Design,
    tolerances: Tolerances,
    samples: int = 1000,
    *,
    seed: int = 0,
    options: Options = Options(),
    confidence: float = 0.95,
    chunk_size: int = 1024,
    devices=None,
    progress: bool = False,
) -> ToleranceResult:
    """Monte Carlo of the min clearance and the interference probability under tolerances.

    Args:
        design: the nominal design (concrete, unbatched).
        tolerances: the σ of each deviation (:class:`Tolerances`); at least one > 0.
        samples: number of Monte Carlo samples n ≥ 1.
        seed: seed of the normal deviates (numpy ``default_rng``).
        options: the backlash method and its settings (:class:`swgjax.Options`).
        confidence: level of every interval, in (0, 1).
        chunk_size, devices, progress: as for :func:`swgjax.sweep`.

    Samples whose deviated design is invalid (e.g. a pointed tooth) are reported by index
    and reason and left out of the statistics. The nominal design (zero deviations) is
    evaluated by the same compiled call; its teeth in [0, π/2] equal
    ``swgjax.backlash(design, options=options)`` bit for bit.
    """
    _check_inputs(design, tolerances, samples, options, confidence)
    n, z = int(samples), design.z_flex
    dev = draw_deviations(design, tolerances, n, seed)
    values = deviated_fields(design, dev)
    invalid = invalid_designs(design, values)
    valid = np.ones(n, bool)
    valid[[i for i, _ in invalid]] = False
    rows = np.flatnonzero(valid)

    # Row 0 is the nominal design (zero deviations), evaluated by the same compiled call.
    leaves = all_leaves(design, values, n)
    inputs = {k: np.concatenate([np.asarray(getattr(design, k), float)[None], v[rows]]) for k, v in leaves.items()}
    inputs["phi"] = np.broadcast_to(full_circle(design), (len(rows) + 1, z))
    inputs["eps"] = np.concatenate([np.zeros((1, z)), dev["pitch_flex"][rows]])
    inputs["zeta"] = np.concatenate([np.zeros((1, z)), dev["pitch_circular"][rows]])
    row = _row_fn(static_fields(design), options)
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
    return ToleranceResult(
        design=design,
        tolerances=tolerances,
        options=options,
        confidence=confidence,
        phi=full_circle(design),
        deviations=dev,
        valid=valid,
        invalid=invalid,
        nominal=nominal,
        **res,
        **_statistics(res["min_clearance"], res["interfering"], rows, confidence),
    )


