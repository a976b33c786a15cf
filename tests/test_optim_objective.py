"""optim objective: gradients against central differences, values against the numpy reference."""

import dataclasses
import math

import jax
import numpy as np
import pytest

import swgjax
from optim import Objective, make_space, objective_terms, objective_value, teeth
from reference import SEED
from reference.objective import reference_objective

SPACE = make_space(swgjax.seed_design())
LO, HI = np.array(SPACE.lower), np.array(SPACE.upper)
F = jax.jit(lambda x: objective_value(SPACE.design(x)))
GRAD = jax.jit(jax.grad(lambda x: objective_value(SPACE.design(x))))
TEETH = jax.jit(lambda d: teeth(d, Objective().model))
POINTS = [SPACE.values(SPACE.base)] + [LO + (HI - LO) * t for t in np.random.default_rng(0).uniform(0.1, 0.9, (3, 4))]


@pytest.mark.parametrize("k", range(len(POINTS)), ids=["seed", "random0", "random1", "random2"])
def test_gradient_matches_central_differences_in_every_variable(k):
    # 5-point central differences with h = 1e-4 of each box width: truncation O(h^4) and
    # round-off eps*|f|/h both stay far below 1e-6 of the gradient at these points.
    x = POINTS[k]
    g = np.asarray(GRAD(x))
    for i in range(len(x)):
        e = np.eye(len(x))[i] * 1e-4 * (HI[i] - LO[i])
        fd = (-F(x + 2 * e) + 8 * F(x + e) - 8 * F(x - e) + F(x - 2 * e)) / (12 * e[i])
        assert abs(g[i] - fd) <= 1e-6 * abs(fd), (SPACE.names[i], g[i], fd)


def test_objective_equals_the_independent_numpy_reference():
    for x in POINTS[:2]:
        d = SPACE.design(x)
        params = dict(SEED, deformation=d.deformation, roller_angle=d.roller_angle, addendum=d.addendum, pressure_angle=d.pressure_angle)
        assert math.isclose(float(F(x)), reference_objective(params), rel_tol=1e-9)


def test_unmasked_teeth_equal_the_backlash_where_engaged():
    d = dataclasses.replace(swgjax.seed_design(), addendum=0.8, deformation=0.9)
    t = TEETH(d)
    b = swgjax.backlash(d, model=swgjax.Analytic("arclength:softmin"))
    np.testing.assert_allclose(np.asarray(t.j_plus)[np.asarray(b.engaged_plus)], np.asarray(b.j_plus)[np.asarray(b.engaged_plus)] * 1e3, atol=1e-9)
    np.testing.assert_allclose(np.asarray(t.j_minus)[np.asarray(b.engaged_minus)], np.asarray(b.j_minus)[np.asarray(b.engaged_minus)] * 1e3, atol=1e-9)
    np.testing.assert_array_equal(np.minimum(t.overlap_plus, t.overlap_minus) >= 0, np.asarray(b.engaged))
    assert np.all(np.isfinite(t.j_plus)) and np.all(np.isfinite(t.j_minus))  # the extension is finite


def test_uniformity_is_the_weighted_variance_over_the_zone():
    d = swgjax.seed_design()
    t = TEETH(d)
    zone = swgjax.tooth_angles(d) <= math.radians(60.0) + 1e-12
    overlap = np.minimum(t.overlap_plus, t.overlap_minus)
    assert np.all(overlap[zone] >= 10.0)  # zone teeth fully weighted at the seed
    expected = np.var(np.asarray(t.j_plus)[zone])
    assert math.isclose(float(jax.jit(objective_terms)(d)["uniformity"]), expected, rel_tol=1e-12)


def test_optional_terms_have_their_closed_forms():
    d = swgjax.seed_design()
    objective = Objective(weights=(("mean", 1.0), ("play", 1.0), ("stress", 1.0), ("contact", 1.0)), stress_allow=50.0)
    terms = {k: float(v) for k, v in jax.jit(lambda d: objective_terms(d, objective))(d).items()}
    t = TEETH(d)
    zone = swgjax.tooth_angles(d) <= math.radians(60.0) + 1e-12
    jp, jm = np.asarray(t.j_plus)[zone], np.asarray(t.j_minus)[zone]
    assert math.isclose(terms["mean"], (jp.mean() - 2.0) ** 2, rel_tol=1e-10)
    assert math.isclose(terms["play"], (jp + jm).mean(), rel_tol=1e-10)
    # Seed rim stress E (s_r/2) max|w + w''| / r_m^2 from the closed-form four-roller w.
    beta, w0, rm = d.roller_angle, 0.2, swgjax.geometry(d).rm
    c = math.sin(beta) + (math.pi / 2 - beta) * math.cos(beta)
    k = 4 / math.pi
    phi = np.linspace(0, math.pi / 2, 20001)
    # w + w'' = w0 (-K + 2 sin β cos φ) / (C - K) for φ < β, and w0 (-K + 2 cos β sin φ)/(C - K) beyond.
    curv = np.where(phi <= beta, -k + 2 * math.sin(beta) * np.cos(phi), -k + 2 * math.cos(beta) * np.sin(phi)) * w0 / (c - k)
    sigma = 206e3 * 0.15 * np.max(np.abs(curv)) / rm**2
    assert sigma - 50.0 < math.sqrt(terms["stress"]) < sigma - 50.0 + math.log(181) + 1e-6
    assert -np.sum(np.asarray(t.j_plus) <= 5.0) - 2 <= terms["contact"] < 0
