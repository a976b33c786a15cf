"""Self-checks of the independent numpy/scipy reference (no swgjax involved)."""

import math

import numpy as np
import pytest
from scipy import integrate

from .numpy_backlash import (
    SEED,
    _arclength,
    _w_scalar,
    backlash,
    displacement,
    flank_point,
    geometry,
    root_position,
    tooth_phis,
)

GENERATORS = ["four_roller", "two_roller", "cosine"]


def _params(**kw):
    p = dict(SEED)
    p.update(kw)
    return p


@pytest.mark.parametrize("gen", GENERATORS)
def test_w_normalisation(gen):
    p = _params(wave_generator=gen)
    geo = geometry(p)
    w0 = geo["w0"]
    beta = p["roller_angle"] if gen == "four_roller" else 0.0
    pts = [beta] if 0.0 < beta < math.pi / 2 else None
    integral, _ = integrate.quad(lambda t: _w_scalar(t, p, geo), 0.0, math.pi / 2, points=pts, epsabs=1e-14, epsrel=1e-13)
    assert abs(integral) < 1e-13
    w, _, v = displacement(p, np.array([0.0, math.pi / 2]))
    assert abs(w[0] - w0) < 1e-15
    assert abs(v[1]) < 1e-13  # v(pi/2) = 0
    if gen == "two_roller":
        assert abs(w[1] / w0 - (-0.9183)) < 1e-4


@pytest.mark.parametrize("gen", GENERATORS)
def test_symmetry_and_derivative(gen):
    p = _params(wave_generator=gen)
    phi = np.array([0.1, 0.3, 0.5236, 0.9, 1.3, 1.5])
    w, dw, v = displacement(p, phi)
    wm, dwm, vm = displacement(p, -phi)
    np.testing.assert_allclose(wm, w, rtol=0, atol=1e-15)
    np.testing.assert_allclose(dwm, -dw, rtol=0, atol=1e-15)
    np.testing.assert_allclose(vm, -v, rtol=0, atol=1e-14)
    h = 1e-5
    wp, _, _ = displacement(p, phi + h)
    wn, _, _ = displacement(p, phi - h)
    np.testing.assert_allclose((wp - wn) / (2 * h), dw, rtol=0, atol=1e-10)
    # v' = -w
    vp = displacement(p, phi + h)[2]
    vn = displacement(p, phi - h)[2]
    np.testing.assert_allclose(-(vp - vn) / (2 * h), w, rtol=0, atol=1e-9)


def test_four_roller_c2_at_beta_and_rejects_large_beta():
    p = dict(SEED)
    geo = geometry(p)
    b = p["roller_angle"]
    w = lambda t: _w_scalar(t, p, geo)  # noqa: E731
    dw = lambda t: _w_scalar(t, p, geo, True)  # noqa: E731
    e = 1e-9
    assert abs(w(b + e) - w(b - e) - 2 * e * dw(b)) < 1e-14  # C0
    e = 1e-12
    assert abs(dw(b + e) - dw(b - e)) < 1e-11  # C1
    e = 1e-6
    assert abs((dw(b + e) - dw(b)) / e - (dw(b) - dw(b - e)) / e) < 1e-5  # C2
    with pytest.raises(ValueError):
        displacement(_params(roller_angle=np.deg2rad(45.0)), 0.2)


def test_tooth_phis():
    phis = tooth_phis(SEED)
    assert phis.size == 36
    assert phis[0] == 0.0 and abs(phis[-1] - math.pi / 2) < 1e-15


def test_arclength_root():
    p = dict(SEED)
    geo = geometry(p)
    phi = np.array([0.2, 0.6, 1.0, math.pi / 2, -0.7])
    rp = root_position(p, phi, "arclength")
    for f, p1 in zip(phi, rp["phi1"]):
        assert abs(_arclength(p1, p, geo) - geo["rm"] * f) < 1e-12
    np.testing.assert_allclose(rp["rho"], geo["rm"] + displacement(p, rp["phi1"])[0], rtol=0, atol=1e-15)
    # documented property: the quarter of the polar curve is ~5.22 um longer
    assert abs((_arclength(math.pi / 2, p, geo) - geo["rm"] * math.pi / 2) * 1e3 - 5.22) < 0.01
    assert abs(rp["phi1"][3] - (math.pi / 2 - 3.9e-4)) < 1e-5


def test_tiny_deformation_positionings_agree():
    p = _params(deformation=1e-9)
    phi = np.array([0.0, 0.3, 0.8, 1.2, math.pi / 2])
    ref = root_position(p, phi, "linear")
    for pos in ("ivanov", "displacement", "arclength"):
        rp = root_position(p, phi, pos)
        for k in ("rho", "phi1", "mu"):
            np.testing.assert_allclose(rp[k], ref[k], rtol=0, atol=1e-13)
    for metric in ("tip", "min", "centerline"):
        base = backlash(p, phi, "linear:" + metric, n_samples=201)
        for pos in ("ivanov", "displacement", "arclength"):
            o = backlash(p, phi, f"{pos}:{metric}", n_samples=201)
            for k in ("j_plus", "j_minus"):
                np.testing.assert_allclose(o[k], base[k], rtol=0, atol=1e-11, equal_nan=True)


@pytest.mark.parametrize("method", ["ivanov", "shen", "displacement", "arclength", "arclength:softmin", "linear:tip"])
def test_mirror_swaps_flanks(method):
    phi = np.array([0.15, 0.7, 1.1, 1.3])
    a = backlash(SEED, phi, method, n_samples=401)
    b = backlash(SEED, -phi, method, n_samples=401)
    np.testing.assert_array_equal(a["engaged_plus"], b["engaged_minus"])
    np.testing.assert_array_equal(a["engaged_minus"], b["engaged_plus"])
    np.testing.assert_allclose(a["j_plus"], b["j_minus"], rtol=0, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(a["j_minus"], b["j_plus"], rtol=0, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(a["phi1"], -b["phi1"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(a["mu"], -b["mu"], rtol=0, atol=1e-14)


def test_undeformed_is_rotation_and_min_vs_softmin():
    # no deformation: the pitch circles do not touch, placement is a plain rotation by phi
    p = _params(deformation=0.0)
    o = backlash(p, 0.4, "linear:tip")
    assert abs(o["phi1"][0] - 0.4) < 1e-15 and o["mu"][0] == 0.0
    # seed: softmin is a lower bound of min, within tau log N
    phi = tooth_phis(SEED)[::5]
    mn = backlash(SEED, phi, "arclength:min", n_samples=501)
    sm = backlash(SEED, phi, "arclength:softmin", n_samples=501, tau=1e-4)
    ok = mn["engaged_plus"]
    assert np.all(sm["j_plus"][ok] <= mn["j_plus"][ok] + 1e-15)
    assert np.all(sm["j_plus"][ok] >= mn["j_plus"][ok] - 1e-4 * math.log(501) - 1e-12)


def test_deformed_radius_monotone_on_flank():
    # the min-window root search assumes r_P(r_l) increasing along the flank
    geo = geometry(SEED)
    rl = np.linspace(geo["rff1"], geo["ra1"], 501)
    for pos in ("linear", "arclength"):
        rp = root_position(SEED, tooth_phis(SEED), pos)
        for rho, p1, mu in zip(rp["rho"], rp["phi1"], rp["mu"]):
            for s in (1, -1):
                assert np.all(np.diff(flank_point(rl, s, rho, p1, mu, SEED, geo)[0]) > 0)


def test_cosine_v_closed_form_and_presets():
    p = _params(wave_generator="cosine")
    phi = np.linspace(-math.pi / 2, math.pi / 2, 13)
    w, dw, v = displacement(p, phi)
    w0 = geometry(p)["w0"]
    np.testing.assert_allclose(v, -w0 * np.sin(2 * phi) / 2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(dw, -2 * w0 * np.sin(2 * phi), rtol=0, atol=1e-15)
    phi = np.array([0.3, 1.0])
    for preset, full in (("ivanov", "ivanov:centerline"), ("shen", "linear:min"),
                         ("displacement", "displacement:tip"), ("arclength", "arclength:min")):
        a, b = backlash(SEED, phi, preset, n_samples=101), backlash(SEED, phi, full, n_samples=101)
        np.testing.assert_array_equal(a["j_plus"], b["j_plus"])
