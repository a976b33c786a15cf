"""The review as text and as JSON."""

from __future__ import annotations

import dataclasses
import math

from .._io import design_to_dict
from ._review import Review

LABELS = {True: "PASS", False: "FAIL", None: "----"}


def format_review(r: Review) -> str:
    """One line per verdict (PASS / FAIL / ---- not judged, its name and key figure) and
    the overall result."""
    width = max(len(v.name) for v in r.verdicts)
    lines = [f"{LABELS[v.passed]}  {v.name:<{width}}  {v.figure}" for v in r.verdicts]
    judged = [v for v in r.verdicts if v.passed is not None]
    passed = sum(bool(v.passed) for v in judged)
    lines.append(f"review: {'PASS' if r.passed else 'FAIL'} ({passed} of {len(judged)} judged verdicts passed)")
    return "\n".join(lines)


def _clean(x):
    """JSON-ready: NaN and ±inf as null, tuples as lists."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def review_payload(r: Review) -> dict:
    """The ``--json`` payload: the design, the settings, the result and every verdict with its data."""
    s = r.settings
    settings = {
        "positions": s.positions,
        "fe_offsets": s.fe_offsets,
        "fe_resolution": s.fe_resolution,
        "model": {"kind": "analytic", **dataclasses.asdict(s.model)},
        "tolerances": None if s.tolerances is None else dataclasses.asdict(s.tolerances),
        "samples": s.samples,
        "seed": s.seed,
        "p_max": s.p_max,
        "min_land_mm": s.min_land,
        "strain_limit": s.strain_limit,
        "load": s.load,
        "rating_Nm": dataclasses.asdict(s.rating),
    }
    verdicts = [{"name": v.name, "passed": v.passed, "figure": v.figure, "data": v.data} for v in r.verdicts]
    return _clean({"design": design_to_dict(r.design), "settings": settings, "passed": r.passed, "verdicts": verdicts})
