"""swgjax.sweep: exact agreement with one-by-one evaluation, chunking, invalid designs, errors."""

import dataclasses

import jax
import numpy as np
import pytest

import swgjax
from swgjax._summary import flank_summary

VARS = {"deformation": (0.8, 1.3), "addendum": (0.6, 1.2), "pressure_angle": (0.30, 0.40)}


@pytest.fixture(scope="module")
def values():
    return swgjax.sample(VARS, 8, "sobol", seed=3)


@pytest.fixture(scope="module")
def result(values):
    return swgjax.sweep(values, per_tooth=True, chunk_size=3)


def _design(values, i):
    return dataclasses.replace(swgjax.seed_design(), **{k: float(v[i]) for k, v in values.items()})


def test_sweep_equals_one_by_one_exactly(values, result):
    """Bitwise: a batch of 8 (chunks of 3) equals 8 sweeps of one design each."""
    for i in range(8):
        one = swgjax.sweep({k: v[i : i + 1] for k, v in values.items()}, per_tooth=True)
        for k in result.summary:
            np.testing.assert_array_equal(result.summary[k][i], one.summary[k][0], err_msg=k)
        for k in result.per_tooth:
            np.testing.assert_array_equal(result.per_tooth[k][i], one.per_tooth[k][0], err_msg=k)


def test_sweep_matches_plain_backlash_per_design(values, result):
    """Against ``jit(backlash)`` per design: the flags and counts exactly, clearances to a
    few ulps (XLA compiles the per-design loop body with other fusions than a top-level
    program; both are float64 evaluations of the same expression graph)."""
    one = jax.jit(lambda d: swgjax.backlash(d, check=False))
    for i in range(8):
        b = one(_design(values, i))
        for k in ("engaged_plus", "engaged_minus"):
            np.testing.assert_array_equal(result.per_tooth[k][i], np.asarray(getattr(b, k)), err_msg=k)
        for k in ("j_plus", "j_minus"):
            np.testing.assert_allclose(result.per_tooth[k][i], np.asarray(getattr(b, k)), rtol=0, atol=1e-14, err_msg=k)
        for side in ("plus", "minus"):
            s = flank_summary(b.phi, getattr(b, "j_" + side), getattr(b, "engaged_" + side))
            assert result.summary["min_" + side][i] == pytest.approx(float(s.min), abs=1e-14)
            assert result.summary["argmin_phi_" + side][i] == s.argmin_phi
            for field in ("interfering", "within_1um", "within_5um"):
                assert result.summary[f"{field}_{side}"][i] == getattr(s, field)


def test_chunked_equals_unchunked(values, result):
    whole = swgjax.sweep(values, per_tooth=True, chunk_size=1024)
    for k in result.summary:
        np.testing.assert_array_equal(whole.summary[k], result.summary[k], err_msg=k)
    for k in result.per_tooth:
        np.testing.assert_array_equal(whole.per_tooth[k], result.per_tooth[k], err_msg=k)


def test_summary_fields_on_the_seed():
    r = swgjax.sweep({"deformation": [1.0]}, per_tooth=True)
    s = {k: v[0] for k, v in r.summary.items()}
    jp, jm = r.per_tooth["j_plus"][0], r.per_tooth["j_minus"][0]
    ep, em = r.per_tooth["engaged_plus"][0], r.per_tooth["engaged_minus"][0]
    # The seed numbers of the brief (arclength preset).
    assert (s["engaged"], s["interfering_plus"], s["within_5um_plus"]) == (31, 14, 7)
    bad = (ep & (np.nan_to_num(jp) < -1e-9)) | (em & (np.nan_to_num(jm) < -1e-9))
    assert s["interfering"] == bad.sum()
    assert s["interference_fraction"] == bad.sum() / np.sum(ep | em)
    assert s["total_play"] == np.nanmin(jp) + np.nanmin(jm)
    assert s["min_clearance"] == min(np.nanmin(jp), np.nanmin(jm))
    assert s["spread_plus"] == pytest.approx(np.std(jp[ep]), rel=1e-12)


def test_extra_metric_and_single_compile():
    traces = []

    def mean_plus(design, b):
        traces.append(1)  # runs once per trace
        return jax.numpy.nanmean(b.j_plus)

    v1 = swgjax.sample({"deformation": (0.9, 1.1)}, 4, "random", seed=0)
    v2 = swgjax.sample({"deformation": (0.9, 1.1)}, 4, "random", seed=1)
    metrics = {"mean_plus": mean_plus}
    r1 = swgjax.sweep(v1, metrics=metrics, per_tooth=True, model=swgjax.Analytic("linear:tip"))
    n = len(traces)
    r2 = swgjax.sweep(v2, metrics=metrics, per_tooth=True, model=swgjax.Analytic("linear:tip"))
    assert len(traces) == n  # same shapes: no retrace, no recompile
    for r in (r1, r2):
        np.testing.assert_allclose(r.summary["mean_plus"], np.nanmean(r.per_tooth["j_plus"], axis=1), rtol=1e-13)
    with pytest.raises(ValueError, match="taken by a built-in"):
        swgjax.sweep(v1, metrics={"min_plus": mean_plus}, model=swgjax.Analytic("linear:tip"))


def test_invalid_designs_are_reported_and_skipped():
    values = {"deformation": [1.0, -0.5, 1.1, 1.0], "addendum": [1.0, 1.0, 1.0, 4.0]}
    r = swgjax.sweep(values, per_tooth=True, model=swgjax.Analytic("linear:tip"))
    assert [i for i, _ in r.invalid] == [1, 3]
    assert "deformation=-0.5" in r.invalid[0][1] and "allowed" in r.invalid[0][1]
    assert r.invalid[1][1].startswith("addendum=4")
    np.testing.assert_array_equal(r.valid, [True, False, True, False])
    assert np.all(np.isnan(r.summary["min_plus"][~r.valid]))
    assert np.all(r.summary["engaged"][~r.valid] == -1)
    assert not r.per_tooth["engaged_plus"][~r.valid].any()
    ok = swgjax.sweep({"deformation": [1.0, 1.1], "addendum": [1.0, 1.0]}, model=swgjax.Analytic("linear:tip"))
    for k in ok.summary:
        np.testing.assert_array_equal(r.summary[k][r.valid], ok.summary[k], err_msg=k)
        assert np.all(np.isfinite(r.summary[k][r.valid]))
    none = swgjax.sweep({"deformation": [-1.0]}, model=swgjax.Analytic("linear:tip"))
    assert not none.valid.any() and np.isnan(none.summary["min_plus"][0])


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: swgjax.sample({}, 4), "empty"),
        (lambda: swgjax.sample({"deformation": (1.2, 1.2)}, 4), "is empty"),
        (lambda: swgjax.sample({"deformation": (1.3, 0.8)}, 4), "low < high"),
        (lambda: swgjax.sample({"deformation": (0.8, 1.3)}, 0), "count=0"),
        (lambda: swgjax.sample({"deformation": (0.8, 1.3)}, {"deformation": 0}, "grid"), "count"),
        (lambda: swgjax.sample({"w0": (0.8, 1.3)}, 4), "unknown design variable"),
        (lambda: swgjax.sample({"z_flex": (100, 140)}, 4), "unknown design variable"),
        (lambda: swgjax.sample({"deformation": (0.8, 1.3)}, 4, "halton"), "sampler"),
        (lambda: swgjax.sweep({"beta": [0.5]}), "unknown design variable"),
        (lambda: swgjax.sweep({}), "empty"),
        (lambda: swgjax.sweep({"deformation": []}), "length >= 1"),
        (lambda: swgjax.sweep({"deformation": [1.0, np.nan]}), "not finite"),
        (lambda: swgjax.sweep({"deformation": [1.0], "addendum": [1.0, 0.9]}), "common length"),
        (lambda: swgjax.sweep({"deformation": [1.0]}, chunk_size=0), "chunk_size"),
        (lambda: swgjax.sweep({"deformation": [1.0]}, model=swgjax.Analytic("fast")), "method"),
        (lambda: swgjax.sweep({"deformation": [1.0]}, model="shen"), "allowed is a swgjax.Analytic"),
        (lambda: swgjax.sweep({"deformation": [1.0]}, model=swgjax.FE()), "a sweep evaluates a batch of designs"),
        (lambda: swgjax.sample({"deformation": ("0.8", 1.3)}, 4), "'0.8' is invalid"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_renamed_keywords_name_their_new_spelling():
    for call in (
        lambda: swgjax.sweep({"deformation": [1.0]}, options=swgjax.Analytic()),
        lambda: swgjax.tolerance_study(swgjax.seed_design(), swgjax.Tolerances(w0=1e-3), 4, options=swgjax.Analytic()),
        lambda: swgjax.output_backlash(swgjax.seed_design(), options=swgjax.Analytic()),
    ):
        with pytest.raises(TypeError, match="'options': it is renamed model="):
            call()
    with pytest.raises(TypeError, match="unexpected keyword argument 'chunk'"):
        swgjax.sweep({"deformation": [1.0]}, chunk=3)
    with pytest.raises(TypeError, match="the output backlash moves every tooth"):
        swgjax.output_backlash(swgjax.seed_design(), swgjax.FE())


@pytest.mark.parametrize("sampler", ["random", "sobol", "lhs"])
def test_samplers_stay_inside_bounds_and_are_reproducible(sampler):
    bounds = {"deformation": (0.8, 1.3), "roller_angle": (0.2, 0.6)}
    a = swgjax.sample(bounds, 64, sampler, seed=5)
    b = swgjax.sample(bounds, 64, sampler, seed=5)
    for k, (lo, hi) in bounds.items():
        assert a[k].shape == (64,) and np.all((a[k] >= lo) & (a[k] <= hi))
        np.testing.assert_array_equal(a[k], b[k])
    if sampler == "lhs":  # one point in each of the 64 strata of every variable
        for k, (lo, hi) in bounds.items():
            strata = np.floor((a[k] - lo) / (hi - lo) * 64).astype(int)
            assert sorted(strata) == list(range(64))


def test_grid_order_and_shape():
    g = swgjax.sample({"deformation": (0.8, 1.2), "addendum": (0.5, 1.0)}, {"deformation": 3, "addendum": 2}, "grid")
    np.testing.assert_allclose(g["deformation"].reshape(3, 2)[:, 0], [0.8, 1.0, 1.2])
    np.testing.assert_allclose(g["addendum"].reshape(3, 2)[0], [0.5, 1.0])
