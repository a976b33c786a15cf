"""The no-load output backlash (``swgjax.output_backlash``) against the numpy/scipy
reference's closing angles (brentq on its own clearance), and its invariants.

The clear design has min j = +11.5 µm over the grid (w0* = 1.22, the CS space widened by
0.03 mm): every flank closes at a positive turn. The seed interferes.
"""

import dataclasses
import math

import numpy as np
import pytest
from designs import DESIGNS
from reference import closing_angle

import swgjax
from swgjax import ARCMIN, cycle_grid
from swgjax._output_backlash import SHARING_TRAVEL

CLEAR = dict(DESIGNS["seed"], deformation=1.22, circular_modification=[0.03] * 4)
TIP = swgjax.Analytic("arclength:tip")


@pytest.fixture(scope="module")
def clear_tip():
    return swgjax.output_backlash(swgjax.Design(**CLEAR), TIP)


def test_grid_is_n_positions_per_pitch_over_the_half_ring():
    d = swgjax.seed_design()
    grid = cycle_grid(d, 8)
    assert grid.size == 8 * 70 and grid[0] == -math.pi / 2
    np.testing.assert_allclose(np.diff(grid), 2 * math.pi / 140 / 8, rtol=1e-12)
    with pytest.raises(ValueError, match="positions"):
        swgjax.output_backlash(d, positions=0)


def test_closing_angles_equal_the_reference(clear_tip):
    b = clear_tip
    phi, close = np.asarray(b.phi), np.asarray(b.closing_plus)
    finite = np.flatnonzero(close < 0.01)  # the flanks within 0.6° of turn (ψ₊ is 8e-4 rad)
    assert finite.size > 100 and not bool(b.interference_plus)
    first = int(b.first_plus)
    picks = sorted(set(finite[:: max(1, finite.size // 12)]) | {first, first - 1, first + 1})
    for i in picks:
        ref = closing_angle(CLEAR, phi[i], +1, "arclength:tip")
        assert close[i] == pytest.approx(ref, abs=1e-10), (i, math.degrees(phi[i]))
    assert float(b.residual) < 1e-12  # mm left at the closing turns


def test_psi_is_the_smallest_closing_and_the_sharing_teeth_are_counted(clear_tip):
    b = clear_tip
    close = np.asarray(b.closing_plus)
    assert float(b.psi_plus) == np.min(close) > 0
    assert float(b.total) == pytest.approx(float(b.psi_plus) + float(b.psi_minus), rel=1e-15)
    assert b.total_arcmin == pytest.approx(float(b.total) * 60 * 180 / math.pi)
    first = int(b.first_plus)
    same = np.arange(close.size)[(np.arange(close.size) - first) % 8 == 0]
    r1 = 0.2 * 140 / 2
    expected = np.sum(close[same] <= close[first] + SHARING_TRAVEL / r1)
    assert int(b.sharing_plus) == expected >= 1
    # the sharing count by the reference's own closing angles at that WG position
    phi = np.asarray(b.phi)
    ref = np.array([closing_angle(CLEAR, phi[i], +1, "arclength:tip") if np.isfinite(close[i]) else np.inf for i in same])
    assert np.sum(ref <= np.min(ref) + SHARING_TRAVEL / r1) == expected


def test_mirror_symmetry_of_the_nominal_gear(clear_tip):
    b = clear_tip  # φ → −φ swaps the sides and the turn direction
    assert float(b.psi_minus) == pytest.approx(float(b.psi_plus), rel=1e-9)
    assert float(b.phi[b.first_minus]) == pytest.approx(-float(b.phi[b.first_plus]), abs=1e-12)
    assert int(b.sharing_minus) == int(b.sharing_plus)


def test_min_metric_first_contact_equals_the_reference():
    b = swgjax.output_backlash(swgjax.Design(**CLEAR))  # arclength:min, the default
    i = int(b.first_plus)
    ref = closing_angle(CLEAR, float(b.phi[i]), +1, "arclength:min", n_samples=4001)
    assert float(b.psi_plus) == pytest.approx(ref, abs=1e-7)  # rad: 1e-6 mm of the sampled min
    assert 2 < b.total_arcmin < 8  # 11.5 µm on r ≈ 14 mm each way: about 2.8 arcmin per side


def test_interference_is_reported_never_as_zero_backlash():
    b = swgjax.output_backlash(swgjax.seed_design())
    assert bool(b.interference_plus) and bool(b.interference_minus)
    assert float(b.psi_plus) == 0.0 and float(b.total) == 0.0
    r = swgjax.backlash(swgjax.seed_design(), phi=np.asarray(b.phi))
    assert np.nanmin(np.asarray(r.j_plus)) < 0  # the flag is the interference of the clearances


def test_more_clearance_more_backlash():
    wider = dataclasses.replace(swgjax.Design(**CLEAR), circular_modification=np.full(4, 0.035))
    b0 = swgjax.output_backlash(swgjax.Design(**CLEAR), TIP)
    b1 = swgjax.output_backlash(wider, TIP)
    # widening the space by 5 µm at every radius adds 5 µm of travel at the contact radius
    assert (float(b1.psi_plus) - float(b0.psi_plus)) * ARCMIN == pytest.approx(0.005 / 14.2 * ARCMIN, rel=0.05)


@pytest.mark.slow  # three compilations: the value, its gradient and its JVP
def test_gradient_matches_central_differences_forward_and_reverse():
    import jax

    base = swgjax.Design(**CLEAR)

    def total(w):
        return swgjax.output_backlash(dataclasses.replace(base, deformation=w), TIP).total

    h = 1e-6
    fd = (float(total(1.22 + h)) - float(total(1.22 - h))) / (2 * h)
    reverse = float(jax.grad(total)(1.22))
    forward = float(jax.jvp(total, (1.22,), (1.0,))[1])
    assert np.isfinite(reverse) and abs(fd) > 1e-4
    assert reverse == pytest.approx(fd, rel=1e-5)
    assert forward == pytest.approx(reverse, rel=1e-10)
