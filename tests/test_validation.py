"""Every invalid input gets a clear error naming the parameter, its value and the range."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import swgjax

SEED = swgjax.seed_design()

INVALID = [
    (dict(z_circular=140), "z_circular=140"),
    (dict(z_circular=139), "z_circular=139"),
    (dict(z_circular=143), "z_circular=143"),
    (dict(module=0.0), "module=0"),
    (dict(module=-0.2), "module=-0.2"),
    (dict(addendum=0.0), "addendum=0"),
    (dict(rim_thickness=-0.1), "rim_thickness=-0.1"),
    (dict(rim_thickness=13.8), "rim_thickness=13.8"),  # rim inner radius <= 0
    (dict(deformation=0.0), "deformation=0"),
    (dict(deformation=-1.0), "deformation=-1"),
    (dict(deformation=63.0), "deformation=63"),  # neutral layer through the centre
    (dict(pressure_angle=0.0), "pressure_angle=0 deg"),
    (dict(pressure_angle=math.radians(45)), "pressure_angle=45 deg"),
    (dict(roller_angle=math.radians(44.0)), "roller_angle=44 deg"),
    (dict(roller_angle=-0.1), "roller_angle=-5.72958 deg"),
    (dict(addendum=3.0), "FS tip thickness"),  # pointed FS tooth
    (dict(clearance=1.0), "CS space width at its root"),  # CS space closes
    (dict(clearance=-0.1), "clearance=-0.1"),
    (dict(wave_generator="elliptic"), "wave_generator='elliptic'"),
]


@pytest.mark.parametrize("change,fragment", INVALID)
def test_invalid_design_is_rejected_with_a_clear_message(change, fragment):
    with pytest.raises(ValueError) as info:
        dataclasses.replace(SEED, **change)
    msg = str(info.value)
    assert fragment in msg
    assert "allowed" in msg


def test_beta_limit_is_where_c_equals_four_over_pi():
    b = swgjax.BETA_LIMIT
    assert math.sin(b) + (math.pi / 2 - b) * math.cos(b) == pytest.approx(4 / math.pi, abs=1e-14)
    assert math.degrees(b) == pytest.approx(43.89, abs=0.01)
    # near the limit C(β) − K → 0 and the field grows without bound at φ = π/2, so
    # the admissible w0* shrinks toward zero
    near = dataclasses.replace(SEED, roller_angle=b - 1e-6, deformation=1e-4)
    assert float(swgjax.displacement(near, math.pi / 2).w) / 2e-5 < -100
    with pytest.raises(ValueError, match="neutral layer self-intersects"):
        dataclasses.replace(near, deformation=1.0)


def test_batched_design_reports_the_failing_index():
    with pytest.raises(ValueError, match="design 2 of the batch: deformation=-1"):
        dataclasses.replace(SEED, deformation=np.array([1.0, 1.1, -1.0]))
    found = swgjax.violations(
        jax.tree_util.tree_map(lambda x: x, dataclasses.replace(SEED, deformation=np.array([1.0, 1.1, 1.2])))
    )
    assert found == []


def test_invalid_traced_design_raises_at_run_time_not_nan():
    f = jax.jit(lambda w: swgjax.backlash(dataclasses.replace(SEED, deformation=w)).j_plus)
    assert np.isfinite(np.asarray(f(1.0))[:31]).all()
    with pytest.raises(Exception, match="deformation=100 is invalid"):
        np.asarray(f(100.0))
    with pytest.raises(Exception, match="design 1 of the batch: roller_angle=57.2958 deg is invalid"):
        g = jax.vmap(lambda b: swgjax.backlash(dataclasses.replace(SEED, roller_angle=b)).j_plus)
        np.asarray(g(jnp.asarray([0.5, 1.0])))


def test_invalid_tree_mapped_design_is_caught_before_tracing():
    bad = jax.tree_util.tree_map(lambda x: -x, SEED)  # skips the constructor
    with pytest.raises(ValueError, match="module=-0.2 is invalid"):
        swgjax.backlash(bad)


@pytest.mark.parametrize(
    "kwargs,fragment",
    [
        (dict(method="arclength:middle"), "method='arclength:middle'"),
        (dict(method="foo"), "method='foo'"),
        (dict(flank_samples=1), "flank_samples=1"),
        (dict(tau=0.0), "tau=0.0"),
        (dict(tau="1e-4"), "tau='1e-4'"),
        (dict(newton_iterations=-1), "newton_iterations=-1"),
        (dict(implicit=1), "implicit=1"),
    ],
)
def test_bad_options(kwargs, fragment):
    with pytest.raises(ValueError) as info:
        swgjax.Analytic(**kwargs)
    assert fragment in str(info.value)


def test_bad_backlash_arguments():
    with pytest.raises(ValueError, match="phi contains non-finite"):
        swgjax.backlash(SEED, np.array([0.1, np.nan]))
    with pytest.raises(TypeError, match=r"model=swgjax.Analytic\(method=...\)"):
        swgjax.backlash(SEED, method="shen")  # the removed keyword names its replacement
    with pytest.raises(TypeError, match="'options': it is renamed model="):
        swgjax.backlash(SEED, options=swgjax.Analytic("shen"))
    with pytest.raises(TypeError, match="allowed is a swgjax.Analytic, a swgjax.FE or a swgjax.Corrected"):
        swgjax.backlash(SEED, model="shen")
    with pytest.raises(ValueError, match="phi is invalid for the FE model"):
        swgjax.backlash(SEED, np.zeros(3), swgjax.FE())
    with pytest.raises(AttributeError, match="swgjax.Options is renamed swgjax.Analytic"):
        swgjax.Options  # noqa: B018 (the old name is an error naming the new one)
    with pytest.raises(AttributeError, match="swgjax.fem.Options is renamed swgjax.FE"):
        swgjax.fem.Options  # noqa: B018


def test_options_are_hashable_and_reuse_the_compiled_program():
    a, b = swgjax.Analytic("shen", flank_samples=8), swgjax.Analytic("shen", flank_samples=8)
    assert a == b and hash(a) == hash(b) and (a.positioning, a.metric) == ("linear", "min")


@pytest.mark.slow
def test_non_engaged_teeth_are_nan_and_do_not_poison_gradients():
    r = swgjax.backlash(SEED)
    out = ~np.asarray(r.engaged)
    assert out.sum() == 5 and np.all(np.isnan(np.asarray(r.j_plus)[out]))

    def masked_total(w):
        res = swgjax.backlash(dataclasses.replace(SEED, deformation=w))
        return jnp.sum(jnp.where(res.engaged_plus, res.j_plus, 0.0))

    assert np.isfinite(float(jax.jit(jax.grad(masked_total))(1.0)))  # one compile (eager grad: two)
    unmasked = swgjax.backlash(SEED, model=swgjax.Analytic(masked=False))
    assert np.all(np.isfinite(np.asarray(unmasked.j_plus)))
    np.testing.assert_array_equal(np.asarray(unmasked.j_plus)[~out], np.asarray(r.j_plus)[~out])
