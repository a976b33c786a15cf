"""Study configuration from TOML: variables and bounds, objective, optimizer.

Example (every table and key is optional; the values shown are the defaults)::

    [variables]             # design key = [lower, upper], file units (degrees for *_deg)
    deformation = [0.8, 1.3]
    roller_angle_deg = [10.0, 40.0]
    addendum = [0.5, 1.2]
    pressure_angle_deg = [14.5, 27.5]
    # a flank modification: K >= 4 coefficients in mm (not by default), start "zero" or
    # "conjugate" (circular only: the fitted conjugate CS space, see START)
    # circular_modification = { count = 8, bounds = [-0.01, 0.01], start = "zero" }

    [backlash]              # swgjax.Options of the objective's clearances (masked = false)
    method = "arclength:softmin"
    flank_samples = 32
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
    fidelity = "analytic"   # or "fem": then the FE stage of the [fem] table

    [robust]                # tolerance-aware objective (not by default), see docs/robust.md
    # w0 = 0.002            # sigmas as in swgjax tolerance (mm; roller_angle_deg, rollers_deg in deg)
    # pitch_flex = 0.002
    # samples = 256         # as-built gears per evaluation (common random numbers)
    # p_max = 0.01          # allowed interference probability over the full mesh cycle

    [fem]                   # the FE stage (fidelity = "fem"), see docs/optim.md
    resolution = "default"  # mesh of the FE objective: coarse, default, fine
    final_resolution = "fine"  # mesh of the final FE check of both optima
    steps = 40              # L-BFGS steps of the FE stage
    rtol = 1e-9
    max_iterations = 20     # Newton iterations per load step
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

import swgjax

from ._driver import Settings
from ._objective import Objective
from ._optimize import FESettings
from ._robust import Robust
from ._space import COEFFICIENT_KEYS, DEFAULT_BOUNDS, Space, coefficient_bounds, make_space

_TABLES = ("variables", "backlash", "objective", "optimizer", "fem", "robust")
STARTS = ("zero", "conjugate")
"""The starts of a flank modification: ``zero`` (the involute) or ``conjugate`` (the
conjugate CS space of the base design, fitted by K coefficients; circular only)."""
_MOVED = ("method", "flank_samples", "tau")  # [objective] keys that moved to [backlash]


class Config(NamedTuple):
    """A parsed study: the space over a base design, the objective, the optimizer and
    the FE stage (``optimize(*config)`` runs it)."""

    space: Space
    objective: Objective
    settings: Settings
    fem: FESettings = FESettings()


def _fields(cls, values: dict, table: str, hidden=()) -> dict:
    swgjax.check_keys(values, [f.name for f in dataclasses.fields(cls) if f.name not in hidden], f"[{table}]")
    return values


def backlash_options(table: dict) -> swgjax.Options:
    """The objective's :class:`swgjax.Options` from a ``[backlash]`` table: the keys given
    override the objective's defaults; ``masked`` is always False (the objective needs the
    continuous extension of the clearances)."""
    if table.get("masked", False) is not False:
        raise ValueError(f"[backlash]: masked={table['masked']!r} is invalid: the objective always uses masked = false")
    defaults = dataclasses.asdict(Objective().options)
    return swgjax.Options.from_dict({**defaults, **table, "masked": False}, "[backlash]")


def config_from_dict(values: dict, design: swgjax.Design | None = None) -> Config:
    """A validated :class:`Config` from a dict shaped like the TOML file (see module doc)."""
    unknown = sorted(set(values) - set(_TABLES))
    if unknown:
        raise ValueError(f"unknown table(s) {', '.join(unknown)}: allowed are {', '.join(_TABLES)}")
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
        raise ValueError(f"[objective]: {', '.join(moved)} moved to the [backlash] table (swgjax.Options): write them there")
    objective = _fields(Objective, objective, "objective", hidden=("options", "robust"))
    robust = robust_from_table(values["robust"]) if "robust" in values else None
    objective = Objective(**objective, options=backlash_options(values.get("backlash", {})), robust=robust)
    space = make_space(_start(base, starts, objective), variables)
    space.from_box(space.values(space.base))  # every start strictly inside its bounds
    settings = Settings(**_fields(Settings, dict(values.get("optimizer", {})), "optimizer"))
    if robust is not None and settings.fidelity != "analytic":
        raise ValueError(f"[robust] needs [optimizer] fidelity = \"analytic\", not {settings.fidelity!r}: the FE objective holds one WG position")
    fem = FESettings(**_fields(FESettings, dict(values.get("fem", {})), "fem"))
    return Config(space, objective, settings, fem)


def robust_from_table(table: dict) -> Robust:
    """The :class:`optim.Robust` of a ``[robust]`` table: the sigmas under the keys of
    ``swgjax tolerance`` (file units, see :meth:`swgjax.Tolerances.from_table`) and the
    fields of :class:`optim.Robust` (lengths in mm)."""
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
            options = STARTS if key == "circular_modification" else STARTS[:1]
            if start not in options:
                raise ValueError(f"[variables] {key} start={start!r} is invalid: allowed are " + ", ".join(map(repr, options)))
            value = {k: v for k, v in value.items() if k != "start"}
            starts[key] = (coefficient_bounds(key, value)[0], start)
        bounds[key] = value
    return bounds, starts


def _start(base: swgjax.Design, starts: dict, objective: Objective) -> swgjax.Design:
    """``base`` with each flank modification of the study at its start: K zeros (the
    involute) or the conjugate CS space fitted by K coefficients (:func:`conjugate_start`)."""
    fields = {f: np.zeros(k) if start == "zero" else conjugate_start(base, k, objective.options) for f, (k, start) in starts.items()}
    return dataclasses.replace(base, **fields)


def conjugate_start(design: swgjax.Design, count: int, options: swgjax.Options) -> np.ndarray:
    """The K = ``count`` CS coefficients (mm) fitted to the conjugate CS space of ``design``
    (zero backlash) for the positioning of ``options`` (formulation §8): the adapter to
    ``swgjax.conjugate_space(...).fitted``."""
    return np.asarray(swgjax.conjugate_space(design, method=options, backlash=0.0, count=count).fitted, dtype=float)


def load_config(path, design: swgjax.Design | None = None) -> Config:
    """Read a study TOML file; errors name the file, the key, its value and what is allowed."""
    values = swgjax.read_toml(path)
    try:
        return config_from_dict(values, design)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{path}: {e}") from None
