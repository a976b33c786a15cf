"""Per-tooth results of a FEM solution (formulation §7) and the rim stress.

Everything is measured on the deformed mesh x = X + u in S_w:

- clearances by ``swgjax.clearance`` (the analytic pipeline's g_s): ``tip`` at the
  deformed tip-corner node; ``min`` over the deformed flank, which is interpolated along
  each flank element edge with the edge's quadratic shape functions, sampled densely and
  with the ends of the radial window [r_a2, r_f2] located by bisection on the edge;
- from the tooth-axis node at r_m: w = u·e_r(φ), v = u·e_θ(φ), ρ = |x|, φ_1 = angle(x),
  θ_v = φ_1 − φ; μ = φ_1 − γ with γ the angle of the outward normal of the deformed
  neutral line, whose tangent is the mean of the unit tangents of the two quadratic r_m
  edges meeting at the node (on a symmetry line, the edge and its mirror image).

A half tooth on a symmetry line has one modelled flank; the other is its mirror image:
x → −x at Θ = 0, y → −y at Θ = π/2.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import numpy as np

from .._clearance import clearance
from .._geometry import geometry
from ._element import batched_cauchy, compiled_von_mises, tables

_clearance = jax.jit(clearance)  # one compiled program per shape, not one per operation

EDGE_SAMPLES = 33  # points per flank edge for the ``min`` metric (ends included)
_BISECTIONS = 60


class ToothResults(NamedTuple):
    """Per-tooth FEM results, each of shape (T,) over the tooth angles φ_k."""

    phi: np.ndarray  # tooth axis angle, rad
    j_plus: np.ndarray  # tip clearance of the + flank, mm (NaN: tip out of radial overlap)
    j_minus: np.ndarray  # tip clearance of the − flank, mm
    j_plus_min: np.ndarray  # min clearance of the + flank in [r_a2, r_f2], mm (NaN: none)
    j_minus_min: np.ndarray  # same, − flank
    w: np.ndarray  # u·e_r at the axis node on r_m, mm
    v: np.ndarray  # u·e_θ there, mm
    theta_v: np.ndarray  # angle(x) − φ, rad
    phi1: np.ndarray  # angle(x), rad
    mu: np.ndarray  # tilt of the deformed neutral-line normal from the radius vector, rad
    rho: np.ndarray  # |x|, mm


def _angle(p):
    return np.arctan2(p[..., 0], p[..., 1])


def _edge(p, t):
    """Point of the quadratic edge with nodes p (..., 3, 2) at t ∈ [−1, 1] (... broadcast)."""
    n = np.stack([t * (t - 1) / 2, 1 - t * t, t * (t + 1) / 2], axis=-1)
    return np.einsum("...k,...ki->...i", n, p)


def _edge_tangent(p, t):
    dn = np.stack([t - 0.5, -2 * t, t + 0.5], axis=-1)
    return np.einsum("...k,...ki->...i", dn, p)


def _mirror(p, k):
    """Mirror of points p across the symmetry line through tooth k (0 or the last)."""
    return p * (np.array([-1.0, 1.0]) if k == 0 else np.array([1.0, -1.0]))


def _flank_edges(mesh, x):
    """Deformed flank edges (T, 2, height, 3, 2) [side −, side +], mirrors filled in."""
    e = x[np.maximum(mesh.flank, 0)]
    last = len(mesh.phi) - 1
    e[0, 0] = _mirror(e[0, 1], 0)
    e[last, 1] = _mirror(e[last, 0], last)
    return e


def _window_points(edges, r_lo, r_hi):
    """Flank points with r_lo ≤ |x| ≤ r_hi: dense edge samples plus bisected window ends.

    Returns points (..., M, 2) and a mask (..., M) of those inside the window.
    """
    t = np.linspace(-1.0, 1.0, EDGE_SAMPLES)
    pts = _edge(edges[..., None, :, :], t)  # (..., height, S, 2)
    r = np.hypot(pts[..., 0], pts[..., 1])
    extra, extra_ok = [], []
    for target in (r_lo, r_hi):
        s = np.sign(r - target)
        cross = s[..., :-1] * s[..., 1:] < 0  # the window end lies between samples i, i+1
        a = np.broadcast_to(t[:-1], cross.shape).copy()
        b = np.broadcast_to(t[1:], cross.shape).copy()
        e = edges[..., None, :, :]
        ra = np.hypot(*np.moveaxis(_edge(e, a), -1, 0)) - target
        for _ in range(_BISECTIONS):
            m = (a + b) / 2
            rm = np.hypot(*np.moveaxis(_edge(e, m), -1, 0)) - target
            left = np.sign(rm) == np.sign(ra)
            a, ra = np.where(left, m, a), np.where(left, rm, ra)
            b = np.where(left, b, m)
        extra.append(_edge(e, (a + b) / 2))
        extra_ok.append(cross)
    inside = (r >= r_lo) & (r <= r_hi)
    pts = np.concatenate([pts] + extra, axis=-2)
    ok = np.concatenate([inside] + extra_ok, axis=-1)
    shape = pts.shape[:-3]
    return pts.reshape(*shape, -1, 2), ok.reshape(*shape, -1)


def neutral_results(mesh, u):
    """(w, v, θ_v, φ_1, μ, ρ) at the tooth-axis nodes on r_m, each (T,)."""
    x = mesh.nodes + u
    line = np.asarray(mesh.neutral)
    ids = line[mesh.axis]
    phi = mesh.phi
    er = np.stack([np.sin(phi), np.cos(phi)], -1)
    et = np.stack([np.cos(phi), -np.sin(phi)], -1)
    w = np.sum(u[ids] * er, -1)
    v = np.sum(u[ids] * et, -1)
    p = x[ids]
    phi1 = _angle(p)
    sides = []
    for t_end, offset in ((1.0, -2), (-1.0, 0)):  # edge ending / starting at the node
        start = mesh.axis + offset
        idx = np.clip(start[:, None] + np.arange(3), 0, len(line) - 1)
        d = _edge_tangent(x[line[idx]], np.full(len(phi), t_end))
        sides.append(d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-300))
    # On a symmetry line the missing edge is the mirror of the present one, (t_x, −t_y)
    # at Θ = 0 and (−t_x, t_y) at Θ = π/2 (mirrored and reversed).
    sides[0][0] = sides[1][0] * np.array([1.0, -1.0])
    sides[1][-1] = sides[0][-1] * np.array([-1.0, 1.0])
    tangent = sides[0] + sides[1]
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], -1)  # e_θ → e_r rotation
    mu = phi1 - _angle(normal)
    return w, v, phi1 - phi, phi1, mu, np.hypot(p[:, 0], p[:, 1])


def tooth_results(mesh, design, u) -> ToothResults:
    """Per-tooth clearances and neutral-layer quantities of the displacement u (N, 2)."""
    if not mesh.teeth:
        raise ValueError("mesh has no teeth (teeth=False): clearances are undefined")
    g = geometry(design, np)
    x = mesh.nodes + u
    phi = mesh.phi
    last = len(phi) - 1
    tips = x[np.maximum(mesh.tip, 0)]  # (T, 2, 2)
    tips[0, 0] = _mirror(tips[0, 1], 0)
    tips[last, 1] = _mirror(tips[last, 0], last)
    side = np.array([-1.0, 1.0])
    gt, in_tip = _clearance(design, tips[..., 0], tips[..., 1], phi[:, None], side)
    j_tip = np.where(np.asarray(in_tip), np.asarray(gt), np.nan)

    pts, ok = _window_points(_flank_edges(mesh, x), float(g.ra2), float(g.rf2))  # (T, 2, M, 2)
    gm, _ = _clearance(design, pts[..., 0], pts[..., 1], phi[:, None, None], side[None, :, None])
    gm = np.where(ok, np.asarray(gm), np.inf)
    j_min = np.where(ok.any(-1), gm.min(-1), np.nan)
    w, v, theta_v, phi1, mu, rho = neutral_results(mesh, u)
    return ToothResults(
        phi, j_tip[:, 1], j_tip[:, 0], j_min[:, 1], j_min[:, 0], w, v, theta_v, phi1, mu, rho
    )


class RimStress(NamedTuple):
    """Von Mises (Cauchy) stress in the rim, MPa.

    ``max`` is over the rim's Gauss points. Without a root fillet it sits at the sharp
    tooth-root corner, a stress singularity, so it grows with mesh refinement. The
    inner-surface values (r = r_in, away from the corners) converge: they are the
    assembly bending stress of the strength check.
    """

    max: float  # max over the rim Gauss points, MPa (singular at sharp roots)
    at_theta: float  # Θ of that maximum, rad
    at_radius: float  # r of that maximum, mm
    inner: np.ndarray  # (M,) von Mises on the inner surface r = r_in, MPa
    inner_theta: np.ndarray  # (M,) Θ of those points, rad (ascending)
    inner_max: float  # MPa
    inner_at_theta: float  # rad


_INNER_POINTS = tuple((float(a), -1.0) for a in (-np.sqrt(0.6), 0.0, np.sqrt(0.6)))  # Gauss points on η = −1


def rim_von_mises(mesh, u, material, nonlinear: bool) -> RimStress:
    """Von Mises stress in the rim: over its Gauss points, and along the inner surface."""
    E, nu = float(material.E), float(material.nu)
    rim = np.flatnonzero(mesh.tooth_of < 0)
    X = mesh.nodes[mesh.elements[rim]]
    n_gauss, dn_gauss = tables()
    vm = np.asarray(compiled_von_mises(batched_cauchy(X, u[mesh.elements[rim]], E, nu, nonlinear, dn_gauss)))
    pts = np.einsum("ga,eai->egi", n_gauss, X)
    e, q = np.unravel_index(np.argmax(vm), vm.shape)
    p = pts[e, q]
    on_inner = np.zeros(len(mesh.nodes), bool)
    on_inner[mesh.inner] = True
    first = mesh.elements[rim]
    inner = rim[on_inner[first[:, 0]] & on_inner[first[:, 1]]]  # η = −1 edge on r_in
    Xi = mesh.nodes[mesh.elements[inner]]
    n_inner, dn_inner = tables(_INNER_POINTS)
    vi = np.asarray(compiled_von_mises(batched_cauchy(Xi, u[mesh.elements[inner]], E, nu, nonlinear, dn_inner))).ravel()
    ti = _angle(np.einsum("ga,eai->egi", n_inner, Xi)).ravel()
    order = np.argsort(ti)
    vi, ti = vi[order], ti[order]
    k = int(np.argmax(vi))
    return RimStress(float(vm[e, q]), float(_angle(p)), float(np.hypot(*p)), vi, ti, float(vi[k]), float(ti[k]))
