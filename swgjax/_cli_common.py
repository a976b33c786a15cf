"""Argument and output helpers shared by the CLI commands."""

from __future__ import annotations

import json
import math

import numpy as np

from ._design import seed_design
from ._io import load_design


def add_design_argument(parser) -> None:
    parser.add_argument("--design", metavar="FILE.toml", help="design file (default: the seed design)")


def design_from_args(args):
    return load_design(args.design) if args.design else seed_design()


def json_list(values, mask=None) -> list:
    """A JSON-ready list of floats, with null where ``mask`` is False or the value is NaN."""
    values = np.asarray(values, dtype=float)
    mask = np.ones(values.shape, bool) if mask is None else np.asarray(mask, bool)
    return [float(v) if m and math.isfinite(v) else None for v, m in zip(values.tolist(), mask.tolist())]


def write_json(path, payload) -> None:
    with open(path, "w") as f:
        json.dump(payload, f, indent=1)
        f.write("\n")
