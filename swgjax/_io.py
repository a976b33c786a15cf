"""Design files: TOML with the keys of :data:`TOML_KEYS` (angles in degrees in files only)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np

from ._design import Design, seed_design

TOML_KEYS = (
    "module",
    "z_flex",
    "z_circular",
    "pressure_angle_deg",
    "addendum",
    "clearance",
    "shift_flex",
    "shift_circular",
    "deformation",
    "wave_generator",
    "roller_angle_deg",
    "rim_thickness",
)
_ANGLES = {"pressure_angle_deg": "pressure_angle", "roller_angle_deg": "roller_angle"}
_INTEGERS = ("z_flex", "z_circular")


def design_from_dict(values: dict) -> Design:
    """A design from a dict of TOML keys; missing keys take the seed values."""
    unknown = sorted(set(values) - set(TOML_KEYS))
    if unknown:
        raise ValueError(f"unknown design key(s) {', '.join(unknown)}: allowed are {', '.join(TOML_KEYS)}")
    fields = {}
    for key, value in values.items():
        if key in _INTEGERS:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{key}={value!r} is invalid: allowed is an integer")
            fields[key] = value
        elif key == "wave_generator":
            fields[key] = value
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{key}={value!r} is invalid: allowed is a number")
            fields[_ANGLES.get(key, key)] = math.radians(value) if key in _ANGLES else float(value)
    return dataclasses.replace(seed_design(), **fields)


def read_toml(path) -> dict:
    """The contents of a TOML file; a syntax error is a ``ValueError`` naming the file."""
    with open(path, "rb") as f:
        try:
            return tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"{path}: not a valid TOML file: {e}") from None


def load_design(path) -> Design:
    """Read a design TOML file (see :data:`TOML_KEYS`); missing keys take seed values."""
    values = read_toml(path)
    try:
        return design_from_dict(values)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def design_to_dict(design: Design) -> dict:
    """The TOML keys and values of a concrete, unbatched design (angles in degrees)."""
    out = {}
    for key in TOML_KEYS:
        name = _ANGLES.get(key, key)
        value = getattr(design, name)
        if key in _INTEGERS or key == "wave_generator":
            out[key] = value
        else:
            value = float(np.asarray(value))
            out[key] = math.degrees(value) if key in _ANGLES else value
    return out


def design_to_toml(design: Design) -> str:
    """TOML text of a design, readable by :func:`load_design` (floats in full precision)."""
    lines = []
    for key, value in design_to_dict(design).items():
        lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value!r}")
    return "\n".join(lines) + "\n"


def save_design(design: Design, path) -> None:
    """Write ``design`` as a TOML design file."""
    Path(path).write_text(design_to_toml(design))
