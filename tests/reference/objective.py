"""The default optim objective in plain numpy/scipy, on the independent numpy reference.

For the tests and ``benchmarks/bench_optim.py`` (``tests/`` on ``sys.path``). It shares no
code with the JAX objective (root finding by ``brentq`` and ``quad``, flank windows by
``brentq``), so agreement is a real check of both; it takes only the settings from
``optim.Objective``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, special

from optim import Objective

from . import numpy_backlash as ref


def _smooth_step(t):
    t = np.clip(t, 0.0, 1.0)
    return t**3 * (10 - 15 * t + 6 * t * t)


def _hinge(x, width):
    return (width * np.logaddexp(0.0, x / width)) ** 2


def reference_teeth(params: dict, objective: Objective):
    """(phi, j₊, j₋, overlap₊, overlap₋) in µm, unmasked, by the numpy reference."""
    positioning, metric = objective.model.method.split(":")
    if metric != "softmin":
        raise ValueError(f"the reference objective supports the softmin metric only, not {metric!r}")
    geo = ref.geometry(params)
    phis = ref.tooth_phis(params)
    zf, zb = int(params["z_flex"]), int(params["z_circular"])
    out = np.zeros((5, len(phis)))
    for k, phi in enumerate(phis):
        rho, phi1, mu = ref._root_position_scalar(params, phi, positioning, geo)
        out[0, k] = phi
        for row, s in ((1, 1), (2, -1)):

            def rp(r):
                return float(ref.flank_point(r, s, rho, phi1, mu, params, geo)[0])

            a, b = geo["rff1"], geo["ra1"]
            ra2, rf2 = geo["ra2"], geo["rf2"]
            out[row + 2, k] = min(rp(b) - ra2, rf2 - rp(a)) * 1e3
            lo = a if rp(a) >= ra2 else (optimize.brentq(lambda r: rp(r) - ra2, a, b, xtol=1e-14) if rp(b) >= ra2 else b)
            hi = b if rp(b) <= rf2 else optimize.brentq(lambda r: rp(r) - rf2, a, b, xtol=1e-14)
            r = np.linspace(lo, max(hi, lo), objective.model.flank_samples)
            r_p, theta = ref.flank_point(r, s, rho, phi1, mu, params, geo)
            g = ref.clearance(r_p, theta, s, phi * zf / zb, params, geo)
            out[row, k] = -objective.model.tau * special.logsumexp(-g / objective.model.tau) * 1e3
    return out


def reference_objective(params: dict, objective: Objective = Objective()) -> float:
    """uniformity + interference + engagement + contact (the default terms), numpy."""
    weights = dict(objective.weights)
    if set(weights) - {"uniformity", "interference", "engagement", "contact"}:
        raise ValueError("the reference objective implements the default terms only")
    phi, jp, jm, op, om = reference_teeth(params, objective)
    eps, delta = objective.softness * 1e3, objective.engage_width * 1e3
    overlap = np.minimum(op, om)
    zone = (phi <= math.radians(objective.zone_deg) + 1e-12).astype(float)
    u = zone * _smooth_step(overlap / delta)
    mean = np.sum(u * jp) / np.sum(u)
    terms = {
        "uniformity": np.sum(u * (jp - mean) ** 2) / np.sum(u),
        "interference": np.sum(
            _smooth_step((op + delta) / delta) * _hinge(objective.j_min * 1e3 - jp, eps)
            + _smooth_step((om + delta) / delta) * _hinge(objective.j_min * 1e3 - jm, eps)
        ),
        "engagement": np.sum(zone * _hinge(objective.engage_depth * 1e3 - overlap, eps)),
        "contact": -np.sum(_smooth_step(overlap / delta) * special.expit(jp / eps) * special.expit((objective.contact_threshold * 1e3 - jp) / eps)),
    }
    return float(sum(weights.get(n, 0.0) * v for n, v in terms.items()))
