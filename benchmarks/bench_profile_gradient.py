"""Cost of the gradient of the optim objective over WG, tooth and profile variables: AD vs FD.

Run: ``python benchmarks/bench_profile_gradient.py`` (``--counts 4,8``, ``--repeats R``).
The variables are those of ``examples/optimize_profile.toml``: w0*, β, h_a*, α and the K
coefficients of ``circular_modification`` (bounds ±0.01 mm), n = 4 + K, for each K of
``--counts``. The point: the seed design with coefficients drawn uniformly in ±0.005 mm
(seed 0). The objective: the default one (``optim.objective_value``, ``arclength:softmin``,
32 flank samples) of ``space.design(x)``, x in library units.

- forward: f(x) alone, jitted;
- reverse AD: ``jax.value_and_grad``, jitted (one forward and one backward pass);
- central FD: 2n jitted forward calls, (f(x + h e_i) − f(x − h e_i)) / 2h with h = 1e-6 of
  each variable's box width.

Each steady-state time is the median over ``--repeats`` calls, each at x moved slightly;
the first call (tracing and compilation) is reported apart. The AD gradient is checked
against the FD one: max_i |g_AD,i − g_FD,i| / max_i |g_FD,i| (the FD round-off,
ε|f|/h, is far below it). Printed as a markdown table.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import optim  # noqa: E402
import swgjax  # noqa: E402

BOUNDS = {**optim.DEFAULT_BOUNDS, "pressure_angle_deg": (14.5, 26.0)}  # as examples/optimize_profile.toml


def space(count: int) -> optim.Space:
    return optim.make_space(swgjax.seed_design(), {**BOUNDS, "circular_modification": {"count": count, "bounds": (-0.01, 0.01)}})


def timed(fn, points):
    """(first call s, median of the other calls s, last result)."""
    t = time.perf_counter()
    out = jax.block_until_ready(fn(points[0]))
    first = time.perf_counter() - t
    steady = []
    for x in points[1:]:
        t = time.perf_counter()
        out = jax.block_until_ready(fn(x))
        steady.append(time.perf_counter() - t)
    return first, statistics.median(steady), out


def central_differences(f, x, h):
    g = np.zeros_like(x)
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h[i]
        g[i] = (float(f(x + e)) - float(f(x - e))) / (2 * h[i])
    return g


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", default="4,8,16,32", help="comma-separated K (>= 4)")
    parser.add_argument("--repeats", type=int, default=5, help="steady-state calls per measurement")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} on {os.cpu_count()} CPUs" + ("  (warning: other processes load the CPUs)" if load > 1.0 else ""))
    print("| K | n | forward ms (first s) | reverse AD ms (first s) | AD / forward | central FD ms (2n calls) | FD / AD | max abs(AD − FD) / max abs(FD) |")
    print("|---|---|---|---|---|---|---|---|")
    for count in (int(k) for k in args.counts.split(",")):
        sp = space(count)
        objective = optim.Objective()
        f = jax.jit(lambda x, sp=sp: optim.objective_value(sp.design(x), objective))
        vg = jax.jit(jax.value_and_grad(lambda x, sp=sp: optim.objective_value(sp.design(x), objective)))
        x0 = sp.values(sp.base)
        x0[4:] = np.random.default_rng(0).uniform(-0.005, 0.005, count)
        width = np.asarray(sp.upper) - np.asarray(sp.lower)
        points = [x0 + 1e-7 * width * i for i in range(args.repeats + 1)]
        f_first, f_steady, _ = timed(f, points)
        g_first, g_steady, _ = timed(vg, points)
        fd_times = []
        for x in points[1:3]:
            t = time.perf_counter()
            fd = central_differences(f, x, 1e-6 * width)
            fd_times.append(time.perf_counter() - t)
        fd_steady = statistics.median(fd_times)
        g_last = np.asarray(vg(points[2])[1])
        error = np.max(np.abs(g_last - fd)) / np.max(np.abs(fd))
        print(
            f"| {count} | {sp.size} | {1e3 * f_steady:.1f} ({f_first:.1f}) | {1e3 * g_steady:.1f} ({g_first:.1f}) | "
            f"{g_steady / f_steady:.1f} | {1e3 * fd_steady:.0f} | {fd_steady / g_steady:.1f} | {error:.1e} |"
        )


if __name__ == "__main__":
    main()
