"""The gear design pytree (formulation §1).

Every real-valued parameter is a differentiable leaf; tooth counts and the wave-generator
kind are static metadata. Lengths are in mm, angles in rad.
"""

from __future__ import annotations

import dataclasses
import math

import jax

from ._validate import validate_design

REAL_FIELDS = (
    "module",
    "pressure_angle",
    "addendum",
    "clearance",
    "shift_flex",
    "shift_circular",
    "deformation",
    "roller_angle",
    "rim_thickness",
)
STATIC_FIELDS = ("z_flex", "z_circular", "wave_generator")


@dataclasses.dataclass(frozen=True)
class Design:
    """A strain wave gear design.

    Attributes:
        module: module m, mm.
        z_flex: flexspline tooth count z_f (static).
        z_circular: circular-spline tooth count z_b > z_f, z_b − z_f even (static).
        pressure_angle: pressure angle α of both gears, rad.
        addendum: addendum coefficient h_a* of both gears.
        clearance: clearance coefficient c*.
        shift_flex: FS profile shift coefficient x_1.
        shift_circular: CS profile shift coefficient x_2.
        deformation: radial deformation coefficient w0*, so w0 = w0*·m.
        wave_generator: ``"four_roller"``, ``"two_roller"`` or ``"cosine"`` (static).
        roller_angle: four-roller contact half-angle β from the major axis, rad
            (ignored by the other generators).
        rim_thickness: FS rim thickness s_r under the root circle, mm.

    Concrete values are validated on construction (a clear ``ValueError`` names the
    parameter, its value and the allowed range). Traced values (under ``jit``, ``vmap``,
    ``grad``) are not validated here; :func:`swgjax.backlash` checks them at run time.
    Leaves may be arrays of a common shape: such a batched design is validated
    elementwise and can be fed to ``jax.vmap``.
    """

    module: jax.Array | float = 0.2
    z_flex: int = 140
    z_circular: int = 142
    pressure_angle: jax.Array | float = math.radians(20.0)
    addendum: jax.Array | float = 1.0
    clearance: jax.Array | float = 0.25
    shift_flex: jax.Array | float = 0.0
    shift_circular: jax.Array | float = 0.0
    deformation: jax.Array | float = 1.0
    wave_generator: str = "four_roller"
    roller_angle: jax.Array | float = math.radians(30.0)
    rim_thickness: jax.Array | float = 0.3

    def __post_init__(self):
        for name in REAL_FIELDS:
            value = getattr(self, name)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                object.__setattr__(self, name, float(value))
        validate_design(self)


def _flatten(design: Design):
    children = [(jax.tree_util.GetAttrKey(n), getattr(design, n)) for n in REAL_FIELDS]
    return children, tuple(getattr(design, n) for n in STATIC_FIELDS)


def _unflatten(static, leaves) -> Design:
    # No validation here: leaves may be tracers, cotangents, batched or sentinel objects.
    design = object.__new__(Design)
    for name, value in zip(STATIC_FIELDS + REAL_FIELDS, (*static, *leaves)):
        object.__setattr__(design, name, value)
    return design


jax.tree_util.register_pytree_with_keys(Design, _flatten, _unflatten)


def seed_design() -> Design:
    """The seed design of formulation §1 (m = 0.2 mm, 140/142 teeth, four-roller WG)."""
    return Design()
