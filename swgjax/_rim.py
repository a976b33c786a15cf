"""Bending strain of the flexspline rim under the wave generator (thin-ring theory).

The rim's curvature changes by κ = (w + w″)/r_m² (w the neutral-layer radial displacement,
w″ = d²w/dφ²), so its outer fibres, s_r/2 from the neutral layer, strain by
ε = (s_r/2)·|w + w″|/r_m². The assembly bending stress is E·ε. This is the stated
criterion by which commands refuse designs bent past an elastic limit.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp

from ._geometry import geometry
from ._wave_generator import displacement

DEFAULT_STRAIN_LIMIT = 0.005
"""Default bound on the rim bending strain (0.5 %: about 1000 MPa on steel, E = 206 GPa)."""


def rim_bending_strain(design, phi):
    """Bending strain (s_r/2)·|w + w″|/r_m² of the rim fibres at material angle φ (rad)."""

    def w_plus_d2w(p):
        d2w = jax.jvp(lambda q: displacement(design, q).dw, (p,), (jnp.ones_like(p),))[1]
        return displacement(design, p).w + d2w

    phi = jnp.asarray(phi, dtype=float)
    curvature = jnp.vectorize(w_plus_d2w)(phi) / geometry(design).rm ** 2
    return design.rim_thickness / 2 * jnp.abs(curvature)


@functools.partial(jax.jit, static_argnums=1)
def _max_strain(design, samples: int):
    return jnp.max(rim_bending_strain(design, jnp.linspace(0.0, math.pi / 2, samples)))


def max_rim_bending_strain(design, samples: int = 181) -> float:
    """Largest rim bending strain over 0 ≤ φ ≤ π/2 (sampled; concrete design)."""
    return float(_max_strain(design, samples))


def check_rim_strain(design, limit: float = DEFAULT_STRAIN_LIMIT) -> None:
    """Raise ``ValueError`` if the rim bending strain of ``design`` exceeds ``limit``."""
    strain = max_rim_bending_strain(design)
    if not strain <= limit:
        raise ValueError(
            f"deformation={float(design.deformation):.6g} is invalid for this rim (rim bending strain "
            f"(s_r/2)|w + w''|/r_m^2 = {100 * strain:.3g} %): allowed is a rim bending strain <= "
            f"{100 * limit:.3g} % (lower deformation or rim_thickness, or raise the limit with "
            "--max-rim-strain)"
        )
