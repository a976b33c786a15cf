"""The static data of one design's contact FE (docs/contact.md §1).

The FS ring is the FE of docs/fem.md as the π-tied half ring with its teeth on the axes
(δ = 0): whole teeth only, faces through the tooth spaces. The computation runs in the
frame of the hub (the FS output), where the wave generator and the CS turn by −ψ: the
roller patches take the wave's values w(Θ + ψ) (the patches stay on their nodes), and the
CS space of the tooth at φ is centred at φ_b(φ) − ψ. The teeth therefore pass through the
wave, as they do in the gear (the kinematics of the output backlash, docs/robust.md §1).

The cup is a tangential foundation on the inner surface that resists the ring's rotation
against the hub: a uniform traction (per mm of thickness) t = −k_t·ū_θ in the hub frame,
ū_θ the mean of u·e_θ over the inner surface, k_t = K_cup/(2π b r_in³) with
K_cup = G·2π r_c³ s_c/L_c, r_c = r_in + s_c/2 (why the mean and not u·e_θ point by
point: docs/contact.md §1). It replaces the free half ring's rotation gauge: the gauge's
multiplier ν is the traction, t·r_in = −E·ν, and its row E·Σ W_i u_θ,i = 0 becomes
E·Σ W_i u_θ,i − (π E²/(k_t r_in))·ν = 0 (a rigid cup, k_t → ∞, is the gauge). The candidate contact points are the
two Gauss points of every flank edge (both flanks of every tooth).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .._clearance import radius
from .._geometry import geometry
from .._profiles import cs_half_angle
from .._validate import validate_design
from ..fem._backlash import topology
from ..fem._mesh import check_design, validate_inputs
from ..fem._system import check_support, inner_angles, rotation_weights, supports
from ._settings import Contact

GAUSS = np.array([-1.0, 1.0]) / np.sqrt(3.0)
"""The two Gauss points of each flank edge: 2H constraints on the 2H + 1 normal motions of
a flank of H quadratic edges, so the active constraints stay independent (three per edge
over-constrain a flank in conformal contact, and the active set then cycles)."""
GAUSS_WEIGHTS = np.array([1.0, 1.0])


CORNER_RADIUS = 0.05
"""The CS tooth's tip edge radius, in modules (10 µm at m = 0.2): the contact sees the
rounded corner, so the gap is continuously differentiable as an FS point passes it."""


class Points(NamedTuple):
    """The candidate contact points (P,): the Gauss points of the flank edges and the tip
    corners (FS points against the CS flank), then one CS tip corner per flank (against
    the FS flank: ``corner``)."""

    nodes: np.ndarray  # (P, 3) node ids of the point's quadratic edge, root → tip
    xi: np.ndarray  # (P,) edge parameter of the point (unused for a corner)
    corner: np.ndarray  # (P,) bool: the CS tip corner against this FS edge
    weight: np.ndarray  # (P,) Gauss weight (pressure = force / (weight · ds/dξ))
    phi_b: np.ndarray  # (P,) centre of the CS space of the point's tooth at ψ = 0, rad
    side: np.ndarray  # (P,) +1 or −1: the flank and the CS flank it may touch
    tooth: np.ndarray  # (P,) index of the tooth (into ``Problem.phi``)


class Problem(NamedTuple):
    """What the contact solves of one design and :class:`Contact` share (static)."""

    design: object
    contact: Contact
    mesh: object
    system: object
    X: np.ndarray  # (N, 2) node coordinates of the design, mm
    phi: np.ndarray  # (T,) tooth axis angles, rad
    points: Points
    prescribed: np.ndarray  # (M,) bool: the inner nodes whose u·e_r the wave generator prescribes
    weights: np.ndarray  # (M,) W_i = ∫ N_i dΘ over the inner surface, rad (Σ W_i u_θ,i = ∫ u·e_θ dΘ)
    k_cup: float  # K_cup, N·mm/rad
    k_t: float  # N/mm³
    ra2: float
    rf2: float
    rin: float


def cup_compliance(prob: Problem) -> float:
    """π E²/(k_t r_in), N/mm: the diagonal of the cup's row (see the module docstring)."""
    E = prob.contact.material.E
    return math.pi * E * E / (prob.k_t * prob.rin)


def cup_stiffness(design, contact: Contact) -> tuple[float, float]:
    """(K_cup N·mm/rad, k_t N/mm³) of the thin-tube cup (docs/contact.md §1)."""
    g = geometry(design, np)
    wall = design.rim_thickness if contact.cup_wall is None else contact.cup_wall
    rc = float(g.rin) + wall / 2
    G = contact.material.E / (2 * (1 + contact.material.nu))
    k_cup = G * 2 * math.pi * rc**3 * wall / contact.face_width.length
    return k_cup, k_cup / (2 * math.pi * contact.face_width.width * float(g.rin) ** 3)


def problem(design, contact: Contact = Contact()) -> Problem:
    """The :class:`Problem` of ``design``; every input checked first (one-line errors)."""
    if not isinstance(contact, Contact):
        raise ValueError(f"contact={contact!r} is invalid: allowed is a swgjax.Contact")
    validate_design(design)
    res = contact.mesh_resolution
    validate_inputs(design, res)
    support = check_support(design, None)
    mesh, system, index = topology(design.z_flex, design.z_circular, design.wave_generator, res, support, 0.0, True)
    X = check_design(design, mesh)
    g = geometry(design, np)
    flank = np.asarray(index.flank)  # (T, 2, H, 3)
    T, _, H, _ = flank.shape
    tooth, side, edge, gp = np.meshgrid(np.arange(T), np.arange(2), np.arange(H), np.arange(len(GAUSS)), indexing="ij")
    phi = np.asarray(index.phi)
    gauss = Points(
        nodes=flank[tooth, side, edge].reshape(-1, 3),
        xi=GAUSS[gp].ravel(),
        corner=np.zeros(gp.size, bool),
        weight=GAUSS_WEIGHTS[gp].ravel(),
        phi_b=(phi[tooth] * design.z_flex / design.z_circular).ravel(),
        side=(2.0 * side - 1).ravel(),
        tooth=tooth.ravel(),
    )
    t2, s2 = (a.ravel() for a in np.meshgrid(np.arange(T), np.arange(2), indexing="ij"))
    ones = np.ones(len(t2))
    tips = Points(flank[t2, s2, -1], ones, ones < 0, 0 * ones, phi[t2] * design.z_flex / design.z_circular, 2.0 * s2 - 1, t2)
    points = Points(*(np.concatenate([a, b]) for a, b in zip(gauss, tips)))
    k_cup, k_t = cup_stiffness(design, contact)
    Xj = jnp.asarray(X)
    prescribed = np.asarray(supports(design, Xj, system)[0]) > 0
    weights = np.asarray(rotation_weights(inner_angles(Xj, system)))
    return Problem(design, contact, mesh._replace(nodes=X), system, X, phi, points, prescribed, weights, k_cup, k_t,
                   float(g.ra2), float(g.rf2), float(g.rin))


def _edge_shape(t):
    return jnp.stack([t * (t - 1) / 2, 1 - t * t, t * (t + 1) / 2])


def _edge_shape_derivative(t):
    return jnp.stack([t - 0.5, -2 * t, t + 0.5])


class PointData(NamedTuple):
    """The gap and its derivatives at every candidate point (P, ...)."""

    c: np.ndarray  # (P,) signed distance to the CS, mm (< 0: penetration)
    grad: np.ndarray  # (P, 6) ∂c/∂(edge node coordinates)
    hess: np.ndarray  # (P, 6, 6)
    normal: np.ndarray  # (P, 2) ∂c/∂x at the point (the force direction on the FS)
    x: np.ndarray  # (P, 2) the deformed point, mm
    r: np.ndarray  # (P,) |x|, mm
    ds: np.ndarray  # (P,) |dx/dξ| of the deformed edge, mm
    candidate: np.ndarray  # (P,) bool: may touch (an FS point in r_a2 ≤ r ≤ r_f2; a CS corner near its flank)


def _flank(design, geom, r, pb, s):
    """The CS flank of side s of the space centred at pb, at radius r (mm): its point."""
    a = pb + s * cs_half_angle(design, geom, r)
    return r * jnp.stack([jnp.sin(a), jnp.cos(a)])


def tooth_distance(design, geom, x, pb, s):
    """Signed distance (mm, < 0 inside) of the point x from the CS tooth bounding the
    space (centre pb) on side s: its flank above r_a2, its tip corner rounded with radius
    CORNER_RADIUS·m (C¹: the distance is continuously differentiable across the corner),
    its tip circle below. On the flank the distance is g_s/|∇g_s| (first order)."""
    rho = CORNER_RADIUS * design.module
    K = _flank(design, geom, geom.ra2, pb, s)
    tf = jax.jacfwd(lambda r: _flank(design, geom, r, pb, s))(geom.ra2)
    tf = tf / radius(tf[0], tf[1])  # up the flank, into the tooth's height
    er = K / geom.ra2
    tc = s * jnp.stack([er[1], -er[0]])  # along the tip circle, into the tooth (away from the space)
    half = 0.5 * jnp.arccos(jnp.clip(jnp.dot(tf, tc), -1.0, 1.0))  # half the corner's angle
    bis = (tf + tc) / radius(*(tf + tc))
    O = K + bis * rho / jnp.sin(half)  # the rounding's centre
    Tf, Tc = K + tf * rho / jnp.tan(half), K + tc * rho / jnp.tan(half)
    d = x - O

    def arc(y):  # g_s: the circumferential clearance to the flank (mm)
        r = radius(y[0], y[1])
        return s * r * (pb + s * cs_half_angle(design, geom, jnp.clip(r, geom.ra2, geom.rf2)) - jnp.arctan2(y[0], y[1]))

    g, dg = jax.value_and_grad(arc)(x)
    flank = g / radius(dg[0], dg[1])
    r = radius(x[0], x[1])
    land = geom.ra2 - r
    beyond_flank = jnp.dot(x - Tf, tf) >= 0  # past the rounding, along the flank
    beyond_land = jnp.dot(x - Tc, tc) >= 0  # past the rounding, along the tip circle
    rounding = radius(d[0], d[1]) - rho
    return jnp.where(beyond_flank, flank, jnp.where(beyond_land, land, rounding))


def fs_gap(design, geom, e, t, pb, s):
    """The gap (mm) of the FS point x = Σ N_a(t) e_a of the quadratic edge e (3, 2)
    against the CS tooth bounding the space centred at pb on side s:
    :func:`tooth_distance`."""
    return tooth_distance(design, geom, _edge_shape(t) @ e, pb, s)


def _closest(e, C):
    """The edge parameter t ∈ [−1, 1] of the point of the edge e (3, 2) closest to C."""
    second = e[0] - 2 * e[1] + e[2]

    def step(_, t):
        x, dx = _edge_shape(t) @ e, _edge_shape_derivative(t) @ e
        f, df = jnp.dot(x - C, dx), jnp.dot(dx, dx) + jnp.dot(x - C, second)
        return jnp.clip(t - f / jnp.where(df > 0, df, 1.0), -1.0, 1.0)

    return jax.lax.fori_loop(0, 8, step, 0.0)


def _corner(design, geom, pb, s):
    a = pb + s * cs_half_angle(design, geom, geom.ra2)
    return geom.ra2 * jnp.stack([jnp.sin(a), jnp.cos(a)])


def corner_near(design, geom, e, pb, s):
    """(t, near): the edge parameter of the point of the FS edge e (3, 2) closest to the
    CS tip corner of side s, and whether the corner is a candidate (that point inside
    the edge, within 0.1 m of the corner)."""
    C = _corner(design, geom, pb, s)
    t = _closest(e, C)
    return t, (jnp.abs(t) < 1.0) & (radius(*(C - _edge_shape(t) @ e)) <= 0.1 * design.module)


def corner_gap(design, geom, e, pb, s, t=None):
    """The gap (mm) of the CS tip corner C of side s of the space centred at pb (on r_a2,
    at the CS flank's angle) against the FS edge e (3, 2): the signed distance (C − x*)·n
    of C from its closest point x* = x(t) on the edge (n the FS tooth's outward normal;
    < 0: the corner is inside the tooth). t (default: the closest point's) is held fixed
    in the derivatives."""
    C = _corner(design, geom, pb, s)
    if t is None:
        t = jax.lax.stop_gradient(_closest(e, C))
    dx = _edge_shape_derivative(t) @ e
    n = s * jnp.stack([dx[1], -dx[0]]) / radius(dx[0], dx[1])
    return jnp.dot(C - _edge_shape(t) @ e, n)


@jax.jit
def _point_data(design, xe, xi, phi_b, side):
    """The FS points against the CS tooth: c = :func:`fs_gap`."""
    geom = geometry(design)

    def one(e, t, pb, s):
        flat = e.reshape(-1)
        gap = lambda flat: fs_gap(design, geom, flat.reshape(3, 2), t, pb, s)
        c, grad = jax.value_and_grad(gap)(flat)
        x = _edge_shape(t) @ e
        dx = _edge_shape_derivative(t) @ e
        normal = grad.reshape(3, 2).sum(0)  # ∂c/∂x: c depends on the nodes through x = Σ N_a x_a, Σ N_a = 1
        r = radius(x[0], x[1])
        return c, grad, jax.hessian(gap)(flat), normal, x, r, radius(dx[0], dx[1]), (r >= geom.ra2 - 0.2 * design.module) & (r <= geom.rf2)

    return jax.vmap(one)(xe, xi, phi_b, side)


@jax.jit
def _corner_data(design, xe, phi_b, side):
    """The CS tip corners against the FS edges: c = :func:`corner_gap`. A candidate where
    the closest point lies inside the edge within 0.1 m of the corner."""
    geom = geometry(design)

    def one(e, pb, s):
        t, near = corner_near(design, geom, e, pb, s)
        flat = e.reshape(-1)
        gap = lambda flat: corner_gap(design, geom, flat.reshape(3, 2), pb, s, t)
        c, grad = jax.value_and_grad(gap)(flat)
        x = _edge_shape(t) @ e
        dx = _edge_shape_derivative(t) @ e
        return c, grad, jax.hessian(gap)(flat), grad.reshape(3, 2).sum(0), x, radius(x[0], x[1]), radius(dx[0], dx[1]), near

    return jax.vmap(one)(xe, phi_b, side)


def point_data(prob: Problem, u: np.ndarray, psi: float) -> PointData:
    """:class:`PointData` of the displacements u (N, 2) with the CS turned by −ψ (rad)."""
    p = prob.points
    xe = jnp.asarray((prob.X + u)[p.nodes])
    pb, sd = jnp.asarray(p.phi_b - psi), jnp.asarray(p.side)
    out = _point_data(prob.design, xe, jnp.asarray(p.xi), pb, sd)
    k = np.flatnonzero(p.corner)
    if len(k):
        corner = _corner_data(prob.design, xe[k], pb[k], sd[k])
        out = tuple(jnp.asarray(a).at[k].set(b) for a, b in zip(out, corner))
    return PointData(*(np.asarray(a) for a in out))


def with_corners(prob: Problem, u: np.ndarray) -> Problem:
    """``prob`` with the CS tip corners added as candidates: for each flank whose deformed
    span (displacements u, the assembled ring) reaches r_a2, against the edge it crosses
    r_a2 on."""
    p = prob.points
    gauss = ~p.corner & (p.xi < 1.0)
    first = np.flatnonzero(gauss)
    x = prob.X + u
    rows = []
    for j in first[:: 2 * prob.mesh.flank.shape[2]]:  # the first Gauss point of each flank
        edges = p.nodes[j : j + 2 * prob.mesh.flank.shape[2] : 2]  # (H, 3) the flank's edges
        r = np.hypot(*x[edges].transpose(2, 0, 1))  # (H, 3)
        crossing = np.flatnonzero((r[:, 0] <= prob.ra2) & (r[:, 2] >= prob.ra2))
        if len(crossing):
            rows.append((edges[crossing[0]], j))
    if not rows:
        return prob
    nodes = np.stack([e for e, _ in rows])
    src = np.array([j for _, j in rows])
    corners = Points(nodes, np.zeros(len(src)), np.ones(len(src), bool), np.zeros(len(src)), p.phi_b[src], p.side[src], p.tooth[src])
    return prob._replace(points=Points(*(np.concatenate([a, b]) for a, b in zip(p, corners))))
