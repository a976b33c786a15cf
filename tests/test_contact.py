"""The contact FE under load (docs/contact.md): its invariants and definitions.

One coarse load curve of the profile optimum (clear everywhere at assembly) and one
preloaded assembly (examples/gear.toml interferes by about 25 µm), each computed once.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import swgjax
from swgjax.contact._curve import assemble
from swgjax.contact._measure import measure
from swgjax.contact._problem import problem
from swgjax.fem._element import von_mises

ARCMIN = 180 * 60 / math.pi
COARSE = swgjax.Contact(resolution="coarse")


@pytest.fixture(scope="module")
def curve():
    return swgjax.load_curve(swgjax.load_design("examples/profile_optimum.toml"), COARSE)


@pytest.fixture(scope="module")
def preloaded():
    prob = problem(swgjax.load_design("examples/gear.toml"), COARSE)
    prob, free, eq = assemble(prob)
    return prob, free, eq, measure(prob, eq)


def test_no_torque_before_first_contact(curve):
    for br in curve.branches:
        before = [s for s in br.states if abs(s.psi) < br.first_contact * (1 - 1e-9)]
        assert before, "the unloaded states are recorded"
        for s in before:
            # only the rollers' moment (their reactions act along the undeformed radius)
            assert abs(s.torque) <= 1e-6 * curve.rating.rated and len(s.engaged) == 0
        after = [s for s in br.states if abs(s.psi) > br.first_contact * (1 + 1e-6)]
        assert all(br.direction * s.torque > 0 for s in after)
        assert np.all(np.diff([br.direction * s.torque for s in after]) > 0)  # T rises with ψ


def test_mirror_symmetry(curve):
    # the design and its ring are mirror-symmetric: both ways give the same curve
    assert curve.first_contact[0] * ARCMIN == pytest.approx(curve.first_contact[1] * ARCMIN, abs=1e-3)
    for t in (curve.rating.knee_1, curve.rating.rated):
        assert curve.twist[(1, t)] == pytest.approx(-curve.twist[(-1, t)], rel=1e-3)


def test_torque_balance_and_penetration(curve):
    for br in curve.branches:
        for s in br.states:
            # the hub's torque balances the moments of the contact forces and the rollers
            assert s.torque == pytest.approx(s.contact_torque + s.roller_torque, abs=1e-7 * curve.rating.rated)  # to the Newton tolerance
            assert abs(s.roller_torque) <= 0.01 * abs(s.torque) + 1e-6 * curve.rating.rated
            assert s.penetration <= 1e-7  # mm: ≤ 1e-4 µm
            assert s.residual <= COARSE.tol
        assert br.direction * br.states[-1].torque >= curve.rating.rated


def test_catalogue_definitions(curve):
    r = curve.rating
    for k, d in zip(curve.stiffness, (1, -1)):
        psi = [abs(curve.twist[(d, t)]) for t in (r.knee_1, r.knee_2, r.rated)]
        assert k[0] == pytest.approx(r.knee_1 / psi[0]) and k[2] == pytest.approx((r.rated - r.knee_2) / (psi[2] - psi[1]))
        assert 0 < k[0] < k[1] < k[2]  # the curve stiffens as teeth come in
    # lost motion: the play plus the elastic twist at ±T_LM
    assert curve.lost_motion > curve.backlash > 0


def test_first_contact_is_the_first_closing(curve):
    # at ψ_s the closest flank point touches and the torque is still (nearly) zero
    for br in curve.branches:
        touching = [s for s in br.states if abs(abs(s.psi) - br.first_contact) < 1e-12]
        assert len(touching) == 1 and abs(touching[0].torque) <= 1e-6 * curve.rating.rated


def test_preload_is_torque_free_and_closed(preloaded):
    prob, free, eq, state = preloaded
    assert -free.points.c[free.points.candidate].min() > 0.02  # the ring alone interferes by > 20 µm
    # torque-free by symmetry, to the coarse mesh's slight asymmetry
    assert len(state.engaged) > 0 and abs(state.torque) <= 1e-4 * np.sum(np.abs(state.tooth_torque))
    assert state.penetration <= 1e-7
    force = state.tooth_force[state.engaged]
    np.testing.assert_allclose(force, force[::-1], atol=1e-3 * force.max())  # mirror-symmetric preload (coarse mesh)


def test_cup_recovers_the_fe_assembly(preloaded):
    # without the CS the ring is the FE model's: its support scale equals the FE's
    prob, free, _, _ = preloaded
    fe = swgjax.fem.solve_nonlinear(prob.mesh, prob.design, support="rollers")
    assert free.s == pytest.approx(fe.scale, rel=1e-8)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: swgjax.Rating(knee_1=3.0, knee_2=2.0), "knee_1=3.0"),
        (lambda: swgjax.Rating(rated=-1.0), "rated=-1.0"),
        (lambda: swgjax.Contact(cup_wall=0.0), "cup_wall=0.0"),
        (lambda: swgjax.Contact(resolution="medium"), "resolution='medium'"),
        (lambda: swgjax.load_curve(swgjax.seed_design(), rating=3.0), "rating=3.0"),
        (lambda: swgjax.reduced_contact(swgjax.seed_design(), cutoff=-1.0), "cutoff=-1.0"),
    ],
)
def test_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()


# --- the reduced model (docs/contact.md §7) against the contact FE of the same design ---


@pytest.fixture(scope="module")
def reduced():
    return swgjax.reduced_contact(swgjax.load_design("examples/profile_optimum.toml"), COARSE)


@pytest.fixture(scope="module")
def reduced_rating(reduced):
    return jax.jit(swgjax.reduced_rating)(reduced, jnp.zeros_like(reduced.xi))


def test_reduced_compliance_is_symmetric_and_positive(reduced):
    C = np.asarray(reduced.compliance)
    assert np.allclose(C, C.T, atol=1e-9 * np.abs(C).max())  # built symmetric: the raw condensation is checked in the build
    assert np.linalg.eigvalsh(C).min() > -1e-12 * np.abs(C).max()


def test_reduced_reproduces_the_contact_fe(curve, reduced, reduced_rating):
    r = reduced_rating
    assert float(r.residual) < 1e-12  # mm: every complementarity solve converged
    np.testing.assert_allclose(np.asarray(r.first_contact) * ARCMIN, np.asarray(curve.first_contact) * ARCMIN, atol=1e-3)
    assert float(r.lost_motion) * ARCMIN == pytest.approx(curve.lost_motion * ARCMIN, abs=0.02)
    for d, row in zip((1, -1), np.asarray(r.twist)):
        for t, psi in zip((curve.rating.lost_motion_torque, curve.rating.knee_1, curve.rating.knee_2), row[:3]):
            assert psi * ARCMIN == pytest.approx(curve.twist[(d, t)] * ARCMIN, abs=0.01)
    # the torque at the FE's own twists up to 0.45 T_R: at the catalogue torques and at
    # the branches' states (beyond, the reduced model is stiffer: docs/contact.md §7)
    state = jax.jit(swgjax.reduced_state)
    zero = jnp.zeros_like(reduced.xi)
    rating = curve.rating
    pairs = [(curve.twist[(d, t)], d * t) for d in (1, -1) for t in (rating.lost_motion_torque, rating.knee_1, rating.knee_2)]
    pairs += [(s.psi, s.torque) for br in curve.branches for s in br.states if 0.05 * rating.rated <= abs(s.torque) <= 0.45 * rating.rated]
    for psi, torque in pairs:
        assert float(state(reduced, zero, psi).torque) == pytest.approx(torque, rel=0.02)


def test_reduced_assembly_stress_and_preload(curve, reduced_rating, preloaded):
    # clear at assembly: the inner surface's stress and the roller loads are the FE's on its rollers
    assembly = curve.preload.state
    assert float(reduced_rating.stress) == pytest.approx(assembly.inner_max, rel=1e-7)  # the assembly converged to 1e-9: measured 4e-9
    np.testing.assert_allclose(np.asarray(reduced_rating.roller_load), assembly.roller_load, rtol=1e-6)
    assert float(reduced_rating.preload) < 1e-9
    # examples/gear.toml interferes by 25 µm: the linear response of the ring (the reduced
    # model) against the FE's nonlinear assembly, measured +7 % in force, −4 % in stress
    prob, _, _, state = preloaded
    red = swgjax.reduced_contact(prob.design, COARSE)
    r = jax.jit(swgjax.reduced_state)(red, jnp.zeros_like(red.xi), 0.0)
    assert float(r.residual) < 1e-12
    force = 2 * float(red.width) * float(jnp.sum(r.lam))
    assert force == pytest.approx(2 * state.tooth_force.sum(), rel=0.1)
    stress = float(jnp.max(von_mises(red.stress + red.stress_load @ r.lam)))
    assert stress == pytest.approx(state.inner_max, rel=0.06)
    assert stress > float(reduced_rating.stress) + 200  # MPa: the preload's own bending


def test_reduced_lost_motion_gradient(reduced):
    # implicit derivatives of ψ(+T_LM) − ψ(−T_LM) in the gap offsets, against central differences
    t = swgjax.Rating().lost_motion_torque

    @jax.jit
    def lost_motion(o):
        up = swgjax.reduced_state(reduced, o, t, torque=True, start=0.65 / ARCMIN)
        down = swgjax.reduced_state(reduced, o, -t, torque=True, start=-0.65 / ARCMIN)
        return up.psi - down.psi

    o = jnp.zeros_like(reduced.xi)
    direction = jnp.asarray(np.random.default_rng(0).normal(size=o.shape)) * 1e-3  # mm
    # the lost motion has a kink where a point starts to touch; one is 1 nm open here, so
    # the differences must stay below that (h·|direction| ≈ 1e-8 mm; at 1e-6 mm they are 6 % off)
    h = 1e-5
    fd = (lost_motion(o + h * direction) - lost_motion(o - h * direction)) / (2 * h)
    forward = jax.jvp(lost_motion, (o,), (direction,))[1]
    reverse = jnp.vdot(jax.grad(lost_motion)(o), direction)
    assert np.isfinite(float(forward)) and abs(float(fd)) > 1e-6
    assert float(forward) == pytest.approx(float(fd), rel=1e-4)
    assert float(reverse) == pytest.approx(float(forward), rel=1e-10)


def test_reduced_vmap_equals_single(reduced):
    o = jnp.stack([jnp.zeros_like(reduced.xi), jnp.full_like(reduced.xi, 2e-3)])
    state = jax.jit(lambda o: swgjax.reduced_state(reduced, o, 1.2 / ARCMIN))
    batched = jax.vmap(state)(o)
    for k in range(2):
        assert float(batched.torque[k]) == pytest.approx(float(state(o[k]).torque), rel=1e-12)
    assert float(batched.torque[1]) < float(batched.torque[0])  # 2 µm more clearance: less torque at the same twist


def test_reduced_gaps_from_a_clearance_model(reduced):
    # the analytic model moves each flank by its clearance against the FE's; a grad flows to the design
    design = swgjax.load_design("examples/profile_optimum.toml")
    o = swgjax.reduced_gaps(reduced, design, swgjax.Analytic())
    assert o.shape == reduced.xi.shape and np.all(np.isfinite(np.asarray(o)))
    assert np.max(np.abs(np.asarray(o))) < 0.02  # mm: the models agree on the clearances to tens of µm
    g = jax.grad(lambda d: jnp.sum(swgjax.reduced_gaps(reduced, d, swgjax.Analytic())))(design)
    assert np.isfinite(float(g.module)) and float(g.module) != 0.0
