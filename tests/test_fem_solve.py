"""FEM solves: scikit-fem cross-check, plain ring, mesh convergence, Newton, post-processing."""

import dataclasses
import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree

import swgjax
from swgjax.fem import (
    LEVELS,
    ConvergenceError,
    Material,
    Resolution,
    build_mesh,
    rim_von_mises,
    solve_linear,
    solve_nonlinear,
    tooth_results,
)
from swgjax.fem._element import shape

SEED = swgjax.seed_design()
G = swgjax.geometry(SEED, np)


@pytest.fixture(scope="module")
def coarse():
    return build_mesh(SEED, LEVELS["coarse"])


def skfem_linear(mesh, design, material):
    """Independent solve: scikit-fem's ElementQuadS2 and assembly, BCs by an explicit basis."""
    from skfem import Basis, ElementQuadS2, ElementVector, MeshQuad2, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    X = mesh.nodes[mesh.elements]  # (E, 8, 2)
    centre = np.einsum("a,eai->ei", np.asarray(shape(0.0, 0.0)), X)  # on the 8-node map
    doflocs = np.concatenate([mesh.nodes, centre]).T
    t = np.concatenate([mesh.elements.T, len(mesh.nodes) + np.arange(len(X))[None]], axis=0)
    m = MeshQuad2(doflocs, t)
    basis = Basis(m, ElementVector(ElementQuadS2()), intorder=5)
    lam, mu = lame_parameters(material.E, material.nu)
    K = asm(linear_elasticity(2 * lam * mu / (lam + 2 * mu), mu), basis)  # plane stress λ*
    # skfem dof → (node, component) by location
    dx = np.concatenate([basis.nodal_dofs[0], basis.facet_dofs[0]])
    dy = np.concatenate([basis.nodal_dofs[1], basis.facet_dofs[1]])
    _, node = cKDTree(mesh.nodes).query(basis.doflocs[:, dx].T)
    perm = np.empty(2 * len(mesh.nodes), int)
    perm[2 * node], perm[2 * node + 1] = dx, dy
    K = K[perm][:, perm]  # now in (node, component) order
    # u = B a + u0: inner nodes keep only their tangential amplitude, symmetry removes a dof
    n = len(mesh.nodes)
    r = np.hypot(*mesh.nodes.T)
    th = np.arctan2(mesh.nodes[:, 0], mesh.nodes[:, 1])
    inner = np.abs(r - float(swgjax.geometry(design).rin)) < 1e-9
    sx, sy = np.abs(mesh.nodes[:, 0]) < 1e-9, np.abs(mesh.nodes[:, 1]) < 1e-9
    cols, rows, vals, u0 = [], [], [], np.zeros(2 * n)
    c = 0
    w = np.asarray(swgjax.displacement(design, th, xp=np).w)
    for i in range(n):
        if inner[i]:
            u0[2 * i : 2 * i + 2] = w[i] * np.array([math.sin(th[i]), math.cos(th[i])])
            if not (sx[i] or sy[i]):
                rows += [2 * i, 2 * i + 1]
                vals += [math.cos(th[i]), -math.sin(th[i])]
                cols += [c, c]
                c += 1
        else:
            for comp, fixed in ((0, sx[i]), (1, sy[i])):
                if not fixed:
                    rows.append(2 * i + comp)
                    vals.append(1.0)
                    cols.append(c)
                    c += 1
    B = sp.csr_matrix((vals, (rows, cols)), shape=(2 * n, c))
    a = spla.spsolve((B.T @ K @ B).tocsc(), -(B.T @ (K @ u0)))
    return (B @ a + u0).reshape(n, 2)


def test_matches_scikit_fem_on_toothed_mesh():
    design = dataclasses.replace(SEED, z_flex=40, z_circular=42, module=0.5, rim_thickness=0.6)
    mesh = build_mesh(design, LEVELS["coarse"])
    assert 50 < len(mesh.elements) < 200  # a small toothed mesh
    u = solve_linear(mesh, design, Material()).u
    ref = skfem_linear(mesh, design, Material())
    err = np.abs(u - ref).max() / np.abs(ref).max()
    assert err <= 1e-6, err
    assert err <= 1e-9  # in practice only round-off separates the two codes


def test_displacements_independent_of_E(coarse):
    a = solve_linear(coarse, SEED, Material(206000.0, 0.3)).u
    b = solve_linear(coarse, SEED, Material(70000.0, 0.3)).u
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_boundary_conditions_hold(coarse):
    u = solve_nonlinear(coarse, SEED, steps=1).u
    X = coarse.nodes[coarse.inner]
    th = np.arctan2(X[:, 0], X[:, 1])
    ur = np.sum(u[coarse.inner] * np.stack([np.sin(th), np.cos(th)], -1), -1)
    np.testing.assert_allclose(ur, np.asarray(swgjax.displacement(SEED, th).w), atol=1e-13)
    assert np.abs(u[coarse.sym_x, 0]).max() < 1e-14 and np.abs(u[coarse.sym_y, 1]).max() < 1e-14


def test_plain_ring_approaches_thin_ring_theory_as_rim_thins():
    """Cosine WG, no teeth: max|v_FEM − v| / (w0/2) falls with the rim thickness, and the
    inner-surface von Mises stress approaches the thin-ring bending stress
    E (s_r/2) |w + w″| / r_m² = E (s_r/2) 3 w0 / r_m² (curved-beam excess ∝ s_r/r_m)."""
    errors, stress_ratio = [], []
    for s_r in (0.6, 0.3, 0.15):
        design = dataclasses.replace(SEED, wave_generator="cosine", rim_thickness=s_r)
        g = swgjax.geometry(design)
        mesh = build_mesh(design, Resolution(rim=2, height=1, tooth=2, space=2), teeth=False)
        u = solve_linear(mesh, design).u
        ids = mesh.neutral[mesh.axis]
        th = mesh.phi
        v = np.sum(u[ids] * np.stack([np.cos(th), -np.sin(th)], -1), -1)
        w0 = float(g.w0)
        errors.append(np.abs(v - (-(w0 / 2) * np.sin(2 * th))).max() / (w0 / 2))
        sigma = rim_von_mises(mesh, u, Material(), False).inner_max
        stress_ratio.append(sigma / (Material().E * s_r / 2 * 3 * w0 / float(g.rm) ** 2))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.01  # 1 % of the amplitude at s_r/r_m ≈ 1.1 %
    assert 1 < stress_ratio[2] < stress_ratio[1] < stress_ratio[0] < 1.03


def test_mesh_convergence_of_tip_clearance():
    """Linear solve at the three levels: the default level is within 0.05 µm of the finest."""
    tips = {}
    for level in ("coarse", "default", "fine"):
        mesh = build_mesh(SEED, LEVELS[level])
        r = tooth_results(mesh, SEED, solve_linear(mesh, SEED).u)
        tips[level] = np.concatenate([r.j_plus, r.j_minus])
    d_default = np.nanmax(np.abs(tips["default"] - tips["fine"]))
    d_coarse = np.nanmax(np.abs(tips["coarse"] - tips["fine"]))
    assert d_default < 5e-5  # mm
    assert d_coarse > d_default


def test_newton_reaches_tolerance_and_reports_history(coarse):
    sol = solve_nonlinear(coarse, SEED, steps=2, tol=1e-10)
    assert sol.history[-1].residual <= 1e-10
    loads = sorted({s.load for s in sol.history})
    assert loads == [0.5, 1.0]
    for load in loads:  # quadratic convergence: each step squares the residual (roughly)
        res = [s.residual for s in sol.history if s.load == load]
        assert res[-1] <= 1e-10 and all(b < a for a, b in zip(res, res[1:]))


def test_non_convergence_raises_with_history(coarse):
    with pytest.raises(ConvergenceError, match=r"relative residual") as info:
        solve_nonlinear(coarse, SEED, steps=1, max_iterations=1)
    assert len(info.value.history) >= 2 and info.value.history[-1].residual > 1e-10
    assert "iteration" in str(info.value)


def test_nonlinear_close_to_linear_and_converges_to_it_for_small_load(coarse):
    """Geometric nonlinearity scales as w0²: the difference falls 100x for w0/10."""
    diffs = []
    for scale in (1.0, 0.1):
        d = dataclasses.replace(SEED, deformation=SEED.deformation * scale)
        diffs.append(np.abs(solve_nonlinear(coarse, d).u - solve_linear(coarse, d).u).max())
    assert diffs[0] < 2e-3  # mm: small against w0 = 0.2 mm
    assert diffs[1] / diffs[0] == pytest.approx(0.01, rel=0.05)


def test_post_processing_of_undeformed_mesh_matches_rigid_analytic_teeth():
    """u = 0 against a design with negligible deformation: the same clearance function,
    so the FEM tip reproduces the analytic rigid-tooth value exactly, and the FEM min
    (quadratic edge interpolation, bisected window ends) converges to it with the mesh:
    its only error is the quadratic edges' approximation of the involute."""
    rigid = dataclasses.replace(SEED, deformation=1e-12)
    errors = []
    for level in ("coarse", "default"):
        mesh = build_mesh(SEED, LEVELS[level])
        r = tooth_results(mesh, SEED, np.zeros_like(mesh.nodes))
        tip = swgjax.backlash(rigid, mesh.phi, options=swgjax.Options("linear:tip"))
        mn = swgjax.backlash(rigid, mesh.phi, options=swgjax.Options("linear:min", flank_samples=64))
        np.testing.assert_allclose(r.j_plus, np.asarray(tip.j_plus), atol=1e-9)
        np.testing.assert_allclose(r.j_minus, np.asarray(tip.j_minus), atol=1e-9)
        errors.append(max(np.nanmax(np.abs(r.j_plus_min - np.asarray(mn.j_plus))),
                          np.nanmax(np.abs(r.j_minus_min - np.asarray(mn.j_minus)))))
        for q in (r.w, r.v, r.theta_v, r.mu):
            assert np.abs(q).max() < 1e-13
        np.testing.assert_allclose(r.rho, float(G.rm), atol=1e-12)
    assert errors[1] < 2e-6  # mm, default level
    assert errors[1] < errors[0] / 4  # quadratic edges: high-order convergence


def test_fem_fields_track_the_theory(coarse):
    """A physics sanity band: w to 0.1 µm and v to 1.5 µm of the closed forms (seed)."""
    r = tooth_results(coarse, SEED, solve_nonlinear(coarse, SEED).u)
    d = swgjax.displacement(SEED, r.phi)
    assert np.abs(r.w - np.asarray(d.w)).max() < 1e-4
    assert np.abs(r.v - np.asarray(d.v)).max() < 1.5e-3
    # symmetry: the half teeth on both symmetry lines have j+ = j− (mirror images)
    assert r.j_plus[0] == pytest.approx(r.j_minus[0], abs=1e-12)
