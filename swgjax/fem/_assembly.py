"""Global assembly: JAX element kernels vmapped over elements, scattered into scipy.sparse.

Dof numbering: node n has dofs (2n, 2n + 1) = (u_x, u_y). The element kernels run in one
jitted, vmapped call; the scatter into a CSR matrix (duplicates summed) is scipy's.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from ._element import batched_force_and_tangent


class Assembler(NamedTuple):
    """Precomputed scatter indices of a mesh."""

    X: jnp.ndarray  # (E, 8, 2) element node coordinates, mm
    elements: np.ndarray  # (E, 8) node ids
    edofs: np.ndarray  # (E, 16) global dofs of each element, (node, component) order
    rows: np.ndarray  # (E·256,) row index of every element-matrix entry
    cols: np.ndarray  # (E·256,) column index
    n_dofs: int


def assembler(mesh) -> Assembler:
    """Scatter indices for ``mesh``."""
    elements = np.asarray(mesh.elements)
    edofs = (2 * elements[:, :, None] + np.arange(2)).reshape(-1, 16)
    rows = np.repeat(edofs, 16, axis=1).ravel()
    cols = np.tile(edofs, (1, 16)).ravel()
    X = jnp.asarray(np.asarray(mesh.nodes)[elements])
    return Assembler(X, elements, edofs, rows, cols, 2 * len(mesh.nodes))


def element_state(asm: Assembler, u, material, nonlinear: bool):
    """Element forces (E, 8, 2) and tangents (E, 16, 16) at nodal displacements u (N, 2)."""
    ue = jnp.asarray(np.asarray(u)[asm.elements])
    fe, ke = batched_force_and_tangent(asm.X, ue, float(material.E), float(material.nu), nonlinear)
    return np.asarray(fe), np.asarray(ke)


def assemble(asm: Assembler, fe, ke):
    """(global internal-force vector (2N,), tangent CSR (2N, 2N)) from element arrays."""
    f = np.bincount(asm.edofs.ravel(), weights=np.asarray(fe).ravel(), minlength=asm.n_dofs)
    K = sp.csr_matrix((np.asarray(ke).ravel(), (asm.rows, asm.cols)), shape=(asm.n_dofs, asm.n_dofs))
    return f, K
