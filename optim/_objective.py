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

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

import swgjax

from ._teeth import UM, Teeth, clearances, teeth

TERMS = ("uniformity", "interference", "engagement", "mean", "play", "stress", "contact")
DEFAULT_WEIGHTS = {"uniformity": 1.0, "interference": 10.0, "engagement": 1.0, "contact": 1.0}


@dataclasses.dataclass(frozen=True)
class Objective:
    """Settings of the objective; lengths in mm as in ``swgjax`` (converted to µm inside).

    Attributes:
        weights: {term: weight ≥ 0}; terms not listed have weight 0 (see :data:`TERMS`).
        options: the backlash options inside the objective (:class:`swgjax.Options`;
            the unmasked continuous extension is always used).
        zone_deg: the working zone φ ≤ zone_deg (deg) whose teeth must stay engaged.
        engage_width: δ, width of the smooth engagement weight S(o/δ), mm.
        engage_depth: d_Z, the radial overlap every zone tooth must keep, mm.
        j_min: interference margin, mm (clearance below it is penalized, both flanks).
        softness: ε, width of the smooth hinges and of the contact count, mm.
        mean_target: j_target of the ``mean`` term, mm.
        contact_threshold: j_t of the ``contact`` count, mm.
        stress_allow: σ_allow of the ``stress`` term, MPa.
        youngs_modulus: E of the FS, MPa.
        positions: WG positions per tooth pitch at which the ``interference`` term
            looks (1: the tooth angles of one WG position). Every tooth passes every φ
            as the WG turns, and a tip corner entering engagement can dip between the
            tooth angles; more positions penalize that too (at that many times the cost).
    """

    weights: tuple[tuple[str, float], ...] = tuple(DEFAULT_WEIGHTS.items())
    options: swgjax.Options = swgjax.Options("arclength:softmin", masked=False)
    zone_deg: float = 60.0
    engage_width: float = 0.010
    engage_depth: float = 0.020
    j_min: float = 0.0
    softness: float = 1e-4
    mean_target: float = 0.002
    contact_threshold: float = 0.005
    stress_allow: float = 400.0
    youngs_modulus: float = 206e3
    positions: int = 1

    def __post_init__(self):
        weights = dict(self.weights)
        for name, w in weights.items():
            if name not in TERMS:
                raise ValueError(f"unknown objective term {name!r}: allowed are " + ", ".join(TERMS))
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w >= 0):
                raise ValueError(f"weight of {name}={w!r} is invalid: allowed is a finite number >= 0")
        if not any(w > 0 for w in weights.values()):
            raise ValueError("all objective weights are 0: allowed is at least one weight > 0")
        object.__setattr__(self, "weights", tuple((n, float(w)) for n, w in weights.items()))
        if not isinstance(self.options, swgjax.Options):
            raise ValueError(f"options={self.options!r} is invalid: allowed is a swgjax.Options")
        positive = ("engage_width", "softness", "contact_threshold", "stress_allow", "youngs_modulus")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} is invalid: allowed is a finite number > 0")
        if not 0 < self.zone_deg <= 90:
            raise ValueError(f"zone_deg={self.zone_deg!r} is invalid: allowed is 0 < zone_deg <= 90")
        if isinstance(self.positions, bool) or not isinstance(self.positions, int) or self.positions < 1:
            raise ValueError(f"positions={self.positions!r} is invalid: allowed is an integer >= 1")
        if not (math.isfinite(self.engage_depth) and self.engage_depth >= 0):
            raise ValueError(f"engage_depth={self.engage_depth!r} is invalid: allowed is a finite number >= 0 mm")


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


def rim_stress(design, objective: Objective, samples: int = 181):
    """Smooth max over 0 ≤ φ ≤ π/2 of the rim bending stress E·(s_r/2)·|w + w″|/r_m², MPa."""
    phi = jnp.linspace(0.0, math.pi / 2, samples)
    sigma = objective.youngs_modulus * swgjax.rim_bending_strain(design, phi)
    return jax.nn.logsumexp(sigma)  # within log(samples) MPa above the sampled max


def between_angles(design, positions: int) -> np.ndarray:
    """``positions`` φ per tooth pitch over [0, π/2] (the tooth angles among them), rad."""
    return np.linspace(0.0, math.pi / 2, positions * (design.z_flex // 4) + 1)


def teeth_terms(t: Teeth, design, objective: Objective = Objective(), between: Teeth | None = None) -> dict:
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
        elif name == "contact":
            near = jax.nn.sigmoid(t.j_plus / eps) * jax.nn.sigmoid((o.contact_threshold * UM - t.j_plus) / eps)
            out[name] = -jnp.sum(engaged * near)
    return out


def objective_terms(design, objective: Objective = Objective(), fem=None) -> dict:
    """{term: value} of ``design`` for the terms with nonzero weight (µm-based units).

    The clearances are the analytic ones of ``objective.options`` or, with ``fem`` (a
    :class:`swgjax.fem.Options`), those of the FE model (:func:`optim.clearances`). ``design``
    may be traced; the tooth angles are those of ``swgjax.tooth_angles``.
    """
    return teeth_terms(clearances(design, objective.options, fem), design, objective, between_clearances(design, objective, fem))


def between_clearances(design, objective: Objective, fem=None) -> Teeth | None:
    """The analytic clearances at :func:`between_angles` where the ``interference`` term
    looks (``objective.positions`` > 1), else None. The FE objective (``fem``) keeps the
    tooth angles: its mesh holds one WG position."""
    if objective.positions == 1 or fem is not None or dict(objective.weights).get("interference", 0.0) == 0:
        return None
    return teeth(design, between_angles(design, objective.positions), objective.options)


def total(terms: dict, objective: Objective):
    """Σ weight·term."""
    weights = dict(objective.weights)
    return sum(weights[name] * value for name, value in terms.items())


def objective_value(design, objective: Objective = Objective(), fem=None):
    """The scalar objective Σ weight·term of ``design`` (differentiable; ``fem`` as in
    :func:`objective_terms`)."""
    return total(objective_terms(design, objective, fem), objective)
