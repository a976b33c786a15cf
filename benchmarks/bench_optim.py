"""Time-to-solution of the default study on the seed design: optim (jitted optax L-BFGS with
autodiff gradients) against scipy.optimize.minimize L-BFGS-B with finite-difference gradients
on the numpy/scipy reference objective (tests/reference), same objective, bounds and start.

Run: python benchmarks/bench_optim.py
"""

import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

import numpy as np  # noqa: E402
from scipy import optimize as so  # noqa: E402

import optim  # noqa: E402
from reference import SEED  # noqa: E402
from reference.objective import reference_objective  # noqa: E402

config = optim.config_from_dict({})
space, objective = config.space, config.objective


def params(x):
    d = space.design(x)
    return dict(SEED, deformation=d.deformation, roller_angle=d.roller_angle, addendum=d.addendum, pressure_angle=d.pressure_angle)


t = time.perf_counter()
first = optim.optimize(*config)
t_first = time.perf_counter() - t
t = time.perf_counter()
res = optim.optimize(*config)
t_steady = time.perf_counter() - t

calls = [0]


def fun(x):
    calls[0] += 1
    return reference_objective(params(x), objective)


x0 = space.values(space.base)
t = time.perf_counter()
ref = so.minimize(fun, x0, method="L-BFGS-B", bounds=list(zip(space.lower, space.upper)), options=dict(maxiter=500))  # library units
t_scipy = time.perf_counter() - t
f_jax_ref = reference_objective(params(res.x), objective)

print(f"{'':28} {'time [s]':>10} {'objective':>14} {'iterations':>11} {'f evals':>8}")
print(f"{'optim lbfgs, 1st (compile)':28} {t_first:10.2f} {first.objective:14.8g} {first.steps:11d} {'':>8}")
print(f"{'optim lbfgs, steady state':28} {t_steady:10.2f} {res.objective:14.8g} {res.steps:11d} {'':>8}")
print(f"{'scipy L-BFGS-B + FD, numpy':28} {t_scipy:10.2f} {ref.fun:14.8g} {ref.nit:11d} {calls[0]:8d}")
print(f"compile time ~ {t_first - t_steady:.1f} s; steady-state speed-up vs scipy: {t_scipy / t_steady:.1f}x; "
      f"first-run ratio (incl. compile): {t_scipy / t_first:.2f}x")
print(f"objective: optim {res.objective:.10g} (reference objective at optim's x: {f_jax_ref:.10g}), scipy {ref.fun:.10g}; "
      f"scipy - optim = {ref.fun - res.objective:.3g} (lower is better; the objective may be negative)")
print("optim x:", np.round(space.to_file(res.x), 6), " scipy x:", np.round(space.to_file(ref.x), 6), " scipy message:", ref.message)
