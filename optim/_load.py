"""What a buyer measures: lost motion, stiffness, load share and preload, from the reduced
contact model (docs/contact.md §7) of the study's base design (docs/optim.md, "Load terms").

The reduced model is built once, on the base design x₀. At a design x every candidate
point's gap moves by what the clearance model says its flank moved:
o(x) = n_θ·(j_m(x) − j_m(x₀)) (:func:`swgjax.reduced_gaps` at x minus at x₀), so at x₀ the
gaps are the contact FE's own. With ``robust`` each of its S as-built gears (common random
numbers, :func:`optim.crn_errors`) adds its first-order clearance deviations at the FE's
teeth (φ_w = 0), the terms become expectations over the gears, and ``preload`` becomes a
chance constraint: the smoothed p-quantile of the preload margin must be ≥ 0.

Terms (with their units):

- ``lost_motion``  ψ(+T_LM) − ψ(−T_LM), arcmin;
- ``stiffness``    −(K₁₊ + K₁₋)/2, 10³ N·m/rad (a reward);
- ``share``        the most loaded tooth's share of the contact torque at ±T_R, mean of
  both directions, %;
- ``preload``      H(−m), m = min(σ_lim − σ, (B_lim − max R)·σ_lim/B_lim), MPa: σ the
  largest von Mises stress on the rim's inner surface and R the roller loads at ψ = 0
  (the assembly), H the smooth squared hinge of width 1 MPa.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math

import jax
import jax.numpy as jnp
import numpy as np

import swgjax

from ._robust import Robust, crn_errors, smoothed_quantile
from ._terms import LOAD_TERMS, hinge

MARGIN_WIDTH = 1.0
"""MPa: the width of the preload hinge and of the smoothed indicator of its chance."""


@dataclasses.dataclass(frozen=True, eq=False)
class Load:
    """The ``[load]`` table: the reduced contact model of the base design and its limits.

    Built by :meth:`of` (one contact FE solve of the ring on its rollers, about a minute
    on the coarse mesh). Hashable by content, so that it can be part of the static
    objective.

    Attributes:
        reduced: the :class:`swgjax.ReducedContact` of the base design (numpy leaves).
        base: (K,) the gaps' offsets of the clearance model at the base design, mm.
        model: the clearance model that moves the gaps away from the base design.
        rating: T_R and the knee torques (:class:`swgjax.Rating`).
        stress_limit: σ_lim, MPa; bearing_limit: B_lim, N (:class:`swgjax.Contact`).
        robust: the as-built gears of the load terms, or None (the nominal gear).
        check_samples, check_seed: the fresh gears of the study's final as-built check
            (:func:`load_check`).
    """

    reduced: swgjax.ReducedContact
    base: np.ndarray
    model: swgjax.Analytic
    rating: swgjax.Rating = swgjax.Rating()
    stress_limit: float = swgjax.Contact().stress_limit
    bearing_limit: float = swgjax.Contact().bearing_limit
    robust: Robust | None = None
    check_samples: int = 300
    check_seed: int = 1

    def __post_init__(self):
        if self.robust is not None and not isinstance(self.robust, Robust):
            raise ValueError(f"[load] robust={self.robust!r} is invalid: allowed is None or an optim.Robust")
        swgjax.check_integer("[load] check_samples", self.check_samples, 1)
        swgjax.check_integer("[load] check_seed", self.check_seed, 0)

    @classmethod
    def of(cls, design, contact: swgjax.Contact, model: swgjax.Analytic, **settings) -> Load:
        """The :class:`Load` of the base ``design`` under ``contact`` (``settings``: the
        other fields but the limits, which are the contact's)."""
        if not isinstance(contact, swgjax.Contact):
            raise ValueError(f"contact={contact!r} is invalid: allowed is a swgjax.Contact")
        model = dataclasses.replace(model, masked=False)
        red = swgjax.reduced_contact(design, contact)
        base = np.asarray(swgjax.reduced_gaps(red, design, model))
        numpy = jax.tree_util.tree_map(np.asarray, red)
        return cls(numpy, base, model, stress_limit=contact.stress_limit, bearing_limit=contact.bearing_limit, **settings)

    def _key(self):
        r = self.reduced
        data = b"".join(np.ascontiguousarray(a).tobytes() for a in (r.compliance, r.nodes, r.response, self.base))
        return (hashlib.sha256(data).hexdigest(), self.model, self.rating, self.stress_limit, self.bearing_limit, self.robust, self.check_samples, self.check_seed)

    def __hash__(self):
        return hash(self._key())

    def __eq__(self, other):
        return isinstance(other, Load) and self._key() == other._key()


def _teeth_indices(load: Load, design) -> np.ndarray:
    """The FS tooth index k (0 ≤ k < z_f) of each tooth of the reduced model's half ring."""
    return np.round(np.asarray(load.reduced.phi) * design.z_flex / (2 * math.pi)).astype(int) % design.z_flex


def as_built_offsets(design, load: Load) -> jax.Array:
    """(S, K) each as-built gear's first-order gap offsets, mm: n_θ·Δj of the point's
    flank, Δj the gear's clearance deviation at φ_w = 0 (:func:`swgjax.revolution_clearances`)."""
    robust, red = load.robust, load.reduced
    tooth_terms, global_terms = robust.tolerances.terms()
    cycle = robust.cycle(design)
    sens = swgjax.cycle_sensitivities(design, cycle, load.model, tooth_terms, global_terms)
    meet = {k: v[0, _teeth_indices(load, design)] for k, v in cycle.meetings().items()}
    errors = crn_errors(design, robust)
    nominal = jax.tree_util.tree_map(lambda a: jnp.zeros_like(a[0]), errors)
    j0 = swgjax.revolution_clearances(sens, nominal, cycle, tooth_terms, meet, masked=False)  # (T, 2): [+, −]
    minus = (np.asarray(red.side) < 0).astype(int)

    def one(e):
        dj = swgjax.revolution_clearances(sens, e, cycle, tooth_terms, meet, masked=False) - j0
        return jnp.asarray(red.conversion) * dj[np.asarray(red.tooth), minus]

    return jax.vmap(one)(errors)


def nominal_offsets(design, load: Load):
    """(the reduced model as arrays, the gap offsets o = n_θ·(j(x) − j(x₀)) (K,) mm of
    ``design`` x against the base design x₀)."""
    red = jax.tree_util.tree_map(jnp.asarray, load.reduced)
    return red, swgjax.reduced_gaps(red, design, load.model) - jnp.asarray(load.base)


def load_ratings(design, load: Load) -> swgjax.ReducedRating:
    """The :class:`swgjax.ReducedRating` of ``design`` (traced): of the nominal gear, or
    with ``load.robust`` of each as-built gear (a leading axis S)."""
    red, offset = nominal_offsets(design, load)
    if load.robust is None:
        return swgjax.reduced_rating(red, offset, load.rating)
    return jax.vmap(lambda o: swgjax.reduced_rating(red, offset + o, load.rating))(as_built_offsets(design, load))


def margin(rating: swgjax.ReducedRating, load: Load) -> jax.Array:
    """m = min(σ_lim − σ, (B_lim − max R)·σ_lim/B_lim), MPa: ≥ 0 where the preload is
    within both limits (leading axes of ``rating`` kept)."""
    bearing = (load.bearing_limit - jnp.max(rating.roller_load, axis=-1)) * load.stress_limit / load.bearing_limit
    return jnp.minimum(load.stress_limit - rating.stress, bearing)


def load_terms(design, load: Load, weights: dict) -> dict:
    """{term: value} of :data:`LOAD_TERMS` with a nonzero weight (module docstring)."""
    r = load_ratings(design, load)
    values = {
        "lost_motion": lambda: r.lost_motion * swgjax.ARCMIN,
        "stiffness": lambda: -jnp.mean(r.stiffness[..., 0], axis=-1) / 1000.0,
        "share": lambda: 100.0 * jnp.mean(r.share[..., 3], axis=-1),
    }
    out = {n: jnp.mean(f()) for n, f in values.items() if weights.get(n, 0.0)}
    if weights.get("preload", 0.0):
        m = margin(r, load)
        if load.robust is not None:
            wide = dataclasses.replace(load.robust, width=MARGIN_WIDTH)
            m = smoothed_quantile(m, wide, load.robust.level())
        out["preload"] = hinge(-m, MARGIN_WIDTH)
    return out


CHUNK = 16
"""As-built gears per compiled batch of :func:`load_check` (memory: one Jacobian per solve)."""


def load_check(design, load: Load) -> dict:
    """The as-built Monte Carlo of ``design`` on the reduced model: ``load.check_samples``
    fresh gears (PRNG ``load.check_seed``, the tolerances of ``load.robust``), each rated
    in full. Returns the
    count within the preload limits, its Clopper–Pearson 95 % interval of the probability
    of a preload beyond them, the lost motion's median and 99th percentile (arcmin), the
    smallest margin (MPa) and the largest solver residual (mm)."""
    if load.robust is None:
        raise ValueError("load_check needs [load.robust]: the tolerances of the as-built gears")
    samples, seed = load.check_samples, load.check_seed
    fresh = dataclasses.replace(load, robust=dataclasses.replace(load.robust, samples=max(samples, 2), seed=seed))
    red, offset = nominal_offsets(design, load)
    gears = np.asarray(as_built_offsets(design, fresh))[:samples]
    rate = jax.jit(jax.vmap(lambda o: swgjax.reduced_rating(red, offset + o, load.rating)))
    parts = []
    for start in range(0, samples, CHUNK):
        chunk = gears[start:start + CHUNK]
        padded = np.concatenate([chunk, np.repeat(chunk[-1:], CHUNK - len(chunk), 0)])  # one compiled shape
        parts.append(jax.tree_util.tree_map(lambda a: np.asarray(a)[: len(chunk)], rate(jnp.asarray(padded))))
    r = jax.tree_util.tree_map(lambda *a: np.concatenate(a), *parts)
    m = np.asarray(margin(r, load))
    beyond = int(np.sum(m < 0))
    interval = swgjax.clopper_pearson(beyond, samples)
    lm = r.lost_motion * swgjax.ARCMIN
    return {
        "samples": samples, "seed": seed, "within": samples - beyond, "beyond_low": interval.low, "beyond_high": interval.high,
        "lost_motion_median": float(np.median(lm)), "lost_motion_p99": float(np.quantile(lm, 0.99)),
        "margin_min": float(np.min(m)), "residual": float(np.max(r.residual)),
    }
