"""Gradients: against central differences, implicit against unrolled, and finiteness."""

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from designs import DESIGNS

import swgjax

VARIABLES = ["deformation", "roller_angle", "addendum", "pressure_angle"]


def _distribution(method, phi=None, **kw):
    """(w0*, β, h_a*, α) ↦ [j₊, j₋] at the engaged teeth (NaN-free: masked by zero)."""
    base = swgjax.seed_design()

    def f(x):
        d = dataclasses.replace(base, **dict(zip(VARIABLES, x)))
        r = swgjax.backlash(d, phi, **kw, model=swgjax.Analytic(method))
        return jnp.concatenate([jnp.where(r.engaged_plus, r.j_plus, 0.0), jnp.where(r.engaged_minus, r.j_minus, 0.0)])

    x0 = jnp.asarray([getattr(base, v) for v in VARIABLES])
    return f, x0


@functools.lru_cache(maxsize=None)
def _compiled(method):
    """(jit(f), jit(jacfwd(f)), x0) of :func:`_distribution`, compiled once per method for
    every test of this module (the forward-mode Jacobian is shared by two tests)."""
    f, x0 = _distribution(method)
    return jax.jit(f), jax.jit(jax.jacfwd(f)), x0


def _central_difference(f, x0, k, h):
    e = jnp.zeros_like(x0).at[k].set(h)
    return (f(x0 + e) - f(x0 - e)) / (2 * h)


@pytest.mark.parametrize("method", list(swgjax.PRESETS) + ["arclength:softmin", "arclength:tip"])
def test_jacobian_matches_central_differences(method):
    f, jacfwd, x0 = _compiled(method)
    jac = jacfwd(x0)
    assert np.all(np.isfinite(jac))
    for k, name in enumerate(VARIABLES):
        fd = _central_difference(f, x0, k, 1e-6 * max(1.0, abs(float(x0[k]))))
        scale = float(jnp.max(jnp.abs(fd)))
        assert scale > 0, name
        err = float(jnp.max(jnp.abs(jac[:, k] - fd)))
        assert err <= 1e-6 * scale, (name, err, scale)


@pytest.mark.slow
def test_reverse_mode_equals_forward_mode():
    f, x0 = _distribution("arclength")
    _, jacfwd, _ = _compiled("arclength")  # the same program as test_jacobian_matches_central_differences[arclength]
    np.testing.assert_allclose(jax.jit(jax.jacrev(f))(x0), jacfwd(x0), rtol=1e-10, atol=1e-14)


@pytest.mark.slow
def test_implicit_gradient_equals_unrolled():
    """Reverse mode through custom_root (IFT) equals reverse mode through the Newton steps."""
    names = ["deformation", "roller_angle", "module", "rim_thickness"]
    base = swgjax.seed_design()
    x0 = jnp.asarray([getattr(base, n) for n in names])
    jacobians = []
    for implicit in (True, False):

        def phi1(x):
            d = dataclasses.replace(base, **dict(zip(names, x)))
            return swgjax.backlash(d, model=swgjax.Analytic("arclength:tip", implicit=implicit, newton_iterations=8)).phi1

        jacobians.append(jax.jit(jax.jacrev(phi1))(x0))
    assert float(jnp.max(jnp.abs(jacobians[0]))) > 1e-3
    np.testing.assert_allclose(jacobians[0], jacobians[1], rtol=1e-9, atol=1e-15)


def test_implicit_gradient_equals_ift_formula():
    """dφ_1/dw0 from the implicit function theorem: −(∂A/∂w0)/(∂A/∂φ_1)."""
    d = swgjax.seed_design()
    g = swgjax.geometry(d)
    phi = 0.7
    r = swgjax.backlash(d, jnp.asarray([phi]), model=swgjax.Analytic("arclength:tip"))
    phi1 = r.phi1[0]

    def residual(w0s, p1):
        dd = dataclasses.replace(d, deformation=w0s)
        return swgjax.arc_length(dd, g.rm, p1, 24) - g.rm * phi

    da_dw, da_dphi = jax.jit(jax.grad(residual, argnums=(0, 1)))(1.0, phi1)
    grad = jax.jit(jax.grad(lambda w: swgjax.backlash(dataclasses.replace(d, deformation=w), jnp.asarray([phi]), model=swgjax.Analytic("arclength:tip")).phi1[0]))(1.0)
    assert float(grad) == pytest.approx(float(-da_dw / da_dphi), rel=1e-10)


@pytest.mark.parametrize(
    "method",
    [pytest.param(m, marks=pytest.mark.slow) if m in ("shen", "arclength", "arclength:softmin") else m for m in list(swgjax.PRESETS) + ["arclength:softmin"]],
)
def test_gradients_finite_at_special_angles(method):
    d = swgjax.seed_design()
    r = swgjax.backlash(d, model=swgjax.Analytic(method))
    first_out = int(np.argmin(np.asarray(r.engaged)))  # first non-engaged tooth
    pitch = 2 * math.pi / d.z_flex
    boundary = float(r.phi[first_out - 1])
    special = jnp.asarray([0.0, d.roller_angle, boundary, boundary + 0.3 * pitch, boundary + 1e-9, math.pi / 2])

    def total(design, phi):
        res = swgjax.backlash(design, phi, model=swgjax.Analytic(method))
        return jnp.sum(jnp.where(res.engaged_plus, res.j_plus, 0.0) + jnp.where(res.engaged_minus, res.j_minus, 0.0))

    # one compiled program per gradient (an eager grad compiles the linearized and the
    # transposed pipeline separately)
    g_design, g_phi = jax.jit(jax.grad(total, argnums=(0, 1)))(d, special)
    for leaf in jax.tree_util.tree_leaves(g_design):
        assert np.all(np.isfinite(np.asarray(leaf)))
    assert np.all(np.isfinite(g_phi))
    # per-tooth gradient w.r.t. φ itself at φ = 0 (where |φ| and sign(φ) appear)
    dj = jax.jit(jax.grad(lambda p: swgjax.backlash(d, jnp.asarray(p)[None], model=swgjax.Analytic(method)).j_plus[0]))(0.0)
    assert np.isfinite(float(dj)) and abs(float(dj)) > 0


def test_jvp_matches_central_difference_in_phi():
    """The tooth-angle derivative, including φ = 0 and φ = ±β."""
    d = swgjax.seed_design()
    f = jax.jit(lambda x: swgjax.backlash(d, jnp.asarray(x)[None], model=swgjax.Analytic("arclength")).j_minus[0])
    grad = jax.jit(jax.grad(f))
    for p in [0.0, d.roller_angle, -d.roller_angle, 0.3]:
        g = float(grad(p))
        h = 1e-6
        fd = float((f(p + h) - f(p - h)) / (2 * h))
        assert g == pytest.approx(fd, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("design_name", ["cosine", pytest.param("m05_shifted_25deg", marks=pytest.mark.slow)])
def test_jit_and_vmap_equal_eager(design_name):
    d = swgjax.Design(**DESIGNS[design_name])
    eager = swgjax.backlash(d, model=swgjax.Analytic("arclength"))
    jitted = jax.jit(lambda design: swgjax.backlash(design, model=swgjax.Analytic("arclength")))(d)
    for name, a, b in zip(eager._fields, eager, jitted):
        if name in ("w", "v", "theta_v"):  # closed-form trig that XLA fuses differently under the outer jit
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=1e-14, err_msg=name)
        else:
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=name)
    # vmap over φ
    per_phi = jax.vmap(lambda p: swgjax.backlash(d, p, model=swgjax.Analytic("arclength")))(eager.phi)
    np.testing.assert_allclose(per_phi.j_plus, eager.j_plus, rtol=0, atol=1e-13)
    # vmap over designs
    w0 = jnp.asarray([0.9, d.deformation, 1.1])
    batched = jax.vmap(lambda w: swgjax.backlash(dataclasses.replace(d, deformation=w), model=swgjax.Analytic("arclength")))(w0)
    np.testing.assert_allclose(batched.j_plus[1], eager.j_plus, rtol=0, atol=1e-13)
    single = swgjax.backlash(dataclasses.replace(d, deformation=1.1), model=swgjax.Analytic("arclength"))
    np.testing.assert_allclose(batched.j_minus[2], single.j_minus, rtol=0, atol=1e-13)
