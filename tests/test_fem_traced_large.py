"""The traced FE (under ``jit`` and ``value_and_grad``) on large meshes, under a timeout.

The traced nonlinear FE on the fine mesh once never returned: two batched LAPACK kernels
(2×2 Jacobians) deadlocked XLA's CPU thread pool (``swgjax/_small_linalg.py``). A hang
inside the test process would stall CI, so each mesh runs in a subprocess with a time
limit, and a hang fails the test with what the subprocess printed. Checked on the fine
mesh (36,467 unknowns) and on a mesh of twice its unknowns (74,571):

- the traced forward value equals the concrete (host-driven) solve;
- ``jax.value_and_grad`` returns the same value, and (on the fine mesh; the adjoint is
  the same code on every mesh) its gradient along w0* equals the central difference of
  concrete solves (h = 1e-5: truncation ~1e-10 relative, solver error ~1e-6 relative at
  the converged residual ≈ 1e-11);
- every Newton solve converged (relative residual ≤ 1e-10).
"""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

SCRIPT = textwrap.dedent(
    """
    import dataclasses, json, sys, time
    import jax, jax.numpy as jnp, numpy as np
    import swgjax
    from swgjax import fem

    rim, height, tooth, space, check_fd = map(int, sys.argv[1:6])
    options = swgjax.FE(resolution=fem.Resolution(rim, height, tooth, space), nonlinear=True, masked=False)
    seed = swgjax.seed_design()
    engaged = np.asarray(swgjax.backlash(seed, model=options).engaged_plus)

    def f(d):
        b = swgjax.backlash(d, model=options)
        return jnp.sum(jnp.where(jnp.asarray(engaged), b.j_plus, 0.0) ** 2), (b.j_plus, b.residual[0])

    def concrete(d):
        b = swgjax.backlash(d, model=options)
        return float(jnp.sum(jnp.where(engaged, b.j_plus, 0.0) ** 2)), np.asarray(b.j_plus), float(b.residual[0])

    t = time.perf_counter()
    value_c, j_c, res_c = concrete(seed)
    t_concrete = time.perf_counter() - t
    t = time.perf_counter()
    value_t, (j_t, res_t) = jax.block_until_ready(jax.jit(f)(seed))
    t_forward = time.perf_counter() - t
    t = time.perf_counter()
    (value_g, (_, res_g)), grad = jax.block_until_ready(jax.jit(jax.value_and_grad(f, has_aux=True))(seed))
    t_grad = time.perf_counter() - t
    h = 1e-5
    fd = (concrete(dataclasses.replace(seed, deformation=seed.deformation + h))[0]
          - concrete(dataclasses.replace(seed, deformation=seed.deformation - h))[0]) / (2 * h) if check_fd else None
    print(json.dumps(dict(
        unknowns=int(fem.topology(seed.z_flex, seed.z_circular, seed.wave_generator, options.mesh_resolution, "rollers")[1].n),
        engaged=int(engaged.sum()), value_concrete=value_c, value_traced=float(value_t), value_grad=float(value_g),
        j_error=float(np.max(np.abs(np.asarray(j_t) - j_c))), residuals=[res_c, float(res_t), float(res_g)],
        grad_deformation=float(grad.deformation), fd_deformation=fd,
        seconds=dict(concrete=t_concrete, forward=t_forward, value_and_grad=t_grad),
    )))
    """
)


@pytest.mark.slow
@pytest.mark.parametrize(
    "resolution,unknowns,timeout,check_fd",
    [((8, 8, 4, 4), 36467, 600, True), ((12, 10, 6, 6), 74571, 1200, False)],
    ids=["fine", "twice_fine"],
)
def test_traced_fe_returns_and_matches_the_concrete_solve(resolution, unknowns, timeout, check_fd):
    try:
        run = subprocess.run(
            [sys.executable, "-c", SCRIPT, *map(str, resolution), str(int(check_fd))],
            capture_output=True, text=True, timeout=timeout, env=dict(os.environ),
        )
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"the traced FE did not return within {timeout} s (a hang): stdout {e.stdout!r}, stderr {e.stderr!r}")
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["unknowns"] == unknowns
    assert out["engaged"] >= 10
    assert max(out["residuals"]) <= 1e-10
    assert out["j_error"] <= 1e-10  # mm: the same Newton iteration, host-driven or traced
    assert abs(out["value_traced"] - out["value_concrete"]) <= 1e-12 * out["value_concrete"]
    assert out["value_grad"] == pytest.approx(out["value_traced"], rel=1e-12)
    if check_fd:
        assert out["grad_deformation"] == pytest.approx(out["fd_deformation"], rel=1e-5)
    else:
        assert np.isfinite(out["grad_deformation"]) and out["grad_deformation"] != 0.0
