"""Batches of designs given as arrays of field values around a base design.

A batch is ``{field: array of shape (n,)}`` over some real scalar fields of a base design;
the other fields (the flank modifications among them) keep the base values. Invalid elements are found with
:func:`swgjax.violations` (index and reason) before anything is evaluated, so that they
are reported instead of being computed into NaNs.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .._bounds import check_fields
from .._design import MODIFICATION_FIELDS, REAL_FIELDS, STATIC_FIELDS, Design
from .._validate import violations


def checked_values(values: Mapping) -> tuple[dict[str, np.ndarray], int]:
    """The batch as float arrays of a common length n ≥ 1, and n."""
    if not isinstance(values, Mapping) or not values:
        raise ValueError(f"values={values!r} is empty: allowed is a mapping of design field -> 1-D array")
    check_fields(values, "values")
    out = {k: np.asarray(v, dtype=float) for k, v in values.items()}
    lengths = {k: v.shape for k, v in out.items()}
    shapes = set(lengths.values())
    if len(shapes) != 1 or len(next(iter(shapes))) != 1 or next(iter(shapes))[0] < 1:
        raise ValueError(f"design values have shapes {lengths}: allowed are 1-D arrays of one common length >= 1")
    for k, v in out.items():
        if not np.all(np.isfinite(v)):
            bad = int(np.flatnonzero(~np.isfinite(v))[0])
            raise ValueError(f"values[{k!r}][{bad}]={v[bad]} is not finite: allowed are finite numbers")
    return out, len(next(iter(out.values())))


def invalid_designs(base: Design, values: Mapping[str, np.ndarray]) -> list[tuple[int, str]]:
    """(index, reason) of every invalid design of the batch, by :func:`swgjax.violations`.

    The batch is assembled without running the constructor's validation (which would
    raise at the first invalid element); ``violations`` then reports all of them.
    """
    return [(int(i), msg) for i, msg in violations(Design.unchecked(base, **values))]


def all_leaves(base: Design, values: Mapping[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
    """Every design leaf as an array with n rows (base values where not varied): the real
    fields (n,), the flank modifications (n, K) of the base design."""
    leaves = {f: np.broadcast_to(np.asarray(values.get(f, getattr(base, f)), float), (n,)) for f in REAL_FIELDS}
    for f in MODIFICATION_FIELDS:
        c = np.asarray(getattr(base, f), float)
        leaves[f] = np.broadcast_to(c, (n,) + c.shape)
    return leaves


def static_fields(design: Design) -> tuple[tuple[str, object], ...]:
    """The static fields of ``design`` as a hashable tuple (a compile-cache key)."""
    return tuple((f, getattr(design, f)) for f in STATIC_FIELDS)

