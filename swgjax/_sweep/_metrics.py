"""Per-design summary of a per-tooth backlash (traced; one design, reduces over teeth).

Per flank it reuses :func:`swgjax._summary.flank_summary` (min, argmin φ, counts of
interfering teeth and of teeth within 1 µm / 5 µm of contact) and adds only what that
lacks: the tooth counts, the interference fraction, the total play, the spread of each
flank, and user metrics passed in as callables (e.g. the optimizer's uniformity).
"""

from __future__ import annotations

import jax.numpy as jnp

from .._summary import flank_summary, interfering

FIELDS = (
    "min_plus",
    "min_minus",
    "min_clearance",
    "argmin_phi_plus",
    "argmin_phi_minus",
    "interfering_plus",
    "interfering_minus",
    "within_1um_plus",
    "within_1um_minus",
    "within_5um_plus",
    "within_5um_minus",
    "engaged",
    "interfering",
    "interference_fraction",
    "total_play",
    "spread_plus",
    "spread_minus",
)
"""The built-in summary fields, in the order files list them."""

UNITS = {f: "mm" for f in FIELDS if f.startswith(("min_", "total_", "spread_"))} | {f: "rad" for f in FIELDS if f.startswith("argmin_phi")}
"""Units of the summary fields that have one (counts and fractions have none)."""

INT_FIELDS = tuple(f for f in FIELDS if f.startswith(("interfering", "within_", "engaged")))
"""Summary fields that are counts (stored as int64; −1 for a design that was not evaluated)."""


def _spread(j, engaged):
    """Standard deviation of j over the engaged teeth, mm (NaN if none engaged)."""
    count = jnp.sum(engaged)
    safe = jnp.where(engaged, j, 0.0)
    mean = jnp.sum(safe) / jnp.maximum(count, 1)
    var = jnp.sum(jnp.where(engaged, (safe - mean) ** 2, 0.0)) / jnp.maximum(count, 1)
    return jnp.where(count > 0, jnp.sqrt(var), jnp.nan)


def summarize(design, b, metrics=()) -> dict:
    """Summary of the Backlash ``b`` of ``design`` over its teeth (last axis).

    Fields (mm, rad, counts):
        min_plus, min_minus, argmin_phi_plus, argmin_phi_minus: per-flank minimum
            clearance over engaged teeth and the φ where it occurs (NaN if none engaged);
        min_clearance: min(min_plus, min_minus);
        interfering_plus/minus, within_1um_plus/minus, within_5um_plus/minus: counts of
            flank_summary (interference is j < −1e-9 mm);
        engaged: teeth with both flanks engaged;
        interfering: teeth with interference on at least one engaged flank;
        interference_fraction: interfering / teeth with at least one engaged flank;
        total_play: min_plus + min_minus, the gear's circumferential lost motion between
            first contact in either direction (negative = preload);
        spread_plus, spread_minus: standard deviation of each flank over its engaged teeth;
        plus one field per ``(name, fn)`` of ``metrics``, ``fn(design, b)`` a scalar.
    """
    plus = flank_summary(b.phi, b.j_plus, b.engaged_plus)
    minus = flank_summary(b.phi, b.j_minus, b.engaged_minus)
    bad = interfering(b.j_plus, b.engaged_plus) | interfering(b.j_minus, b.engaged_minus)
    teeth_interfering = jnp.sum(bad, axis=-1)
    touching = jnp.sum(b.engaged_plus | b.engaged_minus, axis=-1)
    out = {
        "min_plus": plus.min,
        "min_minus": minus.min,
        "min_clearance": jnp.fmin(plus.min, minus.min),
        "argmin_phi_plus": plus.argmin_phi,
        "argmin_phi_minus": minus.argmin_phi,
        "interfering_plus": plus.interfering,
        "interfering_minus": minus.interfering,
        "within_1um_plus": plus.within_1um,
        "within_1um_minus": minus.within_1um,
        "within_5um_plus": plus.within_5um,
        "within_5um_minus": minus.within_5um,
        "engaged": jnp.sum(b.engaged, axis=-1),
        "interfering": teeth_interfering,
        "interference_fraction": jnp.where(touching > 0, teeth_interfering / jnp.maximum(touching, 1), jnp.nan),
        "total_play": plus.min + minus.min,
        "spread_plus": _spread(b.j_plus, b.engaged_plus),
        "spread_minus": _spread(b.j_minus, b.engaged_minus),
    }
    for name, fn in metrics:
        if name in out:
            raise ValueError(f"metric name {name!r} is taken by a built-in summary field: choose another")
        out[name] = jnp.asarray(fn(design, b), dtype=float)
    return out
