"""Hard verification of a design: the ``min`` metric with dense flank sampling, no smoothing,
by the analytic backlash (:func:`verify`) or the nonlinear FE model (:func:`fe_verify`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

import swgjax

from ._objective import between_angles
from ._teeth import UM


class Verification(NamedTuple):
    """Interference and near-contact figures of one design (clearances in µm)."""

    backlash: swgjax.Backlash  # per tooth, numpy (mm)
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


VERIFY_MODEL = swgjax.Analytic("arclength:min", flank_samples=256)
"""The hard verification: the exact arc-length positioning, the ``min`` metric, dense samples."""


def verify(design, model=VERIFY_MODEL) -> Verification:
    """Per-tooth backlash of ``design`` by ``model`` (hard minimum) and its summary."""
    return _summary(swgjax.backlash(design, model=model), design)


def fe_verify(design, resolution: str = "fine") -> Verification:
    """The same by the nonlinear FE model with its default support (rollers for roller
    generators, surface for the cam), ``min`` metric, on the mesh ``resolution``
    (:class:`swgjax.FE`). A Newton solve that does not converge raises."""
    return verify(design, swgjax.FE(resolution=resolution, metric="min"))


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


def between_teeth(design, model: swgjax.Analytic = VERIFY_MODEL, positions: int = 128) -> Between:
    """:class:`Between` of ``design``: the backlash of ``model`` at ``positions`` φ per tooth
    pitch over [0, π/2] (the tooth angles among them)."""
    b = swgjax.backlash(design, between_angles(design, positions), model)
    plus = swgjax.flank_summary(np.asarray(b.phi), np.asarray(b.j_plus), np.asarray(b.engaged_plus))
    minus = swgjax.flank_summary(np.asarray(b.phi), np.asarray(b.j_minus), np.asarray(b.engaged_minus))
    return Between(float(plus.min) * UM, float(np.degrees(plus.argmin_phi)), float(minus.min) * UM, float(np.degrees(minus.argmin_phi)), positions)
