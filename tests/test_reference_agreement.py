"""swgjax against the independent numpy/scipy reference (quad, brentq, dense sampling)."""

import numpy as np
import pytest
from designs import DESIGNS
from reference import backlash as reference_backlash

import swgjax

# (method, tolerance in mm): tip/centerline to 1e-9 mm, min to 1e-3 µm.
PRESETS = [("ivanov", 1e-9), ("shen", 1e-6), ("displacement", 1e-9), ("arclength", 1e-6)]
COMBINATIONS = [
    ("arclength:tip", 1e-9),
    ("arclength:centerline", 1e-9),
    ("linear:tip", 1e-9),
    ("displacement:min", 1e-6),
    ("ivanov:min", 1e-6),
]
CASES = [(d, m, t) for d in DESIGNS for m, t in PRESETS] + [("seed", m, t) for m, t in COMBINATIONS]


@pytest.mark.parametrize("design_name,method,tol", CASES)
def test_matches_reference(design_name, method, tol):
    params = DESIGNS[design_name]
    design = swgjax.Design(**params)
    res = swgjax.backlash(design, model=swgjax.Analytic(method))
    ref = reference_backlash(params, np.asarray(res.phi), method, n_samples=801)
    # a tooth exactly on the engagement boundary (e.g. the cosine tooth at 90 deg, whose
    # tip lands on r_a2 to round-off) may be decided either way by either code
    clear = np.abs(np.asarray(res.overlap)) > 1e-9
    for side in ("plus", "minus"):
        engaged = np.asarray(getattr(res, f"engaged_{side}"))
        np.testing.assert_array_equal(engaged[clear], ref[f"engaged_{side}"][clear])
        assert engaged.sum() >= 20  # the comparison covers a real engagement zone
        engaged = engaged & ref[f"engaged_{side}"]
        ours = np.asarray(getattr(res, f"j_{side}"))
        assert np.all(np.isnan(ours[~np.asarray(getattr(res, f"engaged_{side}"))]))
        np.testing.assert_allclose(ours[engaged], ref[f"j_{side}"][engaged], rtol=0, atol=tol)
    np.testing.assert_allclose(res.rho, ref["rho"], rtol=0, atol=1e-11)
    np.testing.assert_allclose(res.phi1, ref["phi1"], rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.mu, ref["mu"], rtol=0, atol=1e-13)


@pytest.mark.parametrize("design_name", ["seed", "m05_shifted_25deg"])
def test_softmin_matches_reference_on_same_samples(design_name):
    params = DESIGNS[design_name]
    design = swgjax.Design(**params)
    res = swgjax.backlash(design, model=swgjax.Analytic("arclength:softmin", flank_samples=24, tau=2e-4))
    ref = reference_backlash(params, np.asarray(res.phi), "arclength:softmin", n_samples=24, tau=2e-4)
    e = np.asarray(res.engaged_plus)
    np.testing.assert_allclose(np.asarray(res.j_plus)[e], ref["j_plus"][e], rtol=0, atol=1e-9)

