"""The FE model at any WG angle (``swgjax.backlash(..., model=swgjax.FE(...), offset=δ)``, teeth at 2πk/z_f + δ).

Expected values come from independent sources: the quarter model (δ = 0 and δ = π/z_f,
where the half ring must reproduce it), the mirror symmetry of the gear, the smoothness
of the results in δ across δ = 0 ≡ 2π/z_f, the analytic model's own FE-vs-analytic
difference at δ = 0, exact quadrature of polynomials, and finite differences of the FE.

Equality tolerance: the half ring and the quarter solve the same discrete equations (the
half ring's solution is the quarter's continued by its mirror images), so they differ by
the solver's round-off only; both converge to ‖F_free‖/F_scale ≈ 3e-12, and the bound
EQUAL = 1e-10·w0 (2e-11 mm, or rad for angles) is the Newton tolerance on the scale of the
displacements (measured differences: ≤ 1e-14).

A tooth space halved by a model face needs a node column at its centre, so it has
⌈space/2⌉ elements in its half; ``coarse`` has space = 1, so the exact comparisons use
EVEN, the coarse mesh with space = 2 (``default`` has space = 2 itself).
"""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import swgjax
from swgjax import fem
from swgjax.fem._adjoint import host_newton_state
from swgjax.fem._backlash import _backlash_at, topology
from swgjax.fem._mesh import node_coordinates
from swgjax._geometry import geometry as fem_geometry
from swgjax.fem._system import gauge_weights, inner_angles, rotation_weights, to_global
from test_no_lapack import lapack_calls

SEED = swgjax.seed_design()
PITCH = 2 * math.pi / SEED.z_flex
EVEN = fem.Resolution(rim=2, height=2, tooth=1, space=2)
EQUAL = 1e-10 * SEED.deformation * SEED.module
FIELDS = ("j_plus", "j_minus", "overlap_plus", "overlap_minus", "w", "v", "theta_v", "phi1", "mu", "rho")
MIRRORED = {"j_plus": "j_minus", "j_minus": "j_plus", "overlap_plus": "overlap_minus", "overlap_minus": "overlap_plus"}
ODD = ("v", "theta_v", "phi1", "mu")  # change sign under Θ → −Θ


def options(resolution="coarse", **kw):
    return swgjax.FE(resolution=resolution, masked=False, **kw)


def support_scale(o, offset, half_ring) -> float:
    """The support scale s of the converged solve of the layout (the FE's own u·e_r at
    (r_m, Θ = 0) equals w0)."""
    support = fem.default_support(SEED) if o.support is None else o.support
    _, system, _ = topology(SEED.z_flex, SEED.z_circular, SEED.wave_generator, o.mesh_resolution, support, offset, half_ring)
    _, info = host_newton_state(SEED, system, o.material, o.nonlinear, o.load_steps if o.nonlinear else 1, o.tol, o.max_iterations)
    return float(info[2])


def mirrored(b, i, field):
    """The value of ``field`` at tooth i of ``b`` seen in the mirror Θ → −Θ."""
    return (-1.0 if field in ODD else 1.0) * float(getattr(b, MIRRORED.get(field, field))[i])


@pytest.mark.parametrize("nonlinear", [True, False], ids=["nonlinear", "linear"])
@pytest.mark.parametrize("support", ["rollers", "surface"])
@pytest.mark.parametrize("offset", [0.0, PITCH / 2], ids=["teeth_on_axes", "spaces_on_axes"])
def test_half_ring_equals_the_quarter_model(offset, support, nonlinear):
    o = options(EVEN, support=support, nonlinear=nonlinear)
    quarter, half = _backlash_at(SEED, o, offset, False), _backlash_at(SEED, o, offset, True)
    q_phi = np.asarray(quarter.phi)
    assert len(half.phi) == SEED.z_flex // 2 and len(q_phi) == SEED.z_flex // 4 + (offset == 0)
    matched = 0
    for i, p in enumerate(np.asarray(half.phi)):  # Θ ≥ 0: the same tooth; Θ < 0: the mirror of −Θ
        k = np.flatnonzero(np.abs(q_phi - abs(p)) < 1e-12)
        if not len(k):
            continue
        matched += 1
        for f in FIELDS:
            expected = float(getattr(quarter, f)[k[0]]) if p >= 0 else mirrored(quarter, k[0], f)
            assert abs(float(getattr(half, f)[i]) - expected) <= EQUAL, (p, f)
    assert matched == SEED.z_flex // 2  # every half-ring tooth: its quarter tooth or the mirror of one
    assert abs(support_scale(o, offset, True) - support_scale(o, offset, False)) <= 1e-12
    assert np.all(np.asarray(half.residual) <= o.tol) and np.all(np.asarray(quarter.residual) <= o.tol)


@pytest.mark.parametrize("offset", [0.3 * PITCH, 0.1 * PITCH])
def test_offset_and_its_mirror_are_mirror_images(offset):
    o = options()
    a, b = swgjax.backlash(SEED, model=o, offset=offset), swgjax.backlash(SEED, model=o, offset=PITCH - offset)
    n = len(a.phi)
    np.testing.assert_allclose(np.asarray(b.phi)[::-1], -np.asarray(a.phi), atol=1e-14)
    for f in FIELDS:
        expected = np.array([mirrored(a, n - 1 - i, f) for i in range(n)])
        np.testing.assert_allclose(np.asarray(getattr(b, f)), expected, atol=EQUAL, rtol=0, err_msg=f)
    assert abs(support_scale(o, offset, False) - support_scale(o, PITCH - offset, False)) <= 1e-12


def _straddling(o, *offsets):
    """(δ = 0, then each offset): quarter-angle rows of the half-ring results at δ ∈ (0, ε]
    (teeth Θ ≈ 0 … π/2 − p) and of those at δ = p − ε (the same teeth, one pitch on)."""
    zero = _backlash_at(SEED, o, 0.0, False)
    quarter = SEED.z_flex // 4
    out = []
    for offset in offsets:
        b = _backlash_at(SEED, o, offset, False)
        rows = np.arange(quarter, 2 * quarter) - (offset > PITCH / 2)
        shift = offset - PITCH if offset > PITCH / 2 else offset
        np.testing.assert_allclose(np.asarray(b.phi)[rows], np.asarray(zero.phi)[:-1] + shift, atol=1e-13)
        out.append({f: np.asarray(getattr(b, f))[rows] for f in SMOOTH})
    engaged = np.asarray(zero.engaged)[:-1]
    assert engaged.sum() > 20
    return {f: np.asarray(getattr(zero, f))[:-1][engaged] for f in SMOOTH}, [{f: r[f][engaged] for f in SMOOTH} for r in out]


SMOOTH = ("j_plus", "j_minus", "w", "v", "theta_v", "rho")


def test_results_are_smooth_in_the_offset_across_a_whole_pitch_surface_support():
    """δ = ε and δ = 2π/z_f − ε (≡ −ε, its teeth one pitch on) straddle δ = 0: the second
    difference j(ε) − 2 j(0) + j(−ε) is O(ε²) while the first is O(ε)."""
    eps = 1e-4 * PITCH
    zero, (plus, minus) = _straddling(options(EVEN, support="surface"), eps, PITCH - eps)
    for f in SMOOTH:
        first = np.abs(plus[f] - minus[f]).max() / 2
        second = np.abs(plus[f] - 2 * zero[f] + minus[f]).max()
        assert first > 1e-9 and second <= 1e-4 * first, (f, second, first)


def test_results_are_continuous_to_first_order_across_a_whole_pitch_rollers_support():
    """δ → 2π/z_f from below, shifted by one pitch, tends to δ = 0 linearly: j(−ε) − j(0)
    scales with ε (no jump). Not C¹: the rollers' scale gauge reads the C⁰ FE field
    u_y(r_m, Θ = 0), whose slope jumps at the node it crosses at δ = 0."""
    eps = 1e-4 * PITCH
    zero, (big, small) = _straddling(options(EVEN), PITCH - eps, PITCH - eps / 10)
    for f in SMOOTH:
        d_big, d_small = big[f] - zero[f], small[f] - zero[f]
        assert np.abs(d_big).max() > 1e-9, f
        np.testing.assert_allclose(10 * d_small, d_big, rtol=0, atol=1e-3 * np.abs(d_big).max(), err_msg=f)


def test_against_the_analytic_model_the_differences_are_those_of_the_quarter():
    """At δ = π/(2 z_f) the FE and the analytic model (arclength:min at φ = Θ_k) differ as
    much as at δ = 0 (the half ring there, so the same teeth and flanks count)."""
    o = options()
    analytic = swgjax.Analytic("arclength:min")

    def compare(b):
        a = swgjax.backlash(SEED, np.asarray(b.phi), model=analytic)
        out = {}
        for side in ("plus", "minus"):
            fe, an = np.asarray(getattr(b, "engaged_" + side)), np.asarray(getattr(a, "engaged_" + side))
            both = fe & an
            dj = np.asarray(getattr(b, "j_" + side))[both] - np.asarray(getattr(a, "j_" + side))[both]
            out[side] = (int(np.sum(fe != an)), float(np.abs(dj).max()), int(both.sum()))
        return out

    reference = compare(_backlash_at(SEED, o, 0.0, True))
    shifted = compare(swgjax.backlash(SEED, model=o, offset=PITCH / 4))
    worst = max(r[1] for r in reference.values())
    for side in ("plus", "minus"):
        mismatch, max_dj, count = shifted[side]
        assert count >= reference[side][2] - 2  # the same engagement zone
        assert mismatch <= max(r[0] for r in reference.values()) + 1  # its edge moves by a fraction of a pitch
        assert max_dj <= 1.25 * worst, (side, max_dj, worst)


def test_the_rotation_gauge_and_the_pi_tie_hold_and_newton_converges():
    offset = 0.37 * PITCH
    o = options()
    b = swgjax.backlash(SEED, model=o, offset=offset)
    assert np.all(0 < np.asarray(b.residual)) and np.all(np.asarray(b.residual) <= o.tol)
    mesh, system, _ = topology(SEED.z_flex, SEED.z_circular, SEED.wave_generator, o.mesh_resolution, "rollers", offset, False)
    assert system.rotation and system.gauge_edge  # the half ring; no node at (r_m, Θ = 0)
    z, info = host_newton_state(SEED, system, o.material, True, o.load_steps, o.tol, o.max_iterations)
    X = node_coordinates(SEED, system.recipe, np)
    q = z[: system.n_dofs]
    u = np.asarray(to_global(jnp.asarray(q), jnp.asarray(X), system))
    theta = np.asarray(inner_angles(jnp.asarray(X), system))
    W = rotation_weights(theta, np)
    u_theta = np.sum(u[mesh.inner] * np.stack([np.cos(theta), -np.sin(theta)], -1), -1)
    assert abs(W @ u_theta) <= 1e-14 * np.abs(u).max()  # ∫ u·e_θ(r_in) dΘ = 0
    assert abs(W @ u_theta) < 1e-9 * np.abs(W) @ np.abs(u_theta)  # … not trivially
    np.testing.assert_allclose(u[mesh.tie[:, 1]], -u[mesh.tie[:, 0]], atol=1e-15)  # u(Θ_c + π) = −u(Θ_c)
    assert abs(z[system.n_dofs]) * o.material.E < 1e-9 * np.abs(z[:-2]).max() * o.material.E  # no torque: ν ≈ 0
    assert float(info[0]) == float(b.residual[0])


def test_the_scale_gauge_reads_the_point_theta_0_of_the_neutral_line_for_any_design():
    """Σ_a N_a(t*) X_a = (0, ≈ r_m) on the r_m edge that holds Θ = 0, also for designs whose
    root half-angle δ_1(r_f1) moves a node across Θ = 0: at δ = 0.37 p, Θ = 0 lies in
    tooth 0's half tooth 0.014 p from its root corner for the seed (δ_1(r_f1) = 0.384 p),
    in the space before it for h_a* = 0.7 (δ_1(r_f1) = 0.354 p)."""
    o = options()
    system = topology(SEED.z_flex, SEED.z_circular, SEED.wave_generator, o.mesh_resolution, "rollers", 0.37 * PITCH, False)[1]
    edges = set()
    for design in (SEED, dataclasses.replace(SEED, addendum=0.7), dataclasses.replace(SEED, pressure_angle=math.radians(25))):
        X = node_coordinates(design, system.recipe, np)
        weights = np.asarray(gauge_weights(jnp.asarray(X), system))
        point = weights @ X[(system.gauge - 1) // 2]
        assert abs(point[0]) < 1e-12 and abs(point[1] - fem_geometry(design).rm) < 1e-3 * PITCH * point[1]
        assert np.all(weights >= -0.125 - 1e-12) and abs(weights.sum() - 1) < 1e-14  # interpolation, t* ∈ [−1, 1]
        edges.add(tuple(np.flatnonzero(weights)))
    assert len(edges) == 2 and all(len(e) == 3 for e in edges)


def test_rotation_weights_integrate_quadratics_exactly():
    theta = np.sort(np.random.default_rng(0).uniform(-1.6, 1.6, 21))  # uneven edges
    theta[1::2] = (theta[0:-1:2] + theta[2::2]) / 2 + 0.01 * (theta[2::2] - theta[0:-1:2])
    W = rotation_weights(theta, np)
    np.testing.assert_allclose(W.sum(), theta[-1] - theta[0], rtol=1e-14)
    np.testing.assert_allclose(W @ theta, (theta[-1] ** 2 - theta[0] ** 2) / 2, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(rotation_weights(jnp.asarray(theta))), W, rtol=1e-14)


def test_phi_lists_the_modelled_teeth():
    o = options()
    for offset, expected in [
        (0.0, PITCH * np.arange(SEED.z_flex // 4 + 1)),
        (PITCH / 2, PITCH * np.arange(SEED.z_flex // 4) + PITCH / 2),
        (0.4 * PITCH, PITCH * np.arange(-(SEED.z_flex // 4), SEED.z_flex // 4) + 0.4 * PITCH),
    ]:
        mesh = topology(SEED.z_flex, SEED.z_circular, SEED.wave_generator, o.mesh_resolution, "rollers", offset, False)[0]
        np.testing.assert_allclose(mesh.phi, expected, atol=1e-15)
        assert np.all(np.diff(mesh.phi) > 0) and -math.pi / 2 <= mesh.phi[0] and mesh.phi[-1] <= math.pi / 2
    default, zero = swgjax.backlash(SEED, model=o), swgjax.backlash(SEED, model=o, offset=0.0)  # δ = 0 is the quarter
    assert all(np.array_equal(a, b) for a, b in zip(default, zero))


def test_gradient_of_a_half_ring_scalar_matches_central_differences_forward_and_reverse():
    offset = 0.3 * PITCH
    o = options()
    b0 = swgjax.backlash(SEED, model=o, offset=offset)
    plus, minus = np.asarray(b0.engaged_plus), np.asarray(b0.engaged_minus)

    def scalar(d):
        b = swgjax.backlash(d, model=o, offset=offset)
        return jnp.sum(b.j_plus[plus]) - jnp.sum(b.j_minus[minus]) + 10 * jnp.sum(b.v * b.w) / SEED.module

    fields = ("deformation", "roller_angle", "pressure_angle")
    fd = {}
    for f in fields:
        h = 1e-5 * getattr(SEED, f)
        up, down = (dataclasses.replace(SEED, **{f: getattr(SEED, f) + s * h}) for s in (1, -1))
        fd[f] = (float(scalar(up)) - float(scalar(down))) / (2 * h)
    value, grad = jax.value_and_grad(scalar)(SEED)  # traced: the Newton program
    assert abs(float(value) - float(scalar(SEED))) <= 1e-9 * abs(float(value))  # = the concrete solve
    assert all(np.all(np.isfinite(np.asarray(getattr(grad, n)))) for n in swgjax.REAL_FIELDS)
    for f in fields:
        assert abs(float(getattr(grad, f)) - fd[f]) <= 1e-5 * abs(fd[f]), (f, float(getattr(grad, f)), fd[f])
    weights = {"deformation": 1.0, "roller_angle": -0.3, "pressure_angle": 0.5}
    direction = swgjax.Design.unchecked(SEED, **{n: weights.get(n, 0.0) for n in swgjax.REAL_FIELDS})
    _, jvp = jax.jvp(scalar, (SEED,), (direction,))
    expected = sum(w * fd[f] for f, w in weights.items())
    assert abs(float(jvp) - expected) <= 1e-5 * sum(abs(w * fd[f]) for f, w in weights.items())


@pytest.mark.parametrize(
    "offset,shown",
    [(-0.01, "-0.01"), (PITCH, repr(PITCH)), (math.nan, "nan"), (math.inf, "inf"), ("0.1", "'0.1'"), (True, "True"), (None, "None")],
)
def test_bad_offsets_are_one_line_errors(offset, shown):
    with pytest.raises(ValueError) as e:
        swgjax.backlash(SEED, model=options(), offset=offset)
    message = str(e.value)
    assert "\n" not in message and message.startswith(f"offset={shown}") and "2*pi/z_flex" in message


def test_the_deck_export_refuses_the_half_ring():
    mesh = fem.build_mesh(SEED, fem.LEVELS["coarse"], layout=fem._mesh.layout(SEED.z_flex, 0.3 * PITCH))
    with pytest.raises(ValueError, match=r"^mesh is the half ring .*: allowed are the quarter meshes"):
        fem.inp_text(mesh, SEED)


def test_no_lapack_in_the_traced_half_ring_program():
    def scalar(d):
        return jnp.sum(swgjax.backlash(d, model=options(), offset=0.3 * PITCH).j_plus ** 2)

    lowered = jax.jit(jax.value_and_grad(scalar)).lower(SEED)
    assert "callback" in lowered.as_text()  # the traced Newton program (its SuperLU callbacks)
    assert lapack_calls(lowered) == []


@pytest.mark.slow
def test_half_ring_equals_the_quarter_model_on_the_default_mesh():
    o = options("default")
    quarter, half = _backlash_at(SEED, o, 0.0, False), _backlash_at(SEED, o, 0.0, True)
    rows = np.arange(SEED.z_flex // 4, SEED.z_flex // 2)
    for f in FIELDS:
        np.testing.assert_allclose(np.asarray(getattr(half, f))[rows], np.asarray(getattr(quarter, f))[:-1], atol=EQUAL, rtol=0, err_msg=f)


def test_every_model_computes_the_same_teeth_at_an_offset():
    """``swgjax.tooth_angles(design, δ)`` is the FE's tooth set at δ, and the analytic model
    computes those teeth by default at the same ``offset``."""
    for offset in (0.0, PITCH / 2, 0.3 * PITCH):
        fe = swgjax.backlash(SEED, model=options(), offset=offset)
        np.testing.assert_allclose(np.asarray(fe.phi), swgjax.tooth_angles(SEED, offset), rtol=0, atol=1e-15)  # the mesh's p·k: an ulp apart
        a = swgjax.backlash(SEED, offset=offset)
        np.testing.assert_array_equal(np.asarray(a.phi), swgjax.tooth_angles(SEED, offset))
        b = swgjax.backlash(SEED, swgjax.tooth_angles(SEED, offset))
        np.testing.assert_array_equal(np.asarray(a.j_plus), np.asarray(b.j_plus))
    assert len(swgjax.tooth_angles(SEED, 0.3 * PITCH)) == SEED.z_flex // 2
    with pytest.raises(ValueError, match="give the angles \\(phi\\) or the WG position \\(offset\\), not both"):
        swgjax.backlash(SEED, np.zeros(2), offset=0.1 * PITCH)
    with pytest.raises(ValueError, match="offset=-0.1 rad is invalid"):
        swgjax.backlash(SEED, offset=-0.1)
