"""The objective: its settings (:class:`Objective`) and Σ weight·term over the terms of
:mod:`optim._terms` (nominal) and :mod:`optim._robust` (over as-built gears).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import swgjax

from ._load import Load, load_terms
from ._robust import Robust, robust_terms
from ._teeth import Teeth, teeth
from ._terms import LOAD_TERMS, TERMS, teeth_terms

DEFAULT_WEIGHTS = {"uniformity": 1.0, "interference": 10.0, "engagement": 1.0, "contact": 1.0}
DEFAULT_CHANCE_WEIGHT = 10.0
"""The weight of ``chance`` when a ``[robust]`` table is given and the weights omit it."""


@dataclasses.dataclass(frozen=True)
class Objective:
    """Settings of the objective; lengths in mm as in ``swgjax`` (converted to µm inside).

    Attributes:
        weights: {term: weight ≥ 0}; terms not listed have weight 0 (see :data:`TERMS`).
        model: the clearance model of the objective (:class:`swgjax.Analytic` or
            :class:`swgjax.FE`; the unmasked continuous extension is always used). With
            the FE model :func:`optim.optimize` runs an analytic stage first
            (:func:`analytic_counterpart`).
        zone_deg: the working zone φ ≤ zone_deg (deg) whose teeth must stay engaged.
        engage_width: δ, width of the smooth engagement weight S(o/δ), mm.
        engage_depth: d_Z, the radial overlap every zone tooth must keep, mm.
        j_min: interference margin, mm (clearance below it is penalized, both flanks).
        softness: ε, width of the smooth hinges and of the contact count, mm.
        mean_target: j_target of the ``mean`` term, mm.
        contact_threshold: j_t of the ``contact`` count, mm.
        stress_allow: σ_allow of the ``stress`` term, MPa.
        youngs_modulus: E of the FS, MPa.
        positions: WG positions per tooth pitch at which the ``interference`` term
            looks (1: the tooth angles of one WG position). Every tooth passes every φ
            as the WG turns, and a tip corner entering engagement can dip between the
            tooth angles; more positions penalize that too (at that many times the cost).
        robust: the as-built gears of a tolerance-aware objective, or None.
        face_width: the cup's face width (:class:`swgjax.FaceWidth`), or None (the planar
            problem). With it every term is the face-width average of the term at each
            section (docs/theory.md §13), so that the whole face width shares the load.
        load: the gear under load (:class:`optim.Load`: the reduced contact model of the
            base design), or None; the terms of :data:`optim.LOAD_TERMS` need it.
    """

    weights: tuple[tuple[str, float], ...] = tuple(DEFAULT_WEIGHTS.items())
    model: object = swgjax.Analytic("arclength:softmin", masked=False)  # swgjax.Analytic or swgjax.FE
    zone_deg: float = 60.0
    engage_width: float = 0.010
    engage_depth: float = 0.020
    j_min: float = 0.0
    softness: float = 1e-4
    mean_target: float = 0.002
    contact_threshold: float = 0.005
    stress_allow: float = 400.0
    youngs_modulus: float = 206e3
    positions: int = 1
    robust: Robust | None = None
    face_width: swgjax.FaceWidth | None = None
    load: Load | None = None

    def __post_init__(self):
        weights = dict(self.weights)
        if self.load is not None and not isinstance(self.load, Load):
            raise ValueError(f"load={self.load!r} is invalid: allowed is None or an optim.Load")
        if self.load is None and any(weights.get(n, 0.0) for n in LOAD_TERMS):
            on = ", ".join(n for n in LOAD_TERMS if weights.get(n, 0.0))
            raise ValueError(f"weight of {on} > 0 needs a [load] table (the reduced contact model they are computed on)")
        if self.load is not None and self.face_width is not None:
            raise ValueError("face_width with load is invalid: the contact model is of one section; allowed is one of the two")
        if self.face_width is not None and not isinstance(self.face_width, swgjax.FaceWidth):
            raise ValueError(f"face_width={self.face_width!r} is invalid: allowed is None or a swgjax.FaceWidth")
        if self.face_width is not None and self.robust is not None:
            raise ValueError("face_width with robust is invalid: the as-built gears are of one section; allowed is one of the two")
        if self.robust is not None and not isinstance(self.robust, Robust):
            raise ValueError(f"robust={self.robust!r} is invalid: allowed is None or an optim.Robust")
        if self.robust is not None and "chance" not in weights:
            weights["chance"] = DEFAULT_CHANCE_WEIGHT
        if self.robust is None and weights.get("chance", 0.0):
            raise ValueError("weight of chance > 0 needs a [robust] table (the tolerances it is a chance over)")
        for name, w in weights.items():
            if name not in TERMS:
                raise ValueError(f"unknown objective term {name!r}: allowed are " + ", ".join(TERMS))
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w >= 0):
                raise ValueError(f"weight of {name}={w!r} is invalid: allowed is a finite number >= 0")
        if not any(w > 0 for w in weights.values()):
            raise ValueError("all objective weights are 0: allowed is at least one weight > 0")
        object.__setattr__(self, "weights", tuple((n, float(w)) for n, w in weights.items()))
        kind = swgjax.model_kind(self.model)  # a TypeError for anything else
        if kind == "fem" and self.robust is not None:
            raise ValueError("robust with the FE model is invalid: the as-built gears act on the analytic model (kind = \"analytic\")")
        if kind != "analytic" and self.load is not None:
            raise ValueError(f'load with the {kind} model is invalid: the gaps move with the analytic clearances (kind = "analytic")')
        if kind == "fem" and self.face_width is not None:
            raise ValueError("face_width with the FE model is invalid: a study over the sections runs on the analytic model (kind = \"analytic\")")
        positive = ("engage_width", "softness", "contact_threshold", "stress_allow", "youngs_modulus")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} is invalid: allowed is a finite number > 0")
        if not 0 < self.zone_deg <= 90:
            raise ValueError(f"zone_deg={self.zone_deg!r} is invalid: allowed is 0 < zone_deg <= 90")
        if isinstance(self.positions, bool) or not isinstance(self.positions, int) or self.positions < 1:
            raise ValueError(f"positions={self.positions!r} is invalid: allowed is an integer >= 1")
        if not (math.isfinite(self.engage_depth) and self.engage_depth >= 0):
            raise ValueError(f"engage_depth={self.engage_depth!r} is invalid: allowed is a finite number >= 0 mm")


def between_angles(design, positions: int) -> np.ndarray:
    """``positions`` φ per tooth pitch over [0, π/2] (the tooth angles among them), rad."""
    return np.linspace(0.0, math.pi / 2, positions * (design.z_flex // 4) + 1)


def analytic_counterpart(model):
    """The model of the first stage of an FE study: arc length with the FE model's metric
    and softmin temperature (``model`` itself if it is not the FE)."""
    if swgjax.model_kind(model) != "fem":
        return model
    return swgjax.Analytic(f"arclength:{model.metric}", tau=model.tau, masked=False)


def objective_terms(design, objective: Objective = Objective()) -> dict:
    """{term: value} of ``design`` for the terms with nonzero weight (µm-based units).

    The clearances are those of ``objective.model`` at its tooth angles. ``design`` may
    be traced.
    """
    return design_terms(teeth(design, objective.model), design, objective)


def design_terms(t: Teeth, design, objective: Objective) -> dict:
    """{term: value} from the nominal clearances ``t`` (µm) of ``design``: the terms of
    :func:`optim.teeth_terms`; with ``objective.robust`` the per-tooth terms become their
    expectations over the as-built gears and ``chance`` is added (:mod:`optim._robust`);
    with ``objective.face_width`` they are the face-width averages over its sections (``t``
    unused)."""
    if objective.face_width is not None:
        return face_width_terms(design, objective)
    terms = teeth_terms(t, design, objective, between_clearances(design, objective))
    weights = dict(objective.weights)
    if objective.load is not None:
        terms |= load_terms(design, objective.load, weights)
    if objective.robust is None:
        return terms
    robust = robust_terms(design, objective)
    return terms | {n: v for n, v in robust.items() if weights.get(n, 0.0)}


def face_width_terms(design, objective: Objective) -> dict:
    """{term: Σ_s w_s·term at section s}: the terms of each section of
    ``objective.face_width`` (its own w0(z) and CS taper, :func:`swgjax.section_design`)
    weighted by the section's share of the face width."""
    face = objective.face_width
    planar = dataclasses.replace(objective, face_width=None)
    out: dict = {}
    for z, share in zip(face.positions, face.weights):
        section = swgjax.section_design(design, float(z), face)
        for name, value in design_terms(teeth(section, planar.model), section, planar).items():
            out[name] = out.get(name, 0.0) + float(share) * value
    return out


def between_clearances(design, objective: Objective) -> Teeth | None:
    """The analytic clearances at :func:`between_angles` where the ``interference`` term
    looks (``objective.positions`` > 1), else None. The FE model keeps the tooth angles:
    its mesh holds one WG position."""
    if objective.positions == 1 or swgjax.model_kind(objective.model) == "fem" or dict(objective.weights).get("interference", 0.0) == 0:
        return None
    return teeth(design, objective.model, between_angles(design, objective.positions))


def total(terms: dict, objective: Objective):
    """Σ weight·term."""
    weights = dict(objective.weights)
    return sum(weights[name] * value for name, value in terms.items())


def objective_value(design, objective: Objective = Objective()):
    """The scalar objective Σ weight·term of ``design`` (differentiable)."""
    return total(objective_terms(design, objective), objective)
