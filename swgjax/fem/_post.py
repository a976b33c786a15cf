"""Per-tooth results of a FE solution (docs/fem.md §1), in JAX, and the rim stress.

Everything is measured on the deformed mesh x = X + u in S_w, by functions of x that are
differentiable (the FE backlash differentiates them):

- clearances by ``swgjax.clearance`` (the analytic pipeline's g_s): ``tip`` at the
  deformed tip-corner node; ``min`` and ``softmin`` over the deformed flank in the CS
  radial band [r_a2, r_f2]. The flank is the curve τ ∈ [0, H] through its H quadratic
  element edges (root → tip; edge k is τ ∈ [k, k + 1]). The band's ends are located on it
  by Newton on |x(τ)| = r with one final differentiable step (the implicit-function
  gradient of the root); the band is sampled at ``samples`` equidistant τ. ``min`` is the
  sampled minimum refined by Newton on dg/dτ = 0 inside its bracket (gradient at the
  fixed optimum: envelope theorem); ``softmin`` is −τ_s log Σ exp(−g/τ_s) over the
  samples, as in the core. A flank out of the band (not engaged) collapses the window
  onto the nearer end, so the value is finite and continuous there;
- the overlap depth min(|x(H)| − r_a2, r_f2 − |x(0)|) of each flank (engaged iff ≥ 0);
  for ``tip`` the depth of the tip corner alone;
- from the tooth-axis node at r_m: w = u·e_r(φ), v = u·e_θ(φ), ρ = |x|, φ_1 = angle(x),
  θ_v = φ_1 − φ; μ = φ_1 − γ with γ the angle of the outward normal of the deformed
  neutral line, whose tangent is the mean of the unit tangents of the two quadratic r_m
  edges meeting at the node (on a symmetry line, the edge and its mirror image).

A half tooth on a symmetry line (the quarter of δ = 0) has one modelled flank; the other
is its mirror image: x → −x at Θ = 0, y → −y at Θ = π/2. The other sectors have whole
teeth only.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .._clearance import clearance, radius, refined_minimum
from .._geometry import geometry
from ._element import batched_cauchy, compiled_von_mises, tables

FLANK_SAMPLES = 33  # samples of the flank window for ``min`` and ``softmin``
SOFTMIN_TAU = 1e-4  # mm, the softmin temperature (as ``swgjax.Analytic``)
FE_METRICS = ("tip", "min", "softmin")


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


class Flanks(NamedTuple):
    """Clearances of both flanks of every tooth, (T, 2) [side −, side +], by one metric."""

    j: jax.Array  # clearance, mm (finite everywhere; a clearance only where engaged)
    overlap: jax.Array  # signed radial overlap depth, mm (engaged iff ≥ 0)


class Neutral(NamedTuple):
    """Neutral-layer quantities at the tooth-axis nodes on r_m, each (T,)."""

    w: jax.Array  # mm
    v: jax.Array  # mm
    theta_v: jax.Array  # rad
    phi1: jax.Array  # rad
    mu: jax.Array  # rad
    rho: jax.Array  # mm


def _angle(p):
    return jnp.arctan2(p[..., 0], p[..., 1])


def _edge(p, t):
    """Point of the quadratic edge with nodes p (3, 2) at t ∈ [−1, 1]."""
    return (t * (t - 1) / 2) * p[0] + (1 - t * t) * p[1] + (t * (t + 1) / 2) * p[2]


def _edge_tangent(p, t):
    return (t - 0.5) * p[..., 0, :] - 2 * t * p[..., 1, :] + (t + 0.5) * p[..., 2, :]


_MIRROR = (np.array([-1.0, 1.0]), np.array([1.0, -1.0]))  # across Θ = 0, across Θ = π/2


def _with_mirrors(a, tip):
    """a (T, 2, ...) of [side −, side +] with the missing sides of the symmetry-line half
    teeth (tooth 0 side − on Θ = 0, the last tooth's side + on Θ = π/2; those whose
    ``tip`` (T, 2) id is −1) filled by the mirror images."""
    a = a.at[0, 0].set(jnp.where(tip[0, 0] < 0, a[0, 1] * _MIRROR[0], a[0, 0]))
    return a.at[-1, 1].set(jnp.where(tip[-1, 1] < 0, a[-1, 0] * _MIRROR[1], a[-1, 1]))


class _Flank:
    """One deformed flank: the curve τ ∈ [0, H] through its quadratic edges (H, 3, 2)."""

    def __init__(self, edges):
        self.edges = edges
        self.height = edges.shape[0]

    def point(self, tau):
        k = jnp.clip(jnp.floor(jax.lax.stop_gradient(tau)), 0, self.height - 1).astype(int)
        return _edge(self.edges[k], 2 * (tau - k) - 1)

    def radius(self, tau):
        return radius(*self.point(tau))

    def at_radius(self, target, iterations: int = 8):
        """τ ∈ [0, H] with |x(τ)| = target (clipped to the ends), differentiable."""
        corners = radius(*jnp.concatenate([self.edges[:, 0], self.edges[-1:, 2]]).T)  # (H + 1,)
        k = jnp.clip(jnp.sum(corners < target) - 1, 0, self.height - 1)
        lo, hi = corners[k], corners[k + 1]
        guess = k + jnp.clip((target - lo) / jnp.where(hi > lo, hi - lo, 1.0), 0.0, 1.0)

        def step(_, tau):
            f, df = jax.jvp(lambda t: self.radius(t) - target, (tau,), (jnp.ones_like(tau),))
            return jnp.clip(tau - f / jnp.where(df > 0, df, 1.0), 0.0, self.height)

        tau = jax.lax.stop_gradient(jax.lax.fori_loop(0, iterations, step, guess))
        return step(0, tau)


def _flank_clearance(design, geom, edges, phi, side, metric, samples, tau_s):
    """(j, overlap) of one flank (edges (H, 3, 2)) of the tooth at φ."""
    flank = _Flank(edges)
    phi_b_side = (phi, side)

    def gap(tau):
        x, y = flank.point(tau)
        return clearance(design, x, y, *phi_b_side)[0]

    r_root, r_tip = flank.radius(0.0), flank.radius(float(flank.height))
    overlap = jnp.minimum(r_tip - geom.ra2, geom.rf2 - r_root)
    t_lo = flank.at_radius(geom.ra2)
    t_hi = jnp.maximum(flank.at_radius(geom.rf2), t_lo)
    tau = t_lo + (t_hi - t_lo) * jnp.linspace(0.0, 1.0, samples)
    if metric == "softmin":
        return -tau_s * jax.nn.logsumexp(-jax.vmap(gap)(tau) / tau_s), overlap
    # The FE flank is piecewise quadratic: g has kinks at the element joints, where a
    # minimum may sit. The joints inside the window are samples too (fixed τ), so such a
    # minimum is taken there exactly, with its exact gradient.
    joints = jnp.clip(jnp.arange(1.0, flank.height), t_lo, t_hi)
    tau = jnp.sort(jnp.concatenate([tau, joints]))
    return refined_minimum(gap, tau, jax.vmap(gap)(tau)), overlap


def flank_clearances(design, x, mesh: MeshIndex, metric: str = "min", samples: int = FLANK_SAMPLES, tau: float = SOFTMIN_TAU) -> Flanks:
    """:class:`Flanks` of the deformed node coordinates x (N, 2), by ``metric``
    (``tip``, ``min`` or ``softmin``; ``tau`` in mm)."""
    geom = geometry(design)
    phi = jnp.asarray(mesh.phi)
    side = jnp.array([-1.0, 1.0])
    if metric == "tip":
        tips = _with_mirrors(x[jnp.maximum(mesh.tip, 0)], mesh.tip)  # (T, 2, 2)
        g, _ = clearance(design, tips[..., 0], tips[..., 1], phi[:, None], side)
        r = radius(tips[..., 0], tips[..., 1])
        return Flanks(g, jnp.minimum(r - geom.ra2, geom.rf2 - r))
    edges = _with_mirrors(x[jnp.maximum(mesh.flank, 0)], mesh.tip)  # (T, 2, H, 3, 2)
    one = functools.partial(_flank_clearance, design, geom, metric=metric, samples=samples, tau_s=tau)
    per_side = jax.vmap(lambda e, p: jax.vmap(lambda ee, s: one(ee, p, s))(e, side))
    j, overlap = per_side(edges, phi)
    return Flanks(j, overlap)


def neutral(mesh: MeshIndex, X, u) -> Neutral:
    """:class:`Neutral` of the node coordinates X and displacements u (N, 2)."""
    x = X + u
    line = jnp.asarray(mesh.neutral)
    ids = line[mesh.axis]
    phi = jnp.asarray(mesh.phi)
    er = jnp.stack([jnp.sin(phi), jnp.cos(phi)], -1)
    et = jnp.stack([jnp.cos(phi), -jnp.sin(phi)], -1)
    w = jnp.sum(u[ids] * er, -1)
    v = jnp.sum(u[ids] * et, -1)
    p = x[ids]
    phi1 = _angle(p)
    on_face = (mesh.axis[0] == 0, mesh.axis[-1] == len(line) - 1)  # axis on a symmetry line
    sides = []
    for t_end, offset, missing, face in ((1.0, -2, 0, on_face[0]), (-1.0, 0, -1, on_face[1])):  # edge ending / starting at the node
        idx = jnp.clip(mesh.axis[:, None] + offset + jnp.arange(3), 0, len(line) - 1)
        d = _edge_tangent(x[line[idx]], t_end)
        d = d.at[missing].set(jnp.where(face, 1.0, d[missing]))  # no edge beyond a symmetry line (replaced below): not 0/0
        sides.append(d / radius(d[:, 0], d[:, 1])[:, None])
    # On a symmetry line the missing edge is the mirror of the present one, (t_x, −t_y)
    # at Θ = 0 and (−t_x, t_y) at Θ = π/2 (mirrored and reversed).
    before = sides[0].at[0].set(jnp.where(on_face[0], sides[1][0] * jnp.array([1.0, -1.0]), sides[0][0]))
    after = sides[1].at[-1].set(jnp.where(on_face[1], sides[0][-1] * jnp.array([-1.0, 1.0]), sides[1][-1]))
    tangent = before + after
    normal = jnp.stack([-tangent[:, 1], tangent[:, 0]], -1)  # e_θ → e_r rotation
    return Neutral(w, v, phi1 - phi, phi1, phi1 - _angle(normal), radius(p[:, 0], p[:, 1]))


class MeshIndex(NamedTuple):
    """The arrays of a mesh the post-processing reads (a pytree: pass it as data)."""

    phi: jax.Array  # (T,) tooth axis angles, rad
    tip: jax.Array  # (T, 2) tip-corner node ids
    flank: jax.Array  # (T, 2, H, 3) flank edge node ids
    neutral: jax.Array  # node ids on r_m
    axis: jax.Array  # (T,) positions in ``neutral`` of the tooth-axis nodes

    @classmethod
    def of(cls, mesh) -> MeshIndex:
        return cls(*(np.asarray(getattr(mesh, f)) for f in cls._fields))


@jax.jit
def _all_results(design, X, u, index: MeshIndex):
    x = X + u
    return flank_clearances(design, x, index, "tip"), flank_clearances(design, x, index, "min"), neutral(index, X, u)


def tooth_results(mesh, design, u) -> ToothResults:
    """Per-tooth clearances (NaN where not engaged) and neutral-layer quantities of the
    displacement u (N, 2), as numpy arrays."""
    if not mesh.teeth:
        raise ValueError("mesh has no teeth (teeth=False): clearances are undefined")
    tip, mn, neu = _all_results(design, jnp.asarray(mesh.nodes), jnp.asarray(u), MeshIndex.of(mesh))
    j_tip = np.where(np.asarray(tip.overlap) >= 0, np.asarray(tip.j), np.nan)
    j_min = np.where(np.asarray(mn.overlap) >= 0, np.asarray(mn.j), np.nan)
    return ToothResults(
        np.asarray(mesh.phi), j_tip[:, 1], j_tip[:, 0], j_min[:, 1], j_min[:, 0], *(np.asarray(a) for a in neu)
    )


def neutral_results(mesh, u):
    """(w, v, θ_v, φ_1, μ, ρ) at the tooth-axis nodes on r_m, each (T,), numpy."""
    return tuple(np.asarray(a) for a in neutral(MeshIndex.of(mesh), jnp.asarray(mesh.nodes), jnp.asarray(u)))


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


def inner_surface(mesh, material, nonlinear: bool):
    """(the rim elements with an edge on r_in, the Θ of their Gauss points on it (rad,
    flattened), σ(u_e): the Cauchy stress (E, 3, 2, 2) MPa at those points of the
    elements' displacements u_e (E, 8, 2), traceable)."""
    rim = np.flatnonzero(mesh.tooth_of < 0)
    on_inner = np.zeros(len(mesh.nodes), bool)
    on_inner[mesh.inner] = True
    first = mesh.elements[rim]
    inner = rim[on_inner[first[:, 0]] & on_inner[first[:, 1]]]  # η = −1 edge on r_in
    Xi = mesh.nodes[mesh.elements[inner]]
    n_inner, dn_inner = tables(_INNER_POINTS)
    theta = np.asarray(_angle(np.einsum("ga,eai->egi", n_inner, Xi))).ravel()
    E, nu = float(material.E), float(material.nu)
    return inner, theta, lambda ue: batched_cauchy(Xi, ue, E, nu, nonlinear, dn_inner)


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
    inner, ti, cauchy = inner_surface(mesh, material, nonlinear)
    vi = np.asarray(compiled_von_mises(cauchy(u[mesh.elements[inner]]))).ravel()
    order = np.argsort(ti)
    vi, ti = vi[order], ti[order]
    k = int(np.argmax(vi))
    return RimStress(float(vm[e, q]), float(_angle(p)), float(np.hypot(*p)), vi, ti, float(vi[k]), float(ti[k]))
