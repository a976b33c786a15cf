"""The CPS8 element: patch tests on a distorted mesh, rigid-body modes, rank, tangent."""

from types import SimpleNamespace

import jax
import numpy as np
import pytest

from swgjax.fem._assembly import assemble, assembler, element_state
from swgjax.fem._element import force_and_tangent, internal_force, shape
from swgjax.fem._solve import Material

MAT = Material(206000.0, 0.3)


def distorted_patch():
    """2×2 CPS8 patch on [0, 2]², interior corner moved and midsides curved (det J > 0)."""
    g = np.linspace(0.0, 2.0, 5)
    X, Y = np.meshgrid(g, g, indexing="ij")  # double-resolution grid [i (x), j (y)]
    X, Y = X.copy(), Y.copy()
    X[2, 2], Y[2, 2] = 1.15, 0.9  # interior corner
    X[1, 2] += 0.06  # curved interior edges
    Y[2, 1] -= 0.05
    Y[2, 3] += 0.04
    X[3, 2] -= 0.05
    X[1, 1], Y[1, 1] = 0.55, 0.45  # midside positions of the interior don't matter here
    ids = np.arange(25).reshape(5, 5)
    elems = []
    for i in range(2):
        for j in range(2):
            a, b = 2 * i, 2 * j
            elems.append([ids[a, b], ids[a + 2, b], ids[a + 2, b + 2], ids[a, b + 2],
                          ids[a + 1, b], ids[a + 2, b + 1], ids[a + 1, b + 2], ids[a, b + 1]])
    elems = np.array(elems)
    used = np.unique(elems)  # the cell centres are not CPS8 nodes
    new = -np.ones(25, int)
    new[used] = np.arange(len(used))
    nodes = np.stack([X.ravel(), Y.ravel()], -1)[used]
    return SimpleNamespace(nodes=nodes, elements=new[elems])


def boundary_nodes(nodes):
    x, y = nodes.T
    return np.flatnonzero((np.abs(x) < 1e-12) | (np.abs(x - 2) < 1e-12) | (np.abs(y) < 1e-12) | (np.abs(y - 2) < 1e-12))


def test_patch_is_distorted_and_interior_exists():
    mesh = distorted_patch()
    assert len(mesh.nodes) == 21
    assert len(mesh.nodes) - len(boundary_nodes(mesh.nodes)) == 5


@pytest.mark.parametrize("nonlinear", [False, True])
def test_patch_test_constant_strain_reproduced_exactly(nonlinear):
    """Linear field u = A X prescribed on the boundary: interior nodes follow it exactly.

    Linear: Newton converges in one step. Nonlinear (SVK): a homogeneous deformation is
    an exact equilibrium, so the assembled residual of the interior dofs vanishes there.
    """
    mesh = distorted_patch()
    A = np.array([[2e-3, -1e-3], [5e-4, -1.5e-3]]) * (50 if nonlinear else 1)
    exact = mesh.nodes @ A.T
    asm = assembler(mesh)
    bnd = boundary_nodes(mesh.nodes)
    fixed = np.concatenate([2 * bnd, 2 * bnd + 1])
    free = np.setdiff1d(np.arange(asm.n_dofs), fixed)
    u = np.zeros(asm.n_dofs)
    u[fixed] = exact.ravel()[fixed]
    for _ in range(8):  # Newton (one step suffices when linear)
        fe, ke = element_state(asm, u.reshape(-1, 2), MAT, nonlinear)
        f, K = assemble(asm, fe, ke)
        if np.linalg.norm(f[free]) <= 1e-12 * np.linalg.norm(fe):
            break
        u[free] -= np.linalg.solve(K[free][:, free].toarray(), f[free])
    np.testing.assert_allclose(u.reshape(-1, 2), exact, rtol=0, atol=1e-13)
    # and the exact field has zero interior residual
    fe, _ = element_state(asm, exact, MAT, nonlinear)
    f, _ = assemble(asm, fe, np.zeros((len(fe), 16, 16)))
    assert np.linalg.norm(f[free]) <= 1e-11 * np.linalg.norm(fe)


def one_element():
    X = np.array([[0, 0], [1.2, 0.1], [1.0, 1.1], [-0.1, 0.9], [0.6, -0.05], [1.15, 0.6], [0.45, 1.05], [-0.02, 0.45]])
    return X


def test_rigid_body_modes_have_zero_energy():
    X = one_element()
    _, K = force_and_tangent(X, np.zeros((8, 2)), MAT.E, MAT.nu, False)
    K = np.asarray(K)
    scale = np.abs(K).max()
    tx = np.tile([1.0, 0.0], 8)
    ty = np.tile([0.0, 1.0], 8)
    rot = np.stack([-X[:, 1], X[:, 0]], -1).ravel()
    for mode in (tx, ty, rot):
        assert abs(mode @ K @ mode) <= 1e-12 * scale * (mode @ mode)
        assert np.abs(K @ mode).max() <= 1e-12 * scale * np.abs(mode).max()


def test_finite_rigid_rotation_gives_no_force_nonlinear():
    """SVK is objective: a finite rotation of the element produces no internal force."""
    X = one_element()
    a = 0.7
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    u = X @ R.T - X + np.array([0.3, -0.2])
    f = np.asarray(internal_force(X, u, MAT.E, MAT.nu, True))
    f_ref = np.abs(np.asarray(internal_force(X, 0.01 * X, MAT.E, MAT.nu, True))).max()
    assert np.abs(f).max() <= 1e-12 * f_ref


def test_stiffness_symmetric_psd_rank_13():
    X = one_element()
    _, K = force_and_tangent(X, np.zeros((8, 2)), MAT.E, MAT.nu, False)
    K = np.asarray(K)
    np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    ev = np.linalg.eigvalsh(K)
    tol = 1e-10 * ev.max()
    assert ev.min() > -tol
    assert int(np.sum(ev > tol)) == 13  # 16 dofs − 3 rigid modes, full 3×3 Gauss integration


def test_nonlinear_tangent_matches_central_differences():
    X = one_element()
    rng = np.random.default_rng(0)
    u = 0.02 * rng.standard_normal((8, 2))
    _, K = force_and_tangent(X, u, MAT.E, MAT.nu, True)
    h = 1e-7
    fd = np.empty((16, 16))
    for j in range(16):
        du = np.zeros(16)
        du[j] = h
        fp = np.asarray(internal_force(X, u + du.reshape(8, 2), MAT.E, MAT.nu, True)).ravel()
        fm = np.asarray(internal_force(X, u - du.reshape(8, 2), MAT.E, MAT.nu, True)).ravel()
        fd[:, j] = (fp - fm) / (2 * h)
    np.testing.assert_allclose(np.asarray(K), fd, rtol=0, atol=1e-6 * np.abs(fd).max())


def test_shape_functions_partition_of_unity_and_kronecker():
    from swgjax.fem._element import CORNERS

    N = np.array([np.asarray(shape(*p)) for p in CORNERS])
    np.testing.assert_allclose(N, np.eye(8), atol=1e-15)
    xi = jax.random.uniform(jax.random.PRNGKey(1), (20, 2), minval=-1, maxval=1)
    sums = np.array([float(np.sum(shape(a, b))) for a, b in np.asarray(xi)])
    np.testing.assert_allclose(sums, 1.0, atol=1e-14)
