"""The design space: named variables with bounds, and the smooth bijection into them.

Configs and reports name the variables by their design-file keys (``deformation``,
``roller_angle_deg``, ...) in file units (degrees for ``*_deg``); inside, a :class:`Space`
holds design fields and library units (mm, rad). Keys, fields and units are converted
only by ``swgjax`` (:func:`swgjax.field_of_key`, :func:`swgjax.key_of_field`,
:func:`swgjax.from_file_units`, :func:`swgjax.to_file_units`), at the boundary.

The optimizer works on unconstrained u ∈ ℝⁿ; the map

    x = lo + (hi − lo)·σ(u),        u = logit((x − lo)/(hi − lo)),

with σ the logistic function, is a smooth bijection ℝⁿ → (lo, hi) (open box), so every
iterate is a design inside the bounds.

A :class:`Space` is a pytree: the base design's real leaves and the bounds are data (so
one compiled optimizer step serves every base design and box of the same shape), the
variable fields and the base design's static fields are its structure.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import scipy.special

import swgjax

VARIABLES = tuple(swgjax.key_of_field(f) for f in swgjax.REAL_FIELDS)
"""The keys of the variables the optimizer may move (every real design field); every
field that is not a variable of a study is held at its base design's value."""

DEFAULT_BOUNDS = {
    "deformation": (0.8, 1.3),
    "roller_angle_deg": (10.0, 40.0),
    "addendum": (0.5, 1.2),
    "pressure_angle_deg": (14.5, 27.5),
}
"""The default variables w0*, β, h_a*, α and their bounds (file keys and units).

The issue asks for α ∈ [14.5°, 30°], but with h_a* = 1.2 and c* = 0.25 the CS space closes
at its root above α ≈ 27.6° (the box would hold invalid designs), so α stops at 27.5°.
"""


@dataclasses.dataclass(frozen=True, eq=False)
class Space:
    """Named design variables with bounds, over a base design whose other fields stay fixed.

    Attributes:
        base: the design that supplies every field that is not a variable.
        fields: the variables' design fields, in vector order.
        lower, upper: bounds in library units (mm, rad), shape (n,), lower < upper.

    Build it with :func:`make_space` (which validates the box); :attr:`names` are the
    variables' file keys.
    """

    base: swgjax.Design
    fields: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray

    @property
    def size(self) -> int:
        return len(self.fields)

    @property
    def names(self) -> tuple[str, ...]:
        """The variables' design-file keys (``roller_angle_deg``, ...), in vector order."""
        return tuple(swgjax.key_of_field(f) for f in self.fields)

    def design(self, x) -> swgjax.Design:
        """The design at variable vector ``x`` (library units, shape (n,) or (..., n)).

        A concrete vector gives a validated design; a traced one (or a batch) an
        unchecked design (:meth:`swgjax.Design.unchecked`).
        """
        if isinstance(x, jax.core.Tracer) or np.ndim(x) != 1:
            return swgjax.Design.unchecked(self.base, **{f: x[..., i] for i, f in enumerate(self.fields)})
        values = np.asarray(x, dtype=float)
        return dataclasses.replace(self.base, **{f: float(v) for f, v in zip(self.fields, values)})

    def values(self, design) -> np.ndarray:
        """The variable vector (library units) of a concrete design."""
        return np.array([float(np.asarray(getattr(design, f))) for f in self.fields])

    def to_file(self, x) -> np.ndarray:
        """Variables (library units, shape (..., n)) in file units (degrees for ``*_deg``)."""
        x = np.asarray(x, dtype=float)
        return np.stack([swgjax.to_file_units(f, x[..., i]) for i, f in enumerate(self.fields)], -1)

    def from_file(self, x) -> np.ndarray:
        """Variables in file units (shape (..., n)) in library units."""
        x = np.asarray(x, dtype=float)
        return np.stack([swgjax.from_file_units(f, x[..., i]) for i, f in enumerate(self.fields)], -1)

    def describe(self, field: str, value) -> str:
        """``key=value`` of one variable in file units (for messages)."""
        return f"{swgjax.key_of_field(field)}={float(swgjax.to_file_units(field, value)):.6g}"

    def to_box(self, u):
        """x = lo + (hi − lo)·σ(u): unconstrained u ↦ variables strictly inside the bounds.

        numpy in, numpy out (for reports: no compilation); jax arrays and tracers otherwise.
        """
        sigmoid = scipy.special.expit if isinstance(u, np.ndarray) else jax.nn.sigmoid
        return self.lower + (self.upper - self.lower) * sigmoid(u)

    def from_box(self, x):
        """u = logit((x − lo)/(hi − lo)), the inverse of :meth:`to_box`; x strictly inside."""
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        x = np.asarray(x, dtype=float)
        t = (x - lo) / (hi - lo)
        outside = ~((t > 0) & (t < 1))
        if outside.any():
            where = tuple(np.argwhere(outside)[0])
            i = where[-1]
            f = self.fields[i]
            lo_, hi_ = (float(swgjax.to_file_units(f, b)) for b in (lo[i], hi[i]))
            raise ValueError(f"start {self.describe(f, x[where])} is invalid: allowed is strictly inside its bounds ({lo_:g}, {hi_:g})")
        return np.log(t) - np.log1p(-t)


def _flatten(space: Space):
    children = ((jax.tree_util.GetAttrKey(n), getattr(space, n)) for n in ("base", "lower", "upper"))
    return tuple(children), space.fields


def _unflatten(fields, children) -> Space:
    space = object.__new__(Space)  # leaves may be tracers: no conversion, no validation
    for name, value in zip(("base", "lower", "upper"), children):
        object.__setattr__(space, name, value)
    object.__setattr__(space, "fields", fields)
    return space


jax.tree_util.register_pytree_with_keys(Space, _flatten, _unflatten)


def make_space(base: swgjax.Design, bounds: dict | None = None) -> Space:
    """A validated :class:`Space` over ``base`` with ``bounds`` {key: (lo, hi)} (file keys
    and units, e.g. ``roller_angle_deg = (10, 40)``; default :data:`DEFAULT_BOUNDS`).

    Raises ``ValueError`` for an unknown key (:func:`swgjax.field_of_key`), bounds that are
    not finite ordered pairs (:func:`swgjax.checked_bounds`) or a box that reaches outside
    the valid design space (:func:`swgjax.check_box`).
    """
    bounds = DEFAULT_BOUNDS if bounds is None else bounds
    if not bounds:
        raise ValueError("no design variables: allowed are one or more of " + ", ".join(VARIABLES))
    in_file_units = swgjax.checked_bounds({swgjax.field_of_key(k, real=True): v for k, v in bounds.items()}, "[variables]")
    fields = tuple(in_file_units)
    lower = np.array([float(swgjax.from_file_units(f, in_file_units[f][0])) for f in fields])
    upper = np.array([float(swgjax.from_file_units(f, in_file_units[f][1])) for f in fields])
    space = Space(base, fields, lower, upper)
    check_bounds(space)
    return space


def check_bounds(space: Space) -> None:
    """Raise if any corner, edge midpoint or random sample of the box is an invalid design
    (:func:`swgjax.check_box`); the message gives the point in file keys and units."""
    bounds = {f: (float(lo), float(hi)) for f, lo, hi in zip(space.fields, space.lower, space.upper)}
    swgjax.check_box(space.base, bounds, space.describe)
