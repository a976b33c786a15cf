"""The load terms of optim (optim._load, docs/optim.md "Load terms"): the reduced contact
model of the base design moved by the analytic clearances, nominal and as-built.

One reduced model of the profile optimum (coarse mesh), built once; the tests on it are
slow (minutes: it compiles the reduced rating and its gradient).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import optim
import swgjax

PROFILE = "examples/profile_optimum.toml"
VARIABLES = {"circular_modification": {"count": 8, "bounds": [-0.01, 0.02], "start": "design"}}


def _config(weights, load=None, **more):
    values = {"variables": VARIABLES, "objective": {"weights": weights}, **more}
    if load is not None:
        values["load"] = load
    return optim.config_from_dict(values, swgjax.load_design(PROFILE))


@pytest.fixture(scope="module")
def study():
    return _config({"lost_motion": 1.0, "preload": 1.0, "stiffness": 1.0, "share": 1.0}, {"resolution": "coarse", "stress_limit": 420.0})


@pytest.fixture(scope="module")
def rate():
    """The reduced rating at a gap offset, compiled once (the independent side of the checks)."""
    return jax.jit(swgjax.reduced_rating)


@pytest.fixture(scope="module")
def terms():
    """The load terms of a design, compiled once."""
    return jax.jit(lambda design, objective: optim.objective_terms(design, objective), static_argnums=1)


@pytest.mark.parametrize(
    "values, message",
    [
        ({"objective": {"weights": {"lost_motion": 1.0}}}, "weight of lost_motion > 0 needs a [load] table"),
        ({"objective": {"weights": {"preload": 1.0}}, "load": {"resolution": "nowhere"}}, "[load]: resolution='nowhere' is invalid"),
        ({"load": {"stress_limits": 1.0}}, "stress_limits"),
        ({"load": {"rating": {"rated": -1.0}}}, "[load.rating]: rated=-1.0 is invalid"),
        ({"load": {"robust": {"samples": 1}}}, "[robust] samples"),
        ({"load": {}, "model": {"kind": "fem"}}, '[load] needs [model] kind = "analytic"'),
    ],
)
def test_bad_load_tables_fail_before_the_build(values, message):
    # every key is checked before the contact FE runs: each of these returns at once
    with pytest.raises(ValueError) as e:
        optim.config_from_dict({"variables": VARIABLES, **values}, swgjax.load_design(PROFILE))
    assert message in str(e.value)


@pytest.mark.slow  # the reduced contact model of the profile optimum, built once for the module
def test_base_design_gives_the_contact_fe_gaps(study, rate, terms):
    # at the base design the offsets vanish: the terms are the reduced model's own rating
    load = study.objective.load
    red = jax.tree_util.tree_map(jnp.asarray, load.reduced)
    terms = terms(study.space.base, study.objective)
    own = rate(red, swgjax.reduced_gaps(red))
    assert terms["lost_motion"] == pytest.approx(float(own.lost_motion) * swgjax.ARCMIN, rel=1e-10)
    assert terms["stiffness"] == pytest.approx(-float(np.mean(own.stiffness[:, 0])) / 1000, rel=1e-10)
    assert terms["share"] == pytest.approx(100 * float(np.mean(own.share[:, 3])), rel=1e-10)
    # a clear design: the preload margin is the limit less the ring's own stress on its rollers
    assert float(optim.margin(own, load)) == pytest.approx(420.0 - float(own.stress), rel=1e-12)
    assert float(own.stress) == pytest.approx(348.65, abs=0.01)  # the contact FE's on the rollers (docs/contact.md §7)


@pytest.mark.slow  # the reduced contact model of the profile optimum, built once for the module
def test_uniform_cs_offset_moves_every_gap_by_its_conversion(study, rate, terms):
    # a uniform CS offset a moves every analytic clearance by exactly a (docs/profiles.md §1),
    # so the study's gaps are the contact FE's less n_θ·a, an independent path
    load, space = study.objective.load, study.space
    red = jax.tree_util.tree_map(jnp.asarray, load.reduced)
    a = 0.0025  # mm: closes the 2.5 µm play to a touch
    moved = terms(space.design(space.values(space.base) - a), study.objective)
    direct = rate(red, -red.conversion * a)
    assert float(direct.residual) < 1e-12
    assert float(moved["lost_motion"]) == pytest.approx(float(direct.lost_motion) * swgjax.ARCMIN, rel=1e-9)
    # the lost motion falls with the play, from 2.17 to 0.95 arcmin
    assert 0.9 < float(moved["lost_motion"]) < 1.0


@pytest.mark.slow  # the reduced contact model of the profile optimum, built once for the module
def test_lost_motion_gradient_matches_finite_differences(study):
    space, objective = study.space, study.objective
    weights = {"lost_motion": 1.0}
    one = dataclasses.replace(objective, weights=tuple(weights.items()))
    f = jax.jit(lambda x: optim.objective_value(space.design(x), one))
    x = jnp.asarray(space.values(space.base) - 0.0015)  # the play half closed: every solve smooth
    direction = jnp.asarray(np.linspace(1.0, -0.5, space.size)) * 1e-3
    h = 1e-5
    fd = (f(x + h * direction) - f(x - h * direction)) / (2 * h)
    reverse = jax.jit(jax.grad(lambda x: optim.objective_value(space.design(x), one)))(x) @ direction
    forward = jax.jvp(f, (x,), (direction,))[1]
    assert abs(float(fd)) > 1e-3  # a real slope
    assert float(reverse) == pytest.approx(float(fd), rel=1e-4)
    assert float(forward) == pytest.approx(float(reverse), rel=1e-9)


@pytest.mark.slow  # the reduced contact model of the profile optimum, built once for the module
def test_as_built_pitch_offsets_equal_the_exact_tooth_offsets(study):
    # the first-order as-built offsets of pitch errors equal the exact tooth_backlash with
    # those root offsets (a second code path), to the second order of the 2 µm errors
    base = study.objective.load
    robust = optim.Robust(tolerances=swgjax.Tolerances(pitch_flex=0.002), samples=4)
    load = dataclasses.replace(base, robust=robust)
    design = study.space.base
    offsets = optim._load.as_built_offsets(design, load)
    red = jax.tree_util.tree_map(jnp.asarray, load.reduced)
    errors = optim.crn_errors(design, robust)
    k = optim._load._teeth_indices(load, design)
    nominal = swgjax.reduced_gaps(red, design, load.model)
    for s in range(robust.samples):
        exact = swgjax.reduced_gaps(red, design, load.model, root_offset=errors.root[s][k]) - nominal
        assert float(jnp.max(jnp.abs(exact))) > 5e-4  # µm-sized
        np.testing.assert_allclose(np.asarray(offsets[s]), np.asarray(exact), atol=2e-5)  # mm


@pytest.mark.slow  # the reduced contact model of the profile optimum, built once for the module
def test_the_study_report_and_its_as_built_check(study):
    # what swgjax optimize prints for a load study: the nominal report and the fresh as-built gears
    from optim._cli import format_load, format_load_check

    load = dataclasses.replace(study.objective.load, robust=optim.Robust(samples=4), check_samples=3)
    line = format_load("before", study.space.base, load)
    assert "lost motion 2.172 arcmin" in line and "limit 420" in line and ": within the limits" in line
    check = optim.load_check(study.space.base, load)
    assert check["samples"] == 3 and 0 <= check["within"] <= 3
    # a gear with a flank just touching can stop short (measured 8e-4 mm here): reported, not hidden
    assert np.isfinite(check["residual"]) and check["residual"] >= 0
    # 2 µm of scatter moves the play of the 2.5 µm-clear gear by about a micrometre: arcmin, not zero
    assert 0.5 < check["lost_motion_median"] < 4.0
    text = format_load_check("after", check, 0.01)
    assert "3 fresh gears" in text and f"largest residual {check['residual']:.1e} mm" in text
