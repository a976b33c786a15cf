"""``review``: every verdict on one design, in one result (docs/review.md)."""

from __future__ import annotations

from typing import Callable, NamedTuple

from .._validate import validate_design
from . import _checks
from ._checks import ReviewSettings, Verdict

CHECKS: tuple[tuple[str, Callable], ...] = (
    ("analytic model at the tooth angles", _checks.analytic_teeth),
    ("analytic model at every WG position", _checks.analytic_cycle),
    ("FE at the tooth angles and between them", _checks.fe),
    ("as-built gears over the full cycle", _checks.as_built),
    ("manufacturability", _checks.manufacturable),
    ("no-load output backlash", _checks.output),
)
"""(progress label, check) in the order the review runs and reports them."""

LOAD = ("contact FE from assembly to ±T_R", _checks.load)
"""The check of ``ReviewSettings.load``, run last."""

_SHARING = (_checks.fe, _checks.as_built, _checks.output)
"""The checks that share the FE solves, the corrected model and the as-built gears."""


class Review(NamedTuple):
    """The verdicts of one design (:func:`review`)."""

    design: object
    settings: ReviewSettings
    verdicts: tuple[Verdict, ...]

    @property
    def passed(self) -> bool:
        """Every judged verdict passed (a verdict not judged does not fail the review)."""
        return all(v.passed is not False for v in self.verdicts)

    def verdict(self, name_start: str) -> Verdict:
        """The verdict whose name starts with ``name_start``."""
        return next(v for v in self.verdicts if v.name.startswith(name_start))


def review(design, settings: ReviewSettings = ReviewSettings(), progress=None) -> Review:
    """Every verdict on ``design`` (concrete; validated first) under ``settings``.

    ``progress(message)``, if given, receives one line before each check.
    """
    validate_design(design)
    from ..fem._backlash import check_inputs
    from ..fem._model import FE

    check_inputs(design, FE(resolution=settings.fe_resolution))  # the FE's needs, before any computation
    verdicts, shared = [], _checks.Shared(design, settings)  # the FE solves, the corrected model, the as-built gears
    for label, check in CHECKS + ((LOAD,) if settings.load else ()):
        if progress is not None:
            progress(f"{label} ...")
        verdicts.append(check(design, settings, shared) if check in _SHARING else check(design, settings))
    return Review(design, settings, tuple(verdicts))
