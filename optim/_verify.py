"""Hard verification of a design: the ``min`` metric with dense flank sampling, no smoothing,
by the analytic backlash (:func:`verify`) or the nonlinear FE model (:func:`fe_verify`)."""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

import swgjax

from ._objective import between_angles
from ._teeth import UM


class Clearances(NamedTuple):
    """Per-tooth FE clearances of :func:`fe_verify` (numpy; NaN where not engaged)."""

    phi: np.ndarray  # tooth axis angle, rad
    j_plus: np.ndarray  # min clearance of the + flank, mm
    j_minus: np.ndarray  # the same, − flank
    engaged: np.ndarray  # both flanks engaged
    engaged_plus: np.ndarray
    engaged_minus: np.ndarray


class Verification(NamedTuple):
    """Interference and near-contact figures of one design (clearances in µm)."""

    backlash: swgjax.Backlash | Clearances  # per tooth, numpy (mm)
    engaged: int  # teeth with both flanks engaged
    interfering_plus: int  # engaged teeth with j₊ < −1e-9 mm
    interfering_minus: int  # the same for j₋
    min_plus: float  # smallest engaged j₊, µm
    min_minus: float  # smallest engaged j₋, µm
    within_5um: int  # engaged teeth with 0 ≤ j₊ ≤ 5 µm (the working flank)
    within_1um: int  # engaged teeth with 0 ≤ j₊ ≤ 1 µm

    @property
    def interference_free(self) -> bool:
        return self.interfering_plus == 0 and self.interfering_minus == 0

    @property
    def interfering_teeth(self) -> int:
        """Engaged teeth with j < −1e-9 mm on either flank."""
        b = self.backlash
        bad = (b.engaged_plus & (b.j_plus < -swgjax.CONTACT_TOL)) | (b.engaged_minus & (b.j_minus < -swgjax.CONTACT_TOL))
        return int(np.sum(bad))

    def spread(self, zone_deg: float) -> float:
        """max − min of j₊ over the engaged teeth with φ ≤ zone_deg (the working flank), µm."""
        b = self.backlash
        zone = b.engaged_plus & (b.phi <= np.radians(zone_deg) + 1e-12)
        return float(np.ptp(b.j_plus[zone])) * UM if zone.any() else float("nan")


VERIFY_OPTIONS = swgjax.Options("arclength:min", flank_samples=256)
"""The hard verification: the exact arc-length positioning, the ``min`` metric, dense samples."""


def verify(design, options: swgjax.Options = VERIFY_OPTIONS) -> Verification:
    """Per-tooth backlash of ``design`` by ``options`` (hard minimum) and its summary."""
    return _summary(swgjax.backlash(design, options=options), design)


def fe_verify(design, resolution: str = "fine") -> Verification:
    """The same by the nonlinear FE model with its default support (rollers for roller
    generators, surface for the cam), ``min`` metric, on the mesh ``resolution``
    (:func:`swgjax.fem.backlash`). A Newton solve that does not converge raises."""
    b = swgjax.fem.backlash(design, swgjax.fem.Options(resolution=resolution, metric="min"))
    return _summary(Clearances(*(np.asarray(getattr(b, f)) for f in Clearances._fields)), design)


def _summary(b, design) -> Verification:
    b = type(b)(*(np.asarray(x) for x in b))
    for j, engaged in ((b.j_plus, b.engaged_plus), (b.j_minus, b.engaged_minus)):
        if np.any(engaged & ~np.isfinite(j)):
            raise FloatingPointError(f"the backlash is NaN for an engaged flank of {design}")
    plus = swgjax.flank_summary(b.phi, b.j_plus, b.engaged_plus)
    minus = swgjax.flank_summary(b.phi, b.j_minus, b.engaged_minus)
    return Verification(
        backlash=b,
        engaged=int(np.sum(b.engaged)),
        interfering_plus=int(plus.interfering),
        interfering_minus=int(minus.interfering),
        min_plus=float(plus.min) * UM,
        min_minus=float(minus.min) * UM,
        within_5um=int(plus.within_5um),
        within_1um=int(plus.within_1um),
    )


class Between(NamedTuple):
    """The smallest clearance over every WG position, not only at the tooth angles (µm).

    As the wave generator turns every FS tooth passes every φ, so a design interferes if
    the clearance, a continuous function of φ, dips below 0 anywhere on [0, π/2]; the
    tooth angles of one WG position are a sample of it."""

    min_plus: float  # smallest engaged j₊ over the dense φ, µm
    phi_plus: float  # where, deg
    min_minus: float  # the same for j₋
    phi_minus: float
    positions: int  # φ samples per tooth pitch

    @property
    def interference_free(self) -> bool:
        return min(self.min_plus, self.min_minus) >= -swgjax.CONTACT_TOL * UM


def between_teeth(design, options: swgjax.Options = VERIFY_OPTIONS, positions: int = 128) -> Between:
    """:class:`Between` of ``design``: the backlash of ``options`` at ``positions`` φ per tooth
    pitch over [0, π/2] (the tooth angles among them)."""
    b = swgjax.backlash(design, between_angles(design, positions), options=options)
    plus = swgjax.flank_summary(np.asarray(b.phi), np.asarray(b.j_plus), np.asarray(b.engaged_plus))
    minus = swgjax.flank_summary(np.asarray(b.phi), np.asarray(b.j_minus), np.asarray(b.engaged_minus))
    return Between(float(plus.min) * UM, float(np.degrees(plus.argmin_phi)), float(minus.min) * UM, float(np.degrees(minus.argmin_phi)), positions)


class RobustCheck(NamedTuple):
    """An independent Monte Carlo of a design's interference over the full mesh cycle
    (fresh numpy samples, not the optimizer's), clearances in µm."""

    samples: int  # fresh valid as-built gears
    seed: int  # their numpy seed
    p_max: float  # the requirement
    interfering: int  # gears with worst clearance < 0 over the full cycle
    probability: Interval  # Clopper–Pearson (95 %) of interfering/samples
    median_worst: float  # median worst clearance over the full cycle, µm
    quantile_worst: float  # its p_max-quantile, µm
    linearization: float  # max (first-order − exact-global) worst on the check samples, µm
    screen: float  # gears with a first-order worst below this were re-run exactly, µm
    exact: int  # gears evaluated with the global deviations exact (check + screened)

    @property
    def passed(self) -> bool:
        """The upper Clopper–Pearson bound is ≤ p_max."""
        return self.probability.high <= self.p_max


def robust_check(
    design, robust, options: swgjax.Options = swgjax.Options(), *, samples: int = 100_000, seed: int = 1, check: int = 2000, positions: int | None = None
) -> RobustCheck:
    """Independent Monte Carlo (:func:`swgjax.tolerance_study`) of ``design`` under the
    tolerances of ``robust`` (an :class:`optim.Robust`): ``samples`` fresh gears from numpy
    seed ``seed`` (the optimizer draws from ``jax.random``) at ``positions`` WG angles per
    pitch (default: the robust model's).

    Every gear is first evaluated with every deviation to first order
    (``linearize="all"``). The first ``check`` gears are re-run with the global deviations
    exact; the largest amount b by which first order overstated their worst clearance
    sets the screen 2b + 0.1 µm, and every gear whose first-order worst lies below it is
    re-run exactly too, so that only gears with a margin of at least twice the largest
    error seen are judged by first order.
    """
    positions = robust.positions if positions is None else positions
    study = functools.partial(swgjax.tolerance_study, design, robust.tolerances, options=options, positions=positions)
    dev = swgjax.draw_tolerance_deviations(design, robust.tolerances, samples, seed)
    fast = study(samples, deviations=dev, linearize="all")
    worst = fast.worst["cycle"].copy()
    first = np.arange(min(check, samples))
    exact = study(len(first), deviations=swgjax.deviation_subset(dev, first), linearize="per_tooth").worst["cycle"]
    both = np.isfinite(exact) & np.isfinite(worst[first])
    bound = max(float(np.max(worst[first][both] - exact[both])) if both.any() else 0.0, 0.0)
    screen = 2 * bound + 1e-4
    rest = np.flatnonzero((worst < screen) & (np.arange(samples) >= len(first)))
    worst[first] = exact
    if len(rest):
        worst[rest] = study(len(rest), deviations=swgjax.deviation_subset(dev, rest), linearize="per_tooth").worst["cycle"]
    valid = fast.valid & np.isfinite(worst)
    bad = int(np.sum(worst[valid] < -swgjax.CONTACT_TOL))
    n = int(valid.sum())
    return RobustCheck(
        samples=n,
        seed=seed,
        p_max=robust.p_max,
        interfering=bad,
        probability=swgjax.clopper_pearson(bad, n, 0.95),
        median_worst=float(np.median(worst[valid])) * UM,
        quantile_worst=float(np.quantile(worst[valid], robust.p_max)) * UM,
        linearization=bound * UM,
        screen=screen * UM,
        exact=len(first) + len(rest),
    )
