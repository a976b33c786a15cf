"""The quarter-ring mesh: node lines, profile nodes, Jacobians, bad input, .inp export."""

import dataclasses
import math
import re

import numpy as np
import pytest

import swgjax
from swgjax._profiles import fs_flank_point, fs_half_angle
from swgjax.fem import LEVELS, Resolution, build_mesh, check_jacobians, inp_text
from swgjax.fem._mesh import node_coordinates

SEED = swgjax.seed_design()
G = swgjax.geometry(SEED, np)


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(SEED, LEVELS["default"])


def test_counts_and_connectivity(mesh):
    res = mesh.resolution
    n_teeth = SEED.z_flex // 4
    per_pitch = 2 * res.tooth + res.space
    assert len(mesh.phi) == n_teeth + 1
    assert np.sum(mesh.tooth_of < 0) == n_teeth * per_pitch * res.rim
    assert np.sum(mesh.tooth_of >= 0) == n_teeth * 2 * res.tooth * res.height  # half-tooth blocks
    assert set(np.unique(mesh.elements)) == set(range(len(mesh.nodes)))  # no orphan nodes
    # conforming: every element edge (corner pair) is shared by at most two elements
    edges = {}
    for e in mesh.elements:
        for a, b, m in ((0, 1, 4), (1, 2, 5), (2, 3, 6), (3, 0, 7)):
            key = (min(e[a], e[b]), max(e[a], e[b]))
            edges.setdefault(key, set()).add(e[m])
    assert all(len(mids) == 1 for mids in edges.values())  # shared edges share the midside node


def test_node_lines_on_neutral_radius_and_tooth_axes(mesh):
    r = np.hypot(*mesh.nodes[mesh.neutral].T)
    np.testing.assert_allclose(r, float(G.rm), atol=1e-12)
    axis_nodes = mesh.nodes[mesh.neutral[mesh.axis]]
    np.testing.assert_allclose(np.arctan2(axis_nodes[:, 0], axis_nodes[:, 1]), mesh.phi, atol=1e-14)
    # every tooth axis is a node line from r_in to r_a1
    for k, p in enumerate(mesh.phi):
        on_axis = np.abs(mesh.nodes[:, 0] * math.cos(p) - mesh.nodes[:, 1] * math.sin(p)) < 1e-10
        radii = np.sort(np.hypot(*mesh.nodes[on_axis].T))
        assert radii[0] == pytest.approx(float(G.rin)) and radii[-1] == pytest.approx(float(G.ra1))
        assert len(radii) == 2 * (mesh.resolution.rim + mesh.resolution.height) + 1


def test_tip_corners_and_flank_nodes_lie_on_the_profile(mesh):
    alpha = SEED.pressure_angle
    d_tip = float(fs_half_angle(SEED, G, G.ra1, xp=np))
    for k, p in enumerate(mesh.phi):
        for col, side in ((0, -1), (1, 1)):
            if mesh.tip[k, col] < 0:
                continue
            x, y = mesh.nodes[mesh.tip[k, col]]
            assert math.hypot(x, y) == pytest.approx(float(G.ra1), abs=1e-12)
            assert math.atan2(x, y) == pytest.approx(p + side * d_tip, abs=1e-13)
            pts = mesh.nodes[mesh.flank[k, col].ravel()]
            r = np.hypot(*pts.T)
            xl, yl = fs_flank_point(SEED, G, r, side, xp=np)  # tooth frame → S_w rotation by φ
            xs = xl * math.cos(p) + yl * math.sin(p)
            ys = -xl * math.sin(p) + yl * math.cos(p)
            np.testing.assert_allclose(pts, np.stack([xs, ys], -1), atol=1e-12)
    # half teeth: tooth 0 has only the + side, the last tooth only the − side
    assert mesh.tip[0, 0] == -1 and mesh.tip[-1, 1] == -1 and np.all(mesh.tip[1:-1] >= 0)


def test_symmetry_sets_and_inner_surface(mesh):
    assert np.all(np.abs(mesh.nodes[mesh.sym_x, 0]) < 1e-12)
    assert np.all(np.abs(mesh.nodes[mesh.sym_y, 1]) < 1e-12)
    np.testing.assert_allclose(np.hypot(*mesh.nodes[mesh.inner].T), float(G.rin), atol=1e-12)
    assert np.all(np.diff(np.arctan2(*mesh.nodes[mesh.inner].T)) > 0)


@pytest.mark.parametrize("level", list(LEVELS))
def test_all_jacobians_positive(level):
    m = build_mesh(SEED, LEVELS[level])
    assert np.all(check_jacobians(m.nodes, m.elements) > 0)


def test_negative_jacobian_names_element_and_location(mesh):
    elements = mesh.elements.copy()
    e = 123
    elements[e] = elements[e][[1, 0, 3, 2, 4, 7, 6, 5]]  # mirrored node order: det J < 0
    with pytest.raises(ValueError, match=r"element 123 \(rim\) has a non-positive Jacobian .* located at x = .* Theta = "):
        check_jacobians(mesh.nodes, elements, mesh.tooth_of)


def test_bad_input_raises_clear_errors():
    with pytest.raises(ValueError, match=r"z_flex=142 .* multiple of 4"):
        build_mesh(dataclasses.replace(SEED, z_flex=142, z_circular=144))
    with pytest.raises(ValueError, match=r"resolution.rim=3 .* even"):
        build_mesh(SEED, Resolution(rim=3))
    with pytest.raises(ValueError, match=r"resolution.tooth=0 .* >= 1"):
        build_mesh(SEED, Resolution(tooth=0))


def test_inp_export_structure(mesh):
    text = inp_text(mesh, SEED, nlgeom=True)
    assert "*ELEMENT, TYPE=CPS8, ELSET=EALL" in text and "*STEP, NLGEOM" in text
    assert "*TRANSFORM, NSET=INNER, TYPE=C" in text
    blocks = re.split(r"\n\*", text)
    node_block = next(b for b in blocks if b.startswith("NODE, NSET=NALL")).splitlines()[1:]
    elem_block = next(b for b in blocks if b.startswith("ELEMENT")).splitlines()[1:]
    assert len(node_block) == len(mesh.nodes)
    assert len(elem_block) == len(mesh.elements) and all(len(l.split(",")) == 9 for l in elem_block)
    bnd = next(b for b in blocks if b.startswith("BOUNDARY")).splitlines()[1:]
    # radial w on every inner node, the tangential dof on the two inner corners, two symmetry sets
    assert len(bnd) == len(mesh.inner) + 2 + 2
    w = swgjax.displacement(SEED, 0.0).w
    first = bnd[0].split(",")
    assert int(first[0]) - 1 == mesh.inner[0] and float(first[3]) == pytest.approx(float(w))
    inner_set = next(b for b in blocks if b.startswith("NSET, NSET=INNER")).splitlines()[1:]
    assert sum(len(l.split(",")) for l in inner_set) == len(mesh.inner)


def test_mesh_is_identical_to_the_one_before_build_mesh_was_split(mesh):
    """tests/data/mesh_before_split.npz: every array of the seed's meshes (default level;
    coarse plain ring) as built by the monolithic build_mesh, before it was split up."""
    from pathlib import Path

    ref = np.load(Path(__file__).parent / "data" / "mesh_before_split.npz")
    for prefix, m in (("teeth", mesh), ("ring", build_mesh(SEED, LEVELS["coarse"], teeth=False))):
        for field in m._fields:
            value = getattr(m, field)
            if field == "recipe":  # added after the split: the nodes as a function of the design
                np.testing.assert_allclose(node_coordinates(SEED, value, np), m.nodes, rtol=0, atol=1e-12)
            elif field == "tie":  # added with the half ring: the quarter has no tied faces
                assert value.shape == (0, 2)
            elif isinstance(value, np.ndarray):
                before = ref[f"{prefix}_{field}"]
                assert value.dtype == before.dtype, (prefix, field)
                np.testing.assert_array_equal(value, before, err_msg=f"{prefix} {field}")


def test_flank_nodes_lie_on_the_modified_profile():
    """With a flank modification the flank nodes sit on δ_1 − Δ_1/r, computed here by the
    independent reference (scipy's B-spline), and the mesh stays valid."""
    from designs import DESIGNS
    from reference.numpy_backlash import delta1

    params = dict(DESIGNS["seed"], flex_modification=[0.004, -0.003, 0.002, 0.0, 0.003, -0.002])
    design = swgjax.Design(**params)
    mesh = build_mesh(design, LEVELS["coarse"])
    for k, p in enumerate(mesh.phi[1:-1], start=1):
        for col, side in ((0, -1), (1, 1)):
            pts = mesh.nodes[mesh.flank[k, col].ravel()]
            r = np.hypot(*pts.T)
            np.testing.assert_allclose(np.arctan2(*pts.T), p + side * delta1(r, params), rtol=0, atol=1e-13)
    moved = np.abs(mesh.nodes - build_mesh(SEED, LEVELS["coarse"]).nodes).max()
    assert 1e-3 < moved < 5e-3  # the modification (≤ 4 µm) moved the flank nodes
