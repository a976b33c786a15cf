"""Sweep files: the .npz archive and the CSV table of a :class:`SweepResult`.

Files use the design-file conventions: variables are named by their TOML keys with
angles in degrees (``pressure_angle_deg``); summary values stay in mm and rad.
"""

from __future__ import annotations

import csv
import math

import numpy as np

from .._design import FILE_UNITS
from .._io import design_to_toml, file_column, key_of_field, to_file_units


def file_columns(values: dict) -> dict[str, np.ndarray]:
    """The design variables under their TOML keys, angles converted to degrees."""
    return {key_of_field(k): to_file_units(k, v) for k, v in values.items()}


def save_npz(result, path) -> None:
    """All arrays of a :class:`SweepResult`; variables as ``var_<TOML key>``."""
    arrays = {f"var_{k}": v for k, v in file_columns(result.values).items()}
    arrays.update({f"summary_{k}": v for k, v in result.summary.items()})
    for k, v in (result.per_tooth or {}).items():
        arrays[f"tooth_{k}"] = v
    arrays.update(
        phi=result.phi,
        valid=result.valid,
        invalid_index=np.array([i for i, _ in result.invalid], dtype=np.int64),
        invalid_reason=np.array([r for _, r in result.invalid], dtype=str),
        base_design_toml=np.array(design_to_toml(result.base)),
        method=np.array(result.method),
    )
    np.savez_compressed(path, **arrays)


def save_csv(result, path) -> None:
    """One row per design: index, variables, valid, summary fields, reason if invalid.

    Headers carry units (``min_plus [mm]``, ``module [mm]``; ``pressure_angle_deg`` names
    its own; counts and coefficients have none). Angles converted to degrees are written
    to 12 decimals, so a 15° bound reads 15.0, not 14.999999999999998 (the .npz keeps
    every bit).
    """
    from ._metrics import UNITS

    columns = file_columns(result.values)
    reasons = dict(result.invalid)
    variables = [file_column(k) for k in result.values]
    summary = [f"{k} [{UNITS[k]}]" if k in UNITS else k for k in result.summary]
    header = ["index", *variables, "valid", *summary, "reason"]
    degrees = [FILE_UNITS[k] == "deg" for k in result.values]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for i in range(len(result.valid)):
            cells = (repr(round(float(v[i]), 12) if deg else float(v[i])) for v, deg in zip(columns.values(), degrees))
            row = [i, *cells, int(result.valid[i])]
            row += [_cell(v[i]) for v in result.summary.values()]
            w.writerow(row + [reasons.get(i, "")])


def _cell(x) -> str:
    if np.issubdtype(np.asarray(x).dtype, np.integer):
        return str(int(x))
    return "" if not math.isfinite(x) else repr(float(x))
