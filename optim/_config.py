"""Study configuration from TOML: variables and bounds, objective, optimizer.

Example (every table and key is optional; the values shown are the defaults)::

    [variables]             # design key = [lower, upper], file units (degrees for *_deg)
    deformation = [0.8, 1.3]
    roller_angle_deg = [10.0, 40.0]
    addendum = [0.5, 1.2]
    pressure_angle_deg = [14.5, 27.5]
    # a flank modification: K >= 4 coefficients in mm (not by default), start "zero",
    # "design" (the --design's own K coefficients) or "conjugate" (circular only: the fitted
    # conjugate CS space, see STARTS)
    # circular_modification = { count = 8, bounds = [-0.01, 0.01], start = "zero" }

    [model]                 # the objective's clearance model (always unmasked)
    kind = "analytic"       # or "fem": an analytic stage, then the FE stage of [fe_stage]
    method = "arclength:softmin"  # and any other key of swgjax.Analytic (kind = "fem": of
    flank_samples = 32      # swgjax.FE: metric, resolution, load_steps, max_iterations, ...)
    tau = 1e-4

    [objective]
    zone_deg = 60.0         # the working zone that must stay engaged
    positions = 1           # WG positions per pitch of the interference term (1: the tooth angles)
    # ... any other field of optim.Objective (lengths in mm)

    [objective.weights]     # term = weight >= 0; terms not listed are off
    uniformity = 1.0
    interference = 10.0
    engagement = 1.0
    contact = 1.0

    [optimizer]
    name = "lbfgs"          # or "adam"
    steps = 200
    learning_rate = 0.05    # adam only
    gtol = 1e-6
    rtol = 1e-12
    starts = 1
    seed = 0

    [robust]                # tolerance-aware objective (not by default), see docs/robust.md
    # w0 = 0.002            # sigmas as in swgjax tolerance (mm; roller_angle_deg, rollers_deg in deg)
    # pitch_flex = 0.002
    # samples = 256         # as-built gears per evaluation (common random numbers)
    # p_max = 0.01          # allowed interference probability over the full mesh cycle

    [face_width]            # the cup's face width (not by default): every term averaged over
    # width = 4.0           # its sections, see docs/theory.md §13 (lengths in mm; the keys
    # length = 22.0         # of swgjax.FaceWidth)
    # sections = 5

    [load]                  # the gear under load (not by default): the load terms on the
    # resolution = "coarse" # reduced contact model, the keys of swgjax load's [contact]
    # stress_limit = 420.0  # table, see docs/optim.md "Load terms"; [load.rating] and
    #                       # [load.robust] (as [robust]) below it

    [fe_stage]              # the FE stage (kind = "fem"), see docs/optim.md
    steps = 40              # L-BFGS steps of the FE stage
    rtol = 1e-9
    check_resolution = "fine"  # mesh of the final FE check of both optima
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import numpy as np

import swgjax

from ._driver import Settings
from ._load import Load
from ._objective import Objective, analytic_counterpart
from ._optimize import FEStage
from ._robust import Robust
from ._space import COEFFICIENT_KEYS, DEFAULT_BOUNDS, Space, coefficient_bounds, make_space
from ._terms import LOAD_TERMS

_TABLES = ("variables", "model", "objective", "optimizer", "fe_stage", "robust", "face_width", "load", "review")  # [review]: read by swgjax review
STARTS = ("zero", "design", "conjugate")
"""The starts of a flank modification: ``zero`` (the involute), ``design`` (the base
design's own coefficients, of the same K) or ``conjugate`` (the conjugate CS space of the
base design, fitted by K coefficients; circular only)."""
_MOVED = ("method", "flank_samples", "tau")  # [objective] keys that moved to [model]
_FEM_TABLE = (
    "[fem] is replaced: the FE model's settings (resolution, max_iterations, ...) go in [model] "
    'with kind = "fem", the FE stage\'s L-BFGS settings in [fe_stage] (steps, rtol; final_resolution is check_resolution)'
)


class Config(NamedTuple):
    """A parsed study: the space over a base design, the objective (with its clearance
    model), the optimizer and the FE stage (``optimize(*config)`` runs it)."""

    space: Space
    objective: Objective
    settings: Settings
    fe_stage: FEStage = FEStage()


def _fields(cls, values: dict, table: str, hidden=()) -> dict:
    swgjax.check_keys(values, [f.name for f in dataclasses.fields(cls) if f.name not in hidden], f"[{table}]")
    return values


def objective_model(table: dict, design: swgjax.Design | None = None):
    """The objective's clearance model from a ``[model]`` table (:func:`swgjax.model_from_table`):
    the keys given override the defaults of its kind (for ``analytic`` and ``corrected`` the
    objective's ``arclength:softmin``); ``masked`` is always False (the objective needs the
    continuous extension of the clearances). ``corrected``: measured on ``design`` (FE
    solves); without a design, :func:`swgjax.corrected` with the table's settings bound."""
    if not isinstance(table, dict):
        raise ValueError("[model] must be a table")
    if table.get("masked", False) is not False:
        raise ValueError(f"[model]: masked={table['masked']!r} is invalid: the objective always uses masked = false")
    kind = table.get("kind", "analytic")
    defaults = {"method": Objective().model.method} if kind in ("analytic", "corrected") else {}
    values = {**defaults, **table, "masked": False}
    if kind == "corrected" and design is None:
        return swgjax.corrected_from_table(values, "[model]")
    return swgjax.model_from_table(values, "[model]", design=design)


def config_from_dict(values: dict, design: swgjax.Design | None = None) -> Config:
    """A validated :class:`Config` from a dict shaped like the TOML file (see module doc)."""
    swgjax.renamed_table(values, "backlash", "model")
    if "fem" in values:
        raise ValueError(_FEM_TABLE)
    swgjax.check_keys(values, _TABLES, noun="table")
    for table in _TABLES:
        if not isinstance(values.get(table, {}), dict):
            raise ValueError(f"[{table}] must be a table")
    base = swgjax.seed_design() if design is None else design
    variables, starts = _variables(values.get("variables") or DEFAULT_BOUNDS)
    objective = dict(values.get("objective", {}))
    weights = objective.pop("weights", None)
    if weights is not None:
        if not isinstance(weights, dict):
            raise ValueError("[objective.weights] must be a table of term = weight")
        objective["weights"] = tuple(weights.items())
    moved = [k for k in _MOVED if k in objective]
    if moved:
        raise ValueError(f"[objective]: {', '.join(moved)} moved to the [model] table: write them there")
    objective = _fields(Objective, objective, "objective", hidden=("model", "robust", "face_width", "load"))
    robust = robust_from_table(values["robust"]) if "robust" in values else None
    face_width = swgjax.FaceWidth.from_table(values["face_width"]) if "face_width" in values else None
    model = objective_model(values.get("model", {}))
    build = model if isinstance(model, functools.partial) else None  # the corrected model, measured last
    if build is not None:
        model = build.keywords["analytic"]
    if robust is not None and swgjax.model_kind(model) == "fem":
        raise ValueError('[robust] needs [model] kind = "analytic" or "corrected": the as-built gears act on the analytic model')
    fields = objective
    objective = Objective(**_without_load_terms(fields), model=model, robust=robust, face_width=face_width)
    load = load_from_table(values["load"], objective) if "load" in values else None
    space = make_space(_start(base, starts, objective), variables)
    space.from_box(space.values(space.base))  # every start strictly inside its bounds
    optimizer = dict(values.get("optimizer", {}))
    if "fidelity" in optimizer:
        raise ValueError('[optimizer] fidelity is replaced by [model] kind = "analytic" | "fem"')
    settings = Settings(**_fields(Settings, optimizer, "optimizer"))
    fe_stage = dict(values.get("fe_stage", {}))
    if "final_resolution" in fe_stage:
        raise ValueError("[fe_stage] final_resolution is renamed check_resolution")
    fe_stage = FEStage(**_fields(FEStage, fe_stage, "fe_stage"))
    if build is not None:  # every key checked: now the FE solves
        objective = dataclasses.replace(objective, model=build(space.base))
    if load is not None or "weights" in fields:
        objective = dataclasses.replace(objective, weights=fields.get("weights", objective.weights), load=None if load is None else load(space.base))
    return Config(space, objective, settings, fe_stage)


def _without_load_terms(fields: dict) -> dict:
    """The ``[objective]`` fields with the load terms' weights left out (their
    ``[load]`` table is built last; the whole objective is checked again then)."""
    weights = {n: w for n, w in fields.get("weights", ()) if n not in LOAD_TERMS}
    if "weights" not in fields:
        return fields
    return {**fields, "weights": tuple(weights.items()) or (("uniformity", 1.0),)}


def load_from_table(table: dict, objective: Objective):
    """The builder ``base design → optim.Load`` of a ``[load]`` table, every key checked:
    the keys of ``swgjax load``'s ``[contact]`` table (:meth:`swgjax.Contact.from_dict`),
    ``check_samples`` and ``check_seed`` (the final as-built check), a ``[load.rating]``
    table (:meth:`swgjax.Rating.from_dict`) and a ``[load.robust]`` table (as
    ``[robust]``: the as-built gears of the load terms)."""
    if swgjax.model_kind(objective.model) != "analytic":
        raise ValueError('[load] needs [model] kind = "analytic": the gaps move with the analytic clearances')
    if objective.face_width is not None:
        raise ValueError("[load] with [face_width] is invalid: the contact model is of one section; allowed is one of the two")
    table = dict(table)
    for sub in ("rating", "robust"):
        if not isinstance(table.get(sub, {}), dict):
            raise ValueError(f"[load.{sub}] must be a table")
    settings = {"rating": swgjax.Rating.from_dict(table.pop("rating", {}), "[load.rating]")}
    if "robust" in table:
        settings["robust"] = robust_from_table(table.pop("robust"))
    settings |= {k: table.pop(k) for k in ("check_samples", "check_seed") if k in table}
    contact = swgjax.Contact.from_dict(table, "[load]")
    for key, low in (("check_samples", 1), ("check_seed", 0)):  # before the build, as Load checks them
        if key in settings:
            swgjax.check_integer(f"[load] {key}", settings[key], low)
    return lambda design: Load.of(design, contact, objective.model, **settings)


def robust_from_table(table: dict) -> Robust:
    """The :class:`optim.Robust` of a ``[robust]`` table: the sigmas under the keys of
    ``swgjax tolerance`` (file units, see :meth:`swgjax.Tolerances.from_table`) and the
    fields of :class:`optim.Robust` (lengths in mm)."""
    if "tau" in table:
        raise ValueError("[robust] tau is removed: the chance constraint takes the hard minimum over the cycle, without a soft-minimum temperature")
    settings = {f.name for f in dataclasses.fields(Robust)} - {"tolerances"}
    sigmas = {k: v for k, v in table.items() if k not in settings}
    tolerances = swgjax.Tolerances.from_table(sigmas, "[robust]") if sigmas else Robust().tolerances
    return Robust(tolerances=tolerances, **{k: v for k, v in table.items() if k in settings})


def _variables(table: dict) -> tuple[dict, dict]:
    """The bounds of :func:`optim.make_space` from a ``[variables]`` table, and the start
    of each flank modification {field: (K, start)}."""
    bounds, starts = {}, {}
    for key, value in table.items():
        if key in swgjax.MODIFICATION_FIELDS and isinstance(value, dict):
            swgjax.check_keys(value, (*COEFFICIENT_KEYS, "start"), f"[variables] {key}")
            start = value.get("start", "zero")
            options = STARTS if key == "circular_modification" else STARTS[:2]
            if start not in options:
                raise ValueError(f"[variables] {key} start={start!r} is invalid: allowed are " + ", ".join(map(repr, options)))
            value = {k: v for k, v in value.items() if k != "start"}
            starts[key] = (coefficient_bounds(key, value)[0], start)
        bounds[key] = value
    return bounds, starts


def _start(base: swgjax.Design, starts: dict, objective: Objective) -> swgjax.Design:
    """``base`` with each flank modification of the study at its start: K zeros (the
    involute) or the conjugate CS space fitted by K coefficients (:func:`conjugate_start`)."""
    fields = {}
    for f, (k, start) in starts.items():
        if start == "design":
            own = np.asarray(getattr(base, f), dtype=float)
            if own.shape != (k,):
                raise ValueError(f"[variables] {f} start=\"design\" needs the design's own {f} of K={k}: it has K={own.shape[-1] if own.ndim else 0}")
            fields[f] = own
        else:
            fields[f] = np.zeros(k) if start == "zero" else conjugate_start(base, k, analytic_counterpart(objective.model))
    return dataclasses.replace(base, **fields)


def conjugate_start(design: swgjax.Design, count: int, model: swgjax.Analytic) -> np.ndarray:
    """The K = ``count`` CS coefficients (mm) fitted to the conjugate CS space of ``design``
    (zero backlash) for the positioning of the analytic ``model`` (docs/profiles.md): the
    adapter to ``swgjax.conjugate_space(...).fitted``."""
    return np.asarray(swgjax.conjugate_space(design, method=model, backlash=0.0, count=count).fitted, dtype=float)


def load_config(path, design: swgjax.Design | None = None) -> Config:
    """Read a study TOML file; errors name the file, the key, its value and what is allowed."""
    values = swgjax.read_toml(path)
    try:
        return config_from_dict(values, design)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{path}: {e}") from None
