"""The 8-node serendipity quadrilateral in plane stress, written in JAX.

Local node order (Abaqus CPS8, ANSYS PLANE183): corners (−1,−1), (1,−1), (1,1), (−1,1),
then the midsides (0,−1), (1,0), (0,1), (−1,0); corners run counter-clockwise in (x, y).
Integration: 3×3 Gauss–Legendre. Units: lengths mm, E in MPa (N/mm²), forces N per mm
of thickness (unit thickness).

The element is defined by its internal-force vector f_e(u_e) alone; the tangent is its
Jacobian by ``jax.jacfwd``. Two kinematics:

- linear: ε = sym ∇u, σ = C ε, f_aI = Σ_g σ_Ij ∂N_a/∂X_j |J| w_g;
- total-Lagrangian St Venant–Kirchhoff: F = I + ∇u, E = ½(FᵀF − I), S = C E,
  with E evaluated as ½(H + Hᵀ + HᵀH), H = ∇u, which avoids the cancellation of
  FᵀF − I (strains ~1e-3 would lose three digits),
  P = F S, f_aI = Σ_g P_IJ ∂N_a/∂X_J |J| w_g.

C is the plane-stress law σ = E/(1 − ν²)·((1 − ν) ε + ν tr(ε) I), used for S and E in
the nonlinear case as well (the usual 2D SVK; the thickness change is not modelled).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from .._small_linalg import det2, inv2

CORNERS = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1), (0, -1), (1, 0), (0, 1), (-1, 0)], float)
"""Reference coordinates (ξ, η) of the 8 local nodes."""

_g = np.sqrt(0.6)
_GP1 = np.array([-_g, 0.0, _g])
_GW1 = np.array([5.0, 8.0, 5.0]) / 9.0
GAUSS_POINTS = np.array([(a, b) for b in _GP1 for a in _GP1])  # (9, 2), ξ fastest
GAUSS_WEIGHTS = np.array([wa * wb for wb in _GW1 for wa in _GW1])  # (9,)


def shape(xi, eta):
    """Serendipity shape functions N_a(ξ, η), shape (8,)."""
    xa, ya = CORNERS[:, 0], CORNERS[:, 1]
    corner = 0.25 * (1 + xi * xa) * (1 + eta * ya) * (xi * xa + eta * ya - 1)
    mid_xi = 0.5 * (1 - xi * xi) * (1 + eta * ya)  # nodes with ξ_a = 0
    mid_eta = 0.5 * (1 + xi * xa) * (1 - eta * eta)  # nodes with η_a = 0
    return jnp.concatenate([corner[:4], jnp.where(xa[4:] == 0, mid_xi[4:], mid_eta[4:])])


_shape_grad = jax.jacfwd(lambda p: shape(p[0], p[1]))


def shape_grad(xi, eta):
    """∂N_a/∂(ξ, η), shape (8, 2)."""
    return _shape_grad(jnp.array([xi, eta]))


@functools.cache
def tables(points: tuple[tuple[float, float], ...] = tuple(map(tuple, GAUSS_POINTS))):
    """(N (P, 8), ∂N/∂(ξ, η) (P, 8, 2)) at reference ``points`` (default: the 9 Gauss points).

    Computed on first use, not at import.
    """
    p = np.asarray(points, float)
    with jax.ensure_compile_time_eval():  # constants, even when first asked for under jit
        n, dn = _tables(p)
    return np.asarray(n), np.asarray(dn)


@jax.jit
def _tables(p):
    """Shape functions and their reference gradients at points p (P, 2): one compiled call."""
    return jax.vmap(shape)(p[:, 0], p[:, 1]), jax.vmap(shape_grad)(p[:, 0], p[:, 1])


def jacobian(X, dn_ref=None):
    """dx/dξ (P, 2, 2) of the element X (8, 2) at the P points of ``dn_ref`` (P, 8, 2).

    The default points are the 9 Gauss points.
    """
    dn_ref = tables()[1] if dn_ref is None else dn_ref
    return jnp.einsum("ai,gaj->gij", X, dn_ref)


def gradients(X, dn_ref=None):
    """(∂N_a/∂X (P, 8, 2), det J (P,)) at the points of ``dn_ref`` (default: Gauss points)."""
    dn_ref = tables()[1] if dn_ref is None else dn_ref
    J = jacobian(X, dn_ref)
    return jnp.einsum("gaj,gji->gai", dn_ref, inv2(J)), det2(J)


def plane_stress(strain, E, nu):
    """σ (or S) from ε (or Green–Lagrange E), plane stress, for (..., 2, 2) tensors."""
    tr = jnp.trace(strain, axis1=-2, axis2=-1)[..., None, None]
    return E / (1 - nu * nu) * ((1 - nu) * strain + nu * tr * jnp.eye(2))


def green_lagrange(H):
    """E = ½(FᵀF − I) = ½(H + Hᵀ + HᵀH) of the displacement gradients H (..., 2, 2)."""
    return 0.5 * (H + jnp.swapaxes(H, -1, -2) + jnp.einsum("...ki,...kj->...ij", H, H))


def displacement_gradient(X, u, dn_ref=None):
    """∇u = ∂u/∂X (P, 2, 2) at the points of ``dn_ref``, with ∂N/∂X and det J."""
    dN, det = gradients(X, dn_ref)
    return jnp.einsum("ai,gaj->gij", u, dN), dN, det


def internal_force(X, u, E, nu, nonlinear: bool):
    """Element internal-force vector f_e (8, 2), N, for node coordinates X and displacements u."""
    H, dN, det = displacement_gradient(X, u)
    if nonlinear:
        P = (jnp.eye(2) + H) @ plane_stress(green_lagrange(H), E, nu)
    else:
        P = plane_stress(0.5 * (H + jnp.swapaxes(H, -1, -2)), E, nu)
    return jnp.einsum("gij,gaj,g->ai", P, dN, det * GAUSS_WEIGHTS)


def cauchy_stress(X, u, E, nu, nonlinear: bool, dn_ref=None):
    """Cauchy stress (P, 2, 2), MPa, at the points of ``dn_ref``: C ε, or F S Fᵀ / det F."""
    H, _, _ = displacement_gradient(X, u, dn_ref)
    if not nonlinear:
        return plane_stress(0.5 * (H + jnp.swapaxes(H, -1, -2)), E, nu)
    F = jnp.eye(2) + H
    S = plane_stress(green_lagrange(H), E, nu)
    return F @ S @ jnp.swapaxes(F, -1, -2) / det2(F)[:, None, None]


def von_mises(sigma):
    """Plane-stress von Mises stress √(σ_xx² − σ_xx σ_yy + σ_yy² + 3 σ_xy²) of (..., 2, 2)."""
    sx, sy, txy = sigma[..., 0, 0], sigma[..., 1, 1], sigma[..., 0, 1]
    return jnp.sqrt(sx * sx - sx * sy + sy * sy + 3 * txy * txy)


def force_and_tangent(X, u, E, nu, nonlinear: bool):
    """(f_e (8, 2), K_e = ∂f_e/∂u_e (16, 16)) with dofs ordered (node, component)."""

    def f(flat):
        out = internal_force(X, flat.reshape(8, 2), E, nu, nonlinear).reshape(16)
        return out, out

    K, fe = jax.jacfwd(f, has_aux=True)(u.reshape(16))
    return fe.reshape(8, 2), K


batched_force_and_tangent = jax.jit(
    jax.vmap(force_and_tangent, in_axes=(0, 0, None, None, None)), static_argnums=4
)
"""``force_and_tangent`` vmapped over elements: (X (E, 8, 2), u (E, 8, 2), E, ν, nonlinear)."""

compiled_von_mises = jax.jit(von_mises)
"""``von_mises`` of stress arrays, compiled once per shape."""

batched_jacobian_det = jax.jit(jax.vmap(lambda X: det2(jacobian(X))))
"""det(dx/dξ) at the 9 Gauss points of every element, (E, 9)."""

batched_cauchy = jax.jit(jax.vmap(cauchy_stress, in_axes=(0, 0, None, None, None, None)), static_argnums=4)
"""``cauchy_stress`` vmapped over elements: (X, u, E, ν, nonlinear, dn_ref (P, 8, 2))."""
