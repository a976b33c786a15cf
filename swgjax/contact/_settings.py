"""The settings of the contact model and the rating data of a load curve (docs/contact.md §1)."""

from __future__ import annotations

import dataclasses

from .._coning import FaceWidth
from .._infra._units import integer, known_keys, number
from ..fem._mesh import LEVELS, Resolution
from ..fem._solve import Material


@dataclasses.dataclass(frozen=True)
class Contact:
    """The contact FE under load (static, hashable). Lengths mm, stresses MPa, forces N.

    Attributes:
        face_width: the teeth on the cup: its ``width`` is the face width b (forces and
            torques are b times those per mm of thickness), its ``length`` the cup length
            L_c of the cup's torsional stiffness.
        cup_wall: s_c, the cup's wall; None: the rim thickness s_r.
        resolution: a key of ``swgjax.fem.LEVELS`` or a ``swgjax.fem.Resolution``.
        nonlinear: geometrically nonlinear (total Lagrangian), else small strain.
        material: the FS material (E in MPa).
        tol: Newton tolerance on the relative residual ‖R_free‖/F_scale.
        max_iterations: Newton iterations per step before a ``ConvergenceError``.
        stress_limit: largest von Mises stress on the rim's inner surface at assembly,
            MPa (the converged stress; the sharp roots are singular).
        bearing_limit: largest radial load on one roller at assembly, N.
        steps: load steps from first contact to the rated torque, each direction.
    """

    face_width: FaceWidth = FaceWidth()
    cup_wall: float | None = None
    resolution: str | Resolution = "default"
    nonlinear: bool = True
    material: Material = Material()
    tol: float = 1e-9
    max_iterations: int = 30
    stress_limit: float = 600.0
    bearing_limit: float = 800.0
    steps: int = 8

    def __post_init__(self):
        if not isinstance(self.face_width, FaceWidth):
            raise ValueError(f"face_width={self.face_width!r} is invalid: allowed is a swgjax.FaceWidth")
        if self.cup_wall is not None:
            number("cup_wall", self.cup_wall, low=0.0, low_open=True, unit="mm")
        if not isinstance(self.resolution, Resolution) and self.resolution not in LEVELS:
            raise ValueError(f"resolution={self.resolution!r} is invalid: allowed are {', '.join(LEVELS)} or a Resolution")
        number("tol", self.tol, low=0.0, low_open=True)
        integer("max_iterations", self.max_iterations, 2)
        number("stress_limit", self.stress_limit, low=0.0, low_open=True, unit="MPa")
        number("bearing_limit", self.bearing_limit, low=0.0, low_open=True, unit="N")
        integer("steps", self.steps, 2)
        self.material.validate()

    @property
    def mesh_resolution(self) -> Resolution:
        return LEVELS[self.resolution] if isinstance(self.resolution, str) else self.resolution

    @classmethod
    def from_dict(cls, table: dict, where: str = "[contact]", face_width: FaceWidth = FaceWidth()) -> Contact:
        """The settings of a ``[contact]`` table (its keys: the fields but ``face_width``
        and ``material``, which come from ``[face_width]`` and ``E``, ``nu``)."""
        keys = [f.name for f in dataclasses.fields(cls) if f.name not in ("face_width", "material")] + ["E", "nu"]
        known_keys(table, keys, where)
        values = {k: v for k, v in table.items() if k not in ("E", "nu")}
        try:
            return cls(face_width=face_width, material=Material(table.get("E", Material().E), table.get("nu", Material().nu)), **values)
        except (ValueError, TypeError) as e:
            raise ValueError(f"{where}: {e}") from None


@dataclasses.dataclass(frozen=True)
class Rating:
    """A gear's rated torque and the catalogue's knee torques, N·m (static, hashable).

    The defaults are those of a catalogue cup gear of similar pitch diameter to the seed
    (docs/contact.md §4). Lost motion is measured at ± ``lost_motion_fraction``·T_R.
    """

    rated: float = 8.9
    knee_1: float = 0.8
    knee_2: float = 2.0
    lost_motion_fraction: float = 0.04

    def __post_init__(self):
        number("rated", self.rated, low=0.0, low_open=True, unit="N·m")
        number("knee_1", self.knee_1, low=0.0, low_open=True, unit="N·m")
        number("knee_2", self.knee_2, low=0.0, low_open=True, unit="N·m")
        number("lost_motion_fraction", self.lost_motion_fraction, low=0.0, low_open=True)
        if not self.knee_1 < self.knee_2 < self.rated:
            raise ValueError(
                f"knee_1={self.knee_1!r}, knee_2={self.knee_2!r}, rated={self.rated!r} N·m are invalid: "
                "allowed is knee_1 < knee_2 < rated"
            )
        if not self.lost_motion_fraction < 1:
            raise ValueError(f"lost_motion_fraction={self.lost_motion_fraction!r} is invalid: allowed is 0 < it < 1")

    @property
    def lost_motion_torque(self) -> float:
        """T_LM = fraction·T_R, N·m."""
        return self.lost_motion_fraction * self.rated

    @classmethod
    def from_dict(cls, table: dict, where: str = "[rating]") -> Rating:
        known_keys(table, [f.name for f in dataclasses.fields(cls)], where)
        try:
            return cls(**table)
        except (ValueError, TypeError) as e:
            raise ValueError(f"{where}: {e}") from None
