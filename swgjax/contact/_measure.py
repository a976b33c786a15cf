"""What a converged contact state reports (docs/contact.md §2): torque and its parts,
contact forces per tooth, pressure, roller loads, stresses, penetration."""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import numpy as np

from .._geometry import geometry
from ..fem._element import batched_cauchy, compiled_von_mises, tables
from ..fem._post import rim_von_mises
from ..fem._system import local_forces
from ._newton import Equilibrium
from ._problem import Problem


class State(NamedTuple):
    """One load state of the gear (the full ring: b and both halves counted). N, N·m, MPa."""

    psi: float  # hub rotation, rad
    torque: float  # T: the hub's torque on the FS (the cup's moment), N·m
    contact_torque: float  # minus the moment of the contact forces on the FS, N·m
    roller_torque: float  # minus the moment of the roller reactions on the FS, N·m
    tooth_force: np.ndarray  # (T,) |contact force| per tooth of the half ring, N (its π-image carries the same)
    tooth_torque: np.ndarray  # (T,) each tooth's share of contact_torque (and its image's), N·m
    point_force: np.ndarray  # (P,) |force| per candidate point, N
    point_radius: np.ndarray  # (P,) radius of each candidate point (deformed; a CS corner's: of its closest FS point), mm
    point_pressure: np.ndarray  # (P,) contact force per flank length / b at each Gauss point, MPa (on the mesh's scale; 0 at the corners)
    peak_pressure: float  # the largest point_pressure, MPa
    roller_load: np.ndarray  # (R,) radial load of each roller of the half ring, N
    rim_max: float  # largest rim von Mises (singular at the sharp roots), MPa
    inner_max: float  # largest von Mises on the inner surface r_in (converges), MPa
    root_max: float  # largest von Mises in the teeth's first element layer at the root, MPa
    penetration: float  # largest penetration −c over the active points, mm (arc length ≥ normal)
    residual: float  # final ‖R_free‖/F_scale
    iterations: int

    @property
    def engaged(self) -> np.ndarray:
        """Indices of the loaded teeth (of the half ring)."""
        return np.flatnonzero(self.tooth_force > 0)


def _moment(x, f):
    """Σ moment about the origin in the Θ sense (from +y toward +x), N·mm per mm."""
    return float(np.sum(x[..., 1] * f[..., 0] - x[..., 0] * f[..., 1]))


@functools.lru_cache(maxsize=8)
def _compiled_forces(system, nonlinear: bool):
    return jax.jit(lambda q, X, material: local_forces(q, X, system, material, nonlinear)[0])


def _roller_groups(prob: Problem):
    """Inner-node indices of each roller patch (the prescribed nodes, by contiguous runs)."""
    on = np.flatnonzero(prob.prescribed)
    if not len(on):
        return []
    return np.split(on, np.flatnonzero(np.diff(on) > 1) + 1)


def measure(prob: Problem, eq: Equilibrium) -> State:
    """The :class:`State` of ``eq``."""
    c, system = prob.contact, prob.system
    b = c.face_width.width
    x = prob.X + eq.u
    inner = system.inner
    xi = x[inner]
    theta = np.arctan2(prob.X[inner, 0], prob.X[inner, 1])
    e_r = np.stack([np.sin(theta), np.cos(theta)], -1)
    e_t = np.stack([np.cos(theta), -np.sin(theta)], -1)
    f_cup = (-c.material.E * eq.nu * prob.weights)[:, None] * e_t  # uniform traction t = −E ν / r_in
    F = np.asarray(_compiled_forces(system, c.nonlinear)(eq.q, prob.X, c.material))
    prescribed = prob.prescribed
    f_roll = (F[2 * inner] * prescribed)[:, None] * e_r
    f_pt = eq.lam[:, None] * eq.points.normal
    scale = 2 * b / 1000.0  # both halves, face width, N·mm → N·m
    T = len(prob.phi)
    tooth_moment = np.zeros(T)
    np.add.at(tooth_moment, prob.points.tooth, eq.points.x[:, 1] * f_pt[:, 0] - eq.points.x[:, 0] * f_pt[:, 1])
    force = np.linalg.norm(f_pt, axis=-1) * b
    tooth_force = np.zeros(T)
    np.add.at(tooth_force, prob.points.tooth, force)
    gauss = prob.points.weight > 0  # the pressure of a Gauss point's share of its edge
    pressure = np.where((eq.lam > 0) & gauss, np.linalg.norm(f_pt, axis=-1) / np.where(gauss, prob.points.weight * eq.points.ds, 1.0), 0.0)
    groups = _roller_groups(prob) if system.support == "rollers" else []
    rim = rim_von_mises(prob.mesh, eq.u, c.material, c.nonlinear)
    return State(
        psi=eq.psi,
        torque=_moment(xi, f_cup) * scale,
        contact_torque=-_moment(eq.points.x, f_pt) * scale,
        roller_torque=-_moment(xi, f_roll) * scale,
        tooth_force=tooth_force,
        tooth_torque=-tooth_moment * scale,
        point_force=force,
        point_radius=eq.points.r,
        point_pressure=pressure,
        peak_pressure=float(pressure.max(initial=0.0)),
        roller_load=np.array([float(np.sum(F[2 * inner[g]])) * b for g in groups]),
        rim_max=rim.max,
        inner_max=rim.inner_max,
        root_max=_root_von_mises(prob, eq.u),
        penetration=float(np.max(-eq.points.c[eq.active], initial=0.0)),
        residual=eq.history[-1].residual,
        iterations=eq.iterations,
    )


def _root_von_mises(prob: Problem, u) -> float:
    """Largest von Mises at the Gauss points of the tooth elements on the root circle, MPa."""
    rf1 = float(geometry(prob.design, np).rf1)
    r = np.hypot(prob.X[prob.mesh.elements, 0], prob.X[prob.mesh.elements, 1])
    roots = np.flatnonzero((prob.mesh.tooth_of >= 0) & (r.min(1) < rf1 + 1e-6))
    _, dn = tables()
    m = prob.contact.material
    X = prob.X[prob.mesh.elements[roots]]
    vm = compiled_von_mises(batched_cauchy(X, u[prob.mesh.elements[roots]], float(m.E), float(m.nu), prob.contact.nonlinear, dn))
    return float(np.max(np.asarray(vm)))
