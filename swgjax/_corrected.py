"""The FE-corrected analytic model: the analytic clearances plus the FE − analytic difference.

Δ_s(φ) = j_s^FE(φ) − j_s^an(φ) is sampled by FE solves at N_FE WG positions per FS pitch
(the teeth shifted by δ_i = i·p/N_FE, :func:`swgjax.tooth_angles`), on the uniform grid
φ_g = −π/2 + g·p/N_FE of the half ring, and interpolated periodically (period π) by cubic
Hermite (Catmull–Rom) splines. A sample where either model leaves the flank unengaged
takes the nearest engaged sample's value, so an engaged run is interpolated from its own
samples only, never across an engagement change. The corrected clearance of any design x
is j_s^an(φ; x) + Δ_s(φ; x_ref): the correction is measured on the reference design
x_ref and held fixed (defect correction refreshes it: :func:`corrected`). Engagement,
overlaps and fields are the analytic model's.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from ._analytic_model import Analytic
from ._backlash import Backlash, backlash, reduce_angle
from ._units import integer


class Correction(NamedTuple):
    """Δ = FE − analytic on the half-ring grid (numpy), measured on one reference design."""

    phi: np.ndarray  # (G,) φ_g = −π/2 + g·h, rad, h = 2π/(z_f N_FE)
    delta: np.ndarray  # (G, 2) [+, −] FE − analytic, mm (filled where not both engaged)
    engaged: np.ndarray  # (G, 2) both models engage the flank there
    residual: float  # the largest relative Newton residual of the FE solves


@dataclasses.dataclass(frozen=True, eq=False)
class Corrected:
    """The FE-corrected analytic model (module docstring); built by :func:`corrected`.

    Attributes:
        analytic: the analytic part (its positioning and metric).
        fe: the FE model that measures the correction (:class:`swgjax.FE`).
        offsets: N_FE, FE solves per FS pitch.
        correction: Δ on the reference design.
        masked: NaN where the analytic model leaves a flank unengaged.
    """

    analytic: Analytic
    fe: object
    offsets: int
    correction: Correction
    masked: bool = True

    def _key(self):
        c = self.correction
        digest = hashlib.sha256(np.ascontiguousarray(c.delta).tobytes() + np.ascontiguousarray(c.phi).tobytes()).hexdigest()
        return (self.analytic, self.fe, self.offsets, self.masked, digest)

    def __hash__(self):
        return hash(self._key())

    def __eq__(self, other):
        return isinstance(other, Corrected) and self._key() == other._key()

    @property
    def metric(self) -> str:
        return self.analytic.metric

    @property
    def tau(self) -> float:
        return self.analytic.tau

    @property
    def flank_samples(self) -> int:
        return self.analytic.flank_samples


def _fill(values: np.ndarray, engaged: np.ndarray) -> np.ndarray:
    """``values`` (G,) with every unengaged sample set to the nearest engaged one's
    (periodically; 0 if none is engaged)."""
    idx = np.flatnonzero(engaged)
    if not len(idx):
        return np.zeros_like(values)
    g = np.arange(len(values))
    distance = np.abs(g[:, None] - idx[None, :])
    distance = np.minimum(distance, len(values) - distance)
    return values[idx[np.argmin(distance, axis=1)]]


def measure(design, analytic: Analytic, fe, offsets: int) -> Correction:
    """Δ = FE − analytic of ``design`` at ``offsets`` WG positions per pitch (module docstring)."""
    from .fem._backlash import backlash as fe_backlash

    integer("offsets", offsets)
    pitch = 2 * math.pi / design.z_flex
    h = pitch / offsets
    G = offsets * design.z_flex // 2
    delta, engaged = np.zeros((G, 2)), np.zeros((G, 2), bool)
    residual = 0.0
    for i in range(offsets):
        f = fe_backlash(design, dataclasses.replace(fe, masked=False), i * h)
        a = backlash(design, model=dataclasses.replace(analytic, masked=False), offset=i * h)  # the same teeth
        residual = max(residual, float(np.max(np.asarray(f.residual))))
        d = np.stack([np.asarray(f.j_plus) - np.asarray(a.j_plus), np.asarray(f.j_minus) - np.asarray(a.j_minus)], -1)
        both = np.stack([np.asarray(f.engaged_plus) & np.asarray(a.engaged_plus), np.asarray(f.engaged_minus) & np.asarray(a.engaged_minus)], -1)
        phi = np.asarray(f.phi)
        for sign in (1.0, -1.0):  # the quarter's teeth and their mirror images (flanks swapped)
            g = np.round((sign * phi + math.pi / 2) / h).astype(int) % G
            side = slice(None) if sign > 0 else slice(None, None, -1)
            delta[g], engaged[g] = d[:, side], both[:, side]
            if len(phi) == design.z_flex // 2:  # the half ring holds every tooth already
                break
    filled = np.stack([_fill(delta[:, s], engaged[:, s]) for s in range(2)], -1)
    return Correction(-math.pi / 2 + h * np.arange(G), filled, engaged, residual)


def corrected(design, analytic: Analytic = Analytic("arclength:min"), fe=None, offsets: int = 4, *, reference=None, tol: float = 1e-4) -> Corrected:
    """The corrected model with its correction measured on ``design`` (N_FE = ``offsets``;
    ``fe`` default: the nonlinear FE with the analytic metric, ``min`` for ``centerline``).

    Defect correction: with ``reference`` (a :class:`Corrected` measured on another
    design) the correction is re-measured on ``design``; the reference itself is returned
    when the two differ by at most ``tol`` (mm, 0.1 µm) everywhere (converged), else the new
    model.
    """
    from .fem._model import FE

    fe = FE(metric=analytic.metric if analytic.metric in ("tip", "min", "softmin") else "min") if fe is None else fe
    c = measure(design, analytic, fe, offsets)
    model = Corrected(analytic, fe, offsets, c)
    if reference is not None and np.max(np.abs(c.delta - reference.correction.delta)) <= tol:
        return reference
    return model


def correction_at(c: Correction, phi):
    """Δ (…, 2) [+, −] at material angles ``phi`` (rad, any shape), mm: periodic
    Catmull–Rom interpolation of the grid (module docstring); differentiable in φ."""
    G = len(c.phi)
    h = math.pi / G
    t = (reduce_angle(jnp.asarray(phi)) + math.pi / 2) / h
    i = jnp.floor(t)
    u = (t - i)[..., None]
    i = i.astype(int)
    table = jnp.asarray(c.delta)
    p0, p1, p2, p3 = (table[(i + k) % G] for k in (-1, 0, 1, 2))
    return p1 + 0.5 * u * (p2 - p0 + u * (2 * p0 - 5 * p1 + 4 * p2 - p3 + u * (3 * (p1 - p2) + p3 - p0)))


def corrected_backlash(design, phi, model: Corrected, check: bool = True) -> Backlash:
    """The corrected model's :class:`swgjax.Backlash` at ``phi`` (see :func:`swgjax.backlash`)."""
    a = backlash(design, phi, dataclasses.replace(model.analytic, masked=model.masked), check=check)
    d = correction_at(model.correction, a.phi)
    return a._replace(j_plus=a.j_plus + d[..., 0], j_minus=a.j_minus + d[..., 1])

