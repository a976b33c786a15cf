"""Independent numpy/scipy reference of the backlash formulation (test oracle for swgjax)."""

from .numpy_backlash import (
    PRESETS,
    SEED,
    backlash,
    closing_angle,
    displacement,
    geometry,
    reference_backlash_design,
    root_position,
    tooth_phis,
)

__all__ = [
    "PRESETS",
    "SEED",
    "backlash",
    "closing_angle",
    "displacement",
    "geometry",
    "reference_backlash_design",
    "root_position",
    "tooth_phis",
]
