"""Composable design objectives over the per-tooth clearances (all lengths in µm).

With j_k = j₊ of tooth k (the working flank), o_k its radial overlap depth and the zone
Z = {k : φ_k ≤ φ_Z} of teeth that must carry the load, the terms are

- ``uniformity``  U = Σ u_k (j_k − j̄)² / Σ u_k,  j̄ = Σ u_k j_k / Σ u_k,  u_k = [k∈Z]·S(o_k/δ),
- ``interference`` I = Σ_k Σ_s a_ks · H(j_min − j_ks),  a_ks = S((o_ks + δ)/δ) (both flanks),
- ``engagement``  E = Σ_{k∈Z} H(d_Z − o_k)  (the zone stays engaged: the anti-gaming guard),
- ``mean``        (j̄ − j_target)²,
- ``play``        Σ u_k (j₊ + j₋)_k / Σ u_k,
- ``stress``      H_σ(σ_max − σ_allow), σ_max the smooth max over φ of E·(s_r/2)·|w + w″|/r_m²,
- ``contact``     −Σ_k S(o_k/δ)·σ(j_k/ε)·σ((j_t − j_k)/ε)  (a reward: teeth near contact),

where S(t) = t³(10 − 15t + 6t²) clipped to [0, 1] (C², exactly 0 and 1 outside [0, 1]),
H(x) = (ε·softplus(x/ε))² is a smooth squared hinge of width ε and σ is the logistic
function. The objective is Σ weight·term; the default is uniformity + interference on
``arclength:softmin`` with the two anti-gaming terms: the engagement guard of the zone and
the contact reward.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

import swgjax

from ._teeth import UM, Teeth

LOAD_TERMS = ("lost_motion", "stiffness", "share", "preload")
"""The terms of the gear under load (:mod:`optim._load`)."""

TERMS = ("uniformity", "interference", "engagement", "mean", "play", "stress", "contact", "chance",
         "lost_motion", "stiffness", "share", "preload")
"""Every objective term; ``chance`` (the robust objective's chance constraint on
interference over the mesh cycle, :mod:`optim._robust`) needs a ``[robust]`` table, the
last four (the gear under load, :mod:`optim._load`) a ``[load]`` table."""


def smooth_step(t):
    """S(t) = t³(10 − 15t + 6t²) on [0, 1], 0 below and 1 above (C²)."""
    t = jnp.clip(t, 0.0, 1.0)
    return t**3 * (10 - 15 * t + 6 * t * t)


def hinge(x, width):
    """H(x) = (w·softplus(x/w))²: ≈ max(x, 0)² for |x| ≫ w, smooth everywhere."""
    return (width * jax.nn.softplus(x / width)) ** 2


def zone_mask(design, zone_deg: float) -> np.ndarray:
    """1.0 for the teeth of ``swgjax.tooth_angles`` with φ ≤ zone_deg, else 0.0."""
    return (swgjax.tooth_angles(design) <= math.radians(zone_deg) + 1e-12).astype(float)


def rim_stress(design, objective, samples: int = 181):
    """Smooth max over 0 ≤ φ ≤ π/2 of the rim bending stress E·(s_r/2)·|w + w″|/r_m², MPa."""
    phi = jnp.linspace(0.0, math.pi / 2, samples)
    sigma = objective.youngs_modulus * swgjax.rim_bending_strain(design, phi)
    return jax.nn.logsumexp(sigma)  # within log(samples) MPa above the sampled max


def teeth_terms(t: Teeth, design, objective, between: Teeth | None = None) -> dict:
    """{term: value} for every term with a nonzero weight, from the clearances ``t`` (µm)
    of ``design`` at ``swgjax.tooth_angles(design)``, whatever model computed them (the
    analytic backlash or the FE model); the terms that are not clearances (``stress``)
    are analytic functions of ``design``. ``between``, clearances at
    :func:`between_angles`, is where ``interference`` looks instead (else ``t``)."""
    o = objective
    zone = jnp.asarray(zone_mask(design, o.zone_deg))
    eps, delta = o.softness * UM, o.engage_width * UM
    overlap = jnp.minimum(t.overlap_plus, t.overlap_minus)
    engaged = smooth_step(overlap / delta)
    u = zone * engaged
    total = jnp.sum(u)
    mean = jnp.sum(u * t.j_plus) / total
    weights = dict(o.weights)
    out = {}
    for name in TERMS:
        if weights.get(name, 0.0) == 0.0:
            continue
        if name == "uniformity":
            out[name] = jnp.sum(u * (t.j_plus - mean) ** 2) / total
        elif name == "interference":
            j_min, b = o.j_min * UM, t if between is None else between
            plus = smooth_step((b.overlap_plus + delta) / delta) * hinge(j_min - b.j_plus, eps)
            minus = smooth_step((b.overlap_minus + delta) / delta) * hinge(j_min - b.j_minus, eps)
            out[name] = jnp.sum(plus + minus)
        elif name == "engagement":
            out[name] = jnp.sum(zone * hinge(o.engage_depth * UM - overlap, eps))
        elif name == "mean":
            out[name] = (mean - o.mean_target * UM) ** 2
        elif name == "play":
            out[name] = jnp.sum(u * (t.j_plus + t.j_minus)) / total
        elif name == "stress":
            out[name] = hinge(rim_stress(design, o) - o.stress_allow, 1.0)
        elif name == "chance" or name in LOAD_TERMS:
            continue  # terms of the as-built gears (optim._robust) or of the load (optim._load)
        elif name == "contact":
            near = jax.nn.sigmoid(t.j_plus / eps) * jax.nn.sigmoid((o.contact_threshold * UM - t.j_plus) / eps)
            out[name] = -jnp.sum(engaged * near)
    return out


