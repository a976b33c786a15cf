"""The FE system of formulation §7 in local dofs: supports, unknowns and residual.

Unknowns z = (q, s): the local nodal dofs q (2N) and the support scale s. Inner-surface
nodes carry (u·e_r, u·e_θ), every other node (u_x, u_y); u = T q with T orthogonal,
e_r = (sin Θ, cos Θ), e_θ = (cos Θ, −sin Θ).

Supports (the wave generator's contact):

- ``surface``: u·e_r = s·w(Θ) on every inner-surface node (the cam, and the seed's set-up);
  the last equation is s = λ, the load factor.
- ``rollers``: u·e_r = s·w(Θ) only on the patch |Θ − Θ_c| ≤ h of each roller
  (Θ_c = β for the four-roller, 0 for the two-roller generator; h = 0.5°), the rest of
  the inner surface free; the last equation makes the FE's own u·e_r at the node
  (r_m, Θ = 0) equal λ·w0, which fixes s (like for like with the analytic w0).

Symmetry fixes u_x on Θ = 0 and u_y on Θ = π/2 (u·e_θ for the inner corner nodes).

The residual F(z; design) has one row per unknown: the local internal force
(Tᵀ f_int)_i on a free dof, E·(q_i − s·g_i) on a prescribed dof (g_i = w(Θ_i) on the
patch, 0 on symmetry), and E times the support equation. The factor E (Young's modulus
times the unit thickness, N/mm) gives every row the unit of a force, which keeps the
tangent well conditioned. It is one JAX function of the design (the
node coordinates by :func:`swgjax.fem._mesh.node_coordinates`), used by the Newton solve
(its value) and by the adjoint (its derivatives). Which inner nodes are prescribed is a
mask computed from the design and held constant under differentiation: the patch moves
with β through its values w(Θ; β), and the node set changes only where a node crosses
the patch edge.
"""

from __future__ import annotations

import hashlib
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from .._wave_generator import displacement
from ._element import batched_force_and_tangent, internal_force
from ._mesh import node_coordinates

SUPPORTS = ("rollers", "surface")
PATCH_HALF_WIDTH = math.radians(0.5)
"""Half-width h of a roller's contact patch on the inner surface, rad (formulation §7)."""


def default_support(design) -> str:
    """``rollers`` for roller generators, ``surface`` for the cosine cam."""
    return "surface" if design.wave_generator == "cosine" else "rollers"


def check_support(design, support: str | None) -> str:
    """The support to use (``None`` → :func:`default_support`); one-line error if invalid."""
    if support is None:
        return default_support(design)
    if support not in SUPPORTS:
        raise ValueError(f"support={support!r} is invalid: allowed are {', '.join(SUPPORTS)}")
    if support == "rollers" and design.wave_generator == "cosine":
        raise ValueError(
            "support='rollers' is invalid for wave_generator='cosine' (a cam, not rollers): "
            "allowed is support='surface'"
        )
    return support


class System:
    """Static structure of the FE system of one mesh topology and support.

    A static argument of compiled functions: compared and hashed by its content (a
    digest of the arrays), so two systems of the same topology share the programs.
    """

    def __init__(self, mesh, support: str, patch_half_width: float):
        self.support = support
        self.patch_half_width = float(patch_half_width)
        self.recipe = np.asarray(mesh.recipe)
        self.elements = np.asarray(mesh.elements)
        self.n_nodes = len(mesh.recipe)
        self.inner = np.asarray(mesh.inner)
        on_inner = np.zeros(self.n_nodes, bool)
        on_inner[self.inner] = True
        sym_x, sym_y = np.asarray(mesh.sym_x), np.asarray(mesh.sym_y)
        # Symmetry: u_x (local 0) off the inner surface and u·e_θ (local 1) on it at Θ = 0;
        # local 1 (u_y, or u·e_θ = −u_y on the inner corner) at Θ = π/2.
        self.symmetry = np.unique(np.concatenate([2 * sym_x + on_inner[sym_x], 2 * sym_y + 1]))
        self.radial = 2 * self.inner  # the local u·e_r dof of each inner node
        neutral0 = int(np.asarray(mesh.neutral)[0])  # (r_m, Θ = 0): e_r = +y
        self.gauge = 2 * neutral0 + 1 if support == "rollers" else -1
        self.edofs = (2 * self.elements[:, :, None] + np.arange(2)).reshape(-1, 16)
        self.n = 2 * self.n_nodes + 1  # unknowns (q, s)
        digest = hashlib.sha256()
        for a in (self.recipe, self.elements, self.inner, self.symmetry):
            digest.update(np.ascontiguousarray(a).tobytes())
        self._key = (digest.hexdigest(), support, self.patch_half_width, self.gauge)

    def __hash__(self):
        return hash(self._key)

    def __eq__(self, other):
        return isinstance(other, System) and self._key == other._key


def fe_system(mesh, support: str, patch_half_width: float = PATCH_HALF_WIDTH) -> System:
    """The :class:`System` of ``mesh`` with ``support`` (already checked)."""
    if not 0 < patch_half_width < math.pi / 4:
        raise ValueError(
            f"patch_half_width={patch_half_width} rad is invalid: allowed is 0 < it < pi/4"
        )
    return System(mesh, support, patch_half_width)


def inner_angles(X, system: System):
    """Θ of the inner-surface nodes (M,), rad, from the node coordinates X (N, 2)."""
    p = X[system.inner]
    return jnp.arctan2(p[:, 0], p[:, 1])


def supports(design, X, system: System):
    """(mask (M,), g (M,)): which inner nodes have u·e_r prescribed (1.0/0.0, constant
    under differentiation) and their unscaled values w(Θ), mm."""
    theta = inner_angles(X, system)
    g = displacement(design, theta).w
    if system.support == "surface":
        return jnp.ones_like(theta), g
    centre = design.roller_angle if design.wave_generator == "four_roller" else 0.0
    mask = jnp.abs(jax.lax.stop_gradient(theta - centre)) <= system.patch_half_width * (1 + 1e-12)
    return mask.astype(theta.dtype), g


def to_global(q, X, system: System):
    """Nodal displacements u (N, 2) in S_w of the local dofs q (2N,)."""
    u = q.reshape(-1, 2)
    theta = inner_angles(X, system)
    s, c = jnp.sin(theta), jnp.cos(theta)
    a, b = u[system.inner, 0], u[system.inner, 1]  # (u·e_r, u·e_θ)
    return u.at[system.inner].set(jnp.stack([a * s + b * c, a * c - b * s], axis=-1))


def to_local(u, X, system: System):
    """Local dofs q (2N,) of nodal displacements u (N, 2) (the inverse of :func:`to_global`)."""
    theta = inner_angles(X, system)
    s, c = jnp.sin(theta), jnp.cos(theta)
    ux, uy = u[system.inner, 0], u[system.inner, 1]
    return u.at[system.inner].set(jnp.stack([ux * s + uy * c, ux * c - uy * s], axis=-1)).reshape(-1)


def residual(z, design, system: System, material, nonlinear: bool, load=1.0):
    """F (2N + 1,), the residual of the unknowns z = (q, s) at load factor ``load``."""
    return _residual_and_forces(z, design, system, material, nonlinear, load)[0]


def _residual_and_forces(z, design, system, material, nonlinear, load):
    X = node_coordinates(design, system.recipe)
    q, s = z[:-1], z[-1]
    u = to_global(q, X, system)
    Xe, ue = X[system.elements], u[system.elements]
    fe = jax.vmap(internal_force, in_axes=(0, 0, None, None, None))(Xe, ue, material.E, material.nu, nonlinear)
    f = jnp.zeros(2 * system.n_nodes).at[system.edofs.ravel()].add(fe.reshape(-1))
    F = to_local(f.reshape(-1, 2), X, system)
    mask, g = supports(design, X, system)
    radial = system.radial
    k = material.E  # N/mm: prescribed rows in force units
    F = F.at[radial].set(mask * k * (q[radial] - s * g) + (1 - mask) * F[radial])
    F = F.at[system.symmetry].set(k * q[system.symmetry])
    w0 = design.deformation * design.module
    last = q[system.gauge] - load * w0 if system.gauge >= 0 else s - load
    return jnp.append(F, k * last), fe


class State(NamedTuple):
    """The residual and what the sparse tangent needs, at one iterate."""

    F: np.ndarray  # (2N + 1,) residual
    scale: float  # F_scale, N
    mask: np.ndarray  # (M,) prescribed inner nodes
    g: np.ndarray  # (M,) w(Θ) of the inner nodes, mm
    theta: np.ndarray  # (M,) Θ of the inner nodes, rad
    ke: np.ndarray  # (E, 16, 16) element tangents ∂f_e/∂u_e


def element_state(z, design, system: System, material, nonlinear: bool, load):
    """(F, F_scale, mask, g, Θ, k_e) at z, in JAX: what the sparse tangent needs (see :class:`State`)."""
    F, fe = _residual_and_forces(z, design, system, material, nonlinear, load)
    scale = jnp.linalg.norm(fe)  # F_scale: all element internal-force vectors stacked, N
    X = node_coordinates(design, system.recipe)
    u = to_global(z[:-1], X, system)
    _, ke = batched_force_and_tangent(X[system.elements], u[system.elements], material.E, material.nu, nonlinear)
    mask, g = supports(design, X, system)
    return F, scale, mask, g, inner_angles(X, system), ke


_compiled_state = jax.jit(element_state, static_argnums=(2, 4))


def state(z, design, system: System, material, nonlinear: bool, load: float = 1.0) -> State:
    """:class:`State` at the concrete unknowns z (2N + 1,)."""
    out = _compiled_state(jnp.asarray(z), design, system, material, nonlinear, float(load))
    F, scale, mask, g, theta, ke = (np.asarray(a) for a in out)
    return State(F, float(scale), mask, g, theta, ke)


def tangent(st: State, system: System, material) -> sp.csc_matrix:
    """∂F/∂z (2N + 1)² as a sparse matrix, from the element tangents of ``st``."""
    n2 = 2 * system.n_nodes
    rows = np.repeat(system.edofs, 16, axis=1).ravel()
    cols = np.tile(system.edofs, (1, 16)).ravel()
    K = sp.csr_matrix((st.ke.ravel(), (rows, cols)), shape=(n2, n2))
    s, c = np.sin(st.theta), np.cos(st.theta)
    i = system.inner
    other = np.setdiff1d(np.arange(n2), np.concatenate([2 * i, 2 * i + 1]))
    T = sp.csr_matrix(
        (
            np.concatenate([s, c, c, -s, np.ones(len(other))]),
            (np.concatenate([2 * i, 2 * i, 2 * i + 1, 2 * i + 1, other]), np.concatenate([2 * i, 2 * i + 1, 2 * i, 2 * i + 1, other])),
        ),
        shape=(n2, n2),
    )
    Kq = (T.T @ K @ T).tocsr()
    prescribed = np.zeros(n2)
    prescribed[system.radial] = st.mask
    prescribed[system.symmetry] = 1.0
    k = float(material.E)
    A = sp.diags(1.0 - prescribed) @ Kq + sp.diags(k * prescribed)
    col = np.zeros(n2)
    col[system.radial] = -k * st.mask * st.g  # ∂E(q_i − s g_i)/∂s
    row = np.zeros(n2 + 1)
    row[system.gauge if system.gauge >= 0 else -1] = k
    return sp.vstack([sp.hstack([A, sp.csr_matrix(col[:, None])]), sp.csr_matrix(row[None, :])], format="csc")


def free_rows(mask, system: System):
    """Boolean (2N + 1,) of the force rows (the unknowns not prescribed), from the patch
    mask (M,) of :func:`supports`; the rows the Newton residual is measured on."""
    base = np.ones(system.n, bool)
    base[system.symmetry] = False
    base[-1] = False  # the support equation
    return jnp.asarray(base).at[system.radial].set(mask == 0)
