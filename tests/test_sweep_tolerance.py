"""Tolerance Monte Carlo: nominal and pitch-offset oracles, intervals, invalid samples, errors."""

import math

import jax
import numpy as np
import pytest
from scipy import stats

import swgjax
from swgjax._sweep import _statistics as S
from swgjax._sweep import _tolerance as T
from swgjax._sweep._batch import all_leaves, static_fields

SEED = swgjax.seed_design()
METHOD = "arclength"


def _row(design=SEED, options=swgjax.Options(METHOD)):
    return jax.jit(T._row_fn(static_fields(design), options))


def _inputs(eps, zeta, design=SEED):
    x = {k: v[0] for k, v in all_leaves(design, {}, 1).items()}
    z = design.z_flex
    return dict(x, phi=T.full_circle(design), eps=np.full(z, eps), zeta=np.full(z, zeta))


def test_nominal_study_equals_backlash_bit_for_bit():
    """The one per-tooth function: the study's nominal row is backlash() on its teeth in [0, π/2]."""
    options = swgjax.Options("arclength")
    r = swgjax.tolerance_study(SEED, swgjax.Tolerances(w0=1e-3), 2, options=options)
    b = swgjax.backlash(SEED, options=options)
    n = len(b.phi)
    np.testing.assert_array_equal(T.full_circle(SEED)[:n], np.asarray(b.phi))
    for key in ("j_plus", "j_minus"):
        assert np.array_equal(r.nominal[key][:n], np.asarray(getattr(b, key)), equal_nan=True), key


def test_zero_offsets_reproduce_backlash_on_all_teeth():
    b = swgjax.backlash(SEED, options=swgjax.Options(METHOD))
    out = _row()(_inputs(0.0, 0.0))
    # tooth k ↦ its quarter tooth: rotation by π keeps the flanks, the mirror swaps them
    phi = T.full_circle(SEED)
    q = np.asarray(swgjax.reduce_angle(phi))
    k = np.rint(np.abs(q) / (2 * math.pi / 140)).astype(int)
    mirrored = q < -1e-12
    want_plus = np.where(mirrored, np.asarray(b.j_minus)[k], np.asarray(b.j_plus)[k])
    want_minus = np.where(mirrored, np.asarray(b.j_plus)[k], np.asarray(b.j_minus)[k])
    np.testing.assert_allclose(out["j_plus"], want_plus, rtol=0, atol=1e-13)
    np.testing.assert_allclose(out["j_minus"], want_minus, rtol=0, atol=1e-13)
    assert int(out["interfering"]) == 4 * 14  # 14 interfering quarter teeth, 4 quarters


def test_consistent_offsets_equal_a_shifted_tooth():
    """FS offset ε with the CS space moved along by ζ = ε z_f/z_b is the tooth at φ + ε."""
    eps = 2e-4
    out = _row()(_inputs(eps, eps * 140 / 142))
    phi = swgjax.tooth_angles(SEED)
    b = swgjax.backlash(SEED, phi=phi + eps, options=swgjax.Options(METHOD))
    n = len(phi)
    np.testing.assert_allclose(out["j_plus"][:n], np.asarray(b.j_plus), rtol=0, atol=1e-13)
    np.testing.assert_allclose(out["j_minus"][:n], np.asarray(b.j_minus), rtol=0, atol=1e-13)


def test_cs_offset_opens_the_plus_flank_and_closes_the_minus_flank():
    """Moving every CS space by ζ toward +φ changes g_± by ±r_P ζ, r_P in [r_a2, r_f2]."""
    zeta = 1e-4
    zero, moved = _row()(_inputs(0.0, 0.0)), _row()(_inputs(0.0, zeta))
    g = swgjax.geometry(SEED)
    for key, side in (("j_plus", 1), ("j_minus", -1)):
        both = np.isfinite(zero[key]) & np.isfinite(moved[key])
        rate = side * (moved[key] - zero[key])[both] / zeta  # = r_P of the minimum point, mm
        assert both.sum() > 100 and np.all((rate >= g.ra2 - 1e-6) & (rate <= g.rf2 + 1e-6)), key


def test_w0_only_study_agrees_with_a_sweep_of_the_same_designs():
    r = swgjax.tolerance_study(SEED, swgjax.Tolerances(w0=0.01), 12, seed=4)
    s = swgjax.sweep({"deformation": SEED.deformation + r.deviations["w0"] / SEED.module}, per_tooth=True)
    np.testing.assert_allclose(r.min_clearance, s.summary["min_clearance"], rtol=0, atol=1e-13)
    t = s.per_tooth
    bad = (t["engaged_plus"] & (np.nan_to_num(t["j_plus"]) < -1e-9)) | (t["engaged_minus"] & (np.nan_to_num(t["j_minus"]) < -1e-9))
    copies = np.full(36, 4)
    copies[[0, -1]] = 2  # the teeth on the major and minor axes occur twice in 140, the others 4 times
    np.testing.assert_array_equal(r.interfering, bad @ copies)
    assert r.nominal["min_clearance"] == pytest.approx(float(np.nanmin(swgjax.backlash(SEED).j_plus)), abs=1e-13)


def test_invalid_samples_are_reported_and_left_out():
    # σ of w0 so large that some samples get w0 <= 0
    r = swgjax.tolerance_study(SEED, swgjax.Tolerances(w0=0.2), 16, seed=0, options=swgjax.Options("linear:tip"))
    assert 0 < len(r.invalid) < 16
    assert all(reason.startswith("deformation=") for _, reason in r.invalid)
    assert np.all(r.deviations["w0"][[i for i, _ in r.invalid]] <= -SEED.deformation * SEED.module)
    bad = [i for i, _ in r.invalid]
    assert not r.valid[bad].any() and np.all(np.isnan(r.min_clearance[bad])) and np.all(r.interfering[bad] == -1)
    assert np.all(np.isfinite(r.min_clearance[r.valid]))
    k = int(np.sum(r.interfering[r.valid] > 0))
    assert r.probability.estimate == k / r.valid.sum()


def test_binomial_intervals_against_closed_forms():
    z = stats.norm.ppf(0.975)
    for n in (10, 100, 1000):
        w = S.wilson(0, n)
        assert w.low == 0 and w.high == pytest.approx(z * z / (n + z * z), rel=1e-12)
        cp = S.clopper_pearson(0, n)
        assert cp.low == 0 and cp.high == pytest.approx(1 - 0.025 ** (1 / n), rel=1e-10)
        cp = S.clopper_pearson(n, n)
        assert cp.high == 1 and cp.low == pytest.approx(0.025 ** (1 / n), rel=1e-10)
    w = S.wilson(30, 100)
    assert w.low < 0.3 < w.high and S.clopper_pearson(30, 100).low < w.low  # exact is wider


def test_quantile_interval_covers_the_true_median():
    rng = np.random.default_rng(0)
    reps, hits = 2000, 0
    for _ in range(reps):
        iv = S.quantile_interval(rng.random(41), 0.5)
        hits += iv.low <= 0.5 <= iv.high
    assert hits / reps >= 0.94  # distribution-free: coverage >= 95% up to sampling error


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: swgjax.Tolerances(w0=-1e-3), "w0=-0.001"),
        (lambda: swgjax.Tolerances(pitch_flex=math.inf), "pitch_flex"),
        (lambda: swgjax.tolerance_study(SEED, swgjax.Tolerances(w0=1e-3), 0), "samples=0"),
        (lambda: swgjax.tolerance_study(SEED, swgjax.Tolerances(w0=1e-3), 4, confidence=1.0), "confidence"),
        (lambda: swgjax.tolerance_study(SEED, {"w0": 1e-3}, 4), "Tolerances"),
        (lambda: swgjax.tolerance_study(SEED, swgjax.Tolerances(w0=1e-3), 4, options=swgjax.Options("exact")), "method"),
        (lambda: swgjax.tolerance_study(SEED, swgjax.Tolerances(w0=1e-3), 4, options=swgjax.Options(masked=False)), "masked=True"),
        (lambda: swgjax.tolerance_study(SEED, swgjax.Tolerances(), 4), "tolerances are all 0"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
