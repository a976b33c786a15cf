"""The design space: named variables with bounds, and the smooth bijection into them.

Variables are named by their design-TOML keys (``deformation``, ``roller_angle_deg``, ...)
and live in TOML units (angles in degrees). The optimizer works on unconstrained
u ∈ ℝⁿ; the map

    x = lo + (hi − lo)·σ(u),        u = logit((x − lo)/(hi − lo)),

with σ the logistic function, is a smooth bijection ℝⁿ → (lo, hi) (open box), so every
iterate is a design inside the bounds.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

import swgjax

VARIABLES = {
    # TOML key: (Design field, factor from TOML units to Design units)
    "deformation": ("deformation", 1.0),
    "roller_angle_deg": ("roller_angle", math.pi / 180),
    "addendum": ("addendum", 1.0),
    "pressure_angle_deg": ("pressure_angle", math.pi / 180),
    "shift_flex": ("shift_flex", 1.0),
    "shift_circular": ("shift_circular", 1.0),
    "clearance": ("clearance", 1.0),
    "rim_thickness": ("rim_thickness", 1.0),
}
"""The variables the optimizer may move; every other design field is held fixed."""

DEFAULT_BOUNDS = {
    "deformation": (0.8, 1.3),
    "roller_angle_deg": (10.0, 40.0),
    "addendum": (0.5, 1.2),
    "pressure_angle_deg": (14.5, 27.5),
}
"""The default variables w0*, β, h_a*, α and their bounds (TOML units).

The issue asks for α ∈ [14.5°, 30°], but with h_a* = 1.2 and c* = 0.25 the CS space closes
at its root above α ≈ 27.6° (the box would hold invalid designs), so α stops at 27.5°.
"""


@dataclasses.dataclass(frozen=True)
class Space:
    """Named design variables with bounds, over a base design whose other fields stay fixed.

    Attributes:
        base: the design that supplies every field that is not a variable.
        names: variable names (TOML keys, see :data:`VARIABLES`), in vector order.
        lower, upper: bounds in TOML units (degrees for ``*_deg``), lower < upper.
    """

    base: swgjax.Design
    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @property
    def size(self) -> int:
        return len(self.names)

    def design(self, x) -> swgjax.Design:
        """The design at variable vector ``x`` (TOML units, shape (n,) or (..., n); traceable)."""
        concrete = not isinstance(x, jax.core.Tracer) and np.ndim(x) == 1
        columns = [float(v) for v in np.asarray(x, dtype=float)] if concrete else [x[..., i] for i in range(self.size)]
        fields = {VARIABLES[n][0]: c * VARIABLES[n][1] for n, c in zip(self.names, columns)}
        return dataclasses.replace(self.base, **fields)

    def values(self, design) -> np.ndarray:
        """The variable vector (TOML units) of a concrete design."""
        return np.array([float(getattr(design, VARIABLES[n][0])) / VARIABLES[n][1] for n in self.names])

    def to_box(self, u):
        """x = lo + (hi − lo)·σ(u): unconstrained u ↦ variables strictly inside the bounds."""
        lo, hi = jnp.asarray(self.lower), jnp.asarray(self.upper)
        return lo + (hi - lo) * jax.nn.sigmoid(u)

    def from_box(self, x):
        """u = logit((x − lo)/(hi − lo)), the inverse of :meth:`to_box`; x strictly inside."""
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        x = np.asarray(x, dtype=float)
        t = (x - lo) / (hi - lo)
        outside = ~((t > 0) & (t < 1))
        if outside.any():
            i = int(np.argwhere(outside)[0][-1])
            value = x[tuple(np.argwhere(outside)[0])]
            raise ValueError(f"start {self.names[i]}={value:.6g} is invalid: allowed is strictly inside its bounds ({lo[i]:g}, {hi[i]:g})")
        return np.log(t) - np.log1p(-t)


def make_space(base: swgjax.Design, bounds: dict | None = None) -> Space:
    """A validated :class:`Space` over ``base`` with ``bounds`` {name: (lo, hi)} (TOML units).

    Raises ``ValueError`` for an unknown variable, non-finite or inverted bounds, or bounds
    that reach outside the valid design space.
    """
    bounds = dict(DEFAULT_BOUNDS if bounds is None else bounds)
    if not bounds:
        raise ValueError("no design variables: allowed are one or more of " + ", ".join(VARIABLES))
    for name, pair in bounds.items():
        if name not in VARIABLES:
            raise ValueError(f"unknown variable {name!r}: allowed are " + ", ".join(VARIABLES))
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ValueError(f"bounds of {name}={pair!r} are invalid: allowed is a pair [lower, upper] of numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"bounds of {name}=[{lo:g}, {hi:g}] are invalid: allowed are finite numbers with lower < upper")
    names = tuple(bounds)
    space = Space(base, names, tuple(float(bounds[n][0]) for n in names), tuple(float(bounds[n][1]) for n in names))
    check_bounds(space)
    return space


def check_bounds(space: Space) -> None:
    """Raise if any corner, edge midpoint or random sample of the box is an invalid design
    (:func:`swgjax.check_box`); the message gives the point in TOML units."""
    bounds = {VARIABLES[n][0]: (lo * VARIABLES[n][1], hi * VARIABLES[n][1]) for n, lo, hi in zip(space.names, space.lower, space.upper)}
    key = {VARIABLES[n][0]: n for n in space.names}
    swgjax.check_box(space.base, bounds, lambda field, v: f"{key[field]}={v / VARIABLES[key[field]][1]:.6g}")
