"""Cost of the FE gradient: forward solve vs forward + adjoint vs finite differences.

Run: ``python benchmarks/bench_fem_gradient.py`` (``--quick``: linear model and the
coarse mesh only). The seed design, the FE backlash ``swgjax.backlash`` with ``swgjax.FE`` with the default
support (rollers), a scalar of all per-tooth clearances (the sum of squares of the
engaged ``j₊``), and its gradient with respect to every real design field (9):

- concrete: ``swgjax.backlash`` with ``swgjax.FE`` of a concrete design (Newton driven from Python, no
  callbacks), the scalar taken outside;
- forward: the value alone under ``jax.jit`` (the traced Newton program, post-processing);
- forward + adjoint: ``jax.value_and_grad`` (Newton, one transposed solve, the VJP of the
  residual and of the post-processing);
- finite differences: 2 × 9 forward evaluations (central differences).

Each steady-state time is the median over ``--repeats`` calls, each on a design moved
slightly (so no factorization or result is reused); the first call (tracing and
compilation) is reported apart. Printed as a markdown table.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import jax
import jax.numpy as jnp

jax.config.update("jax_enable_x64", True)

import swgjax  # noqa: E402
from swgjax import fem  # noqa: E402


def scalar(options):
    def f(design):
        b = swgjax.backlash(design, model=options)
        return jnp.sum(jnp.where(b.engaged_plus, b.j_plus, 0.0) ** 2)

    return f


def timed(fn, designs):
    t = time.perf_counter()
    jax.block_until_ready(fn(designs[0]))
    first = time.perf_counter() - t
    steady = []
    for d in designs[1:]:
        t = time.perf_counter()
        jax.block_until_ready(fn(d))
        steady.append(time.perf_counter() - t)
    return first, statistics.median(steady)


def finite_differences(f, design, h=1e-6):
    out = {}
    for name in swgjax.REAL_FIELDS:
        v = getattr(design, name)
        out[name] = (f(dataclasses.replace(design, **{name: v + h})) - f(dataclasses.replace(design, **{name: v - h}))) / (2 * h)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="linear model, coarse mesh")
    parser.add_argument("--repeats", type=int, default=3, help="steady-state calls per measurement")
    args = parser.parse_args(argv)
    seed = swgjax.seed_design()
    designs = [dataclasses.replace(seed, addendum=seed.addendum + 1e-4 * i) for i in range(args.repeats + 1)]
    cases = [("coarse", False)] if args.quick else [("default", True), ("default", False), ("fine", True)]
    print(
        "| mesh | model | unknowns | concrete s (first) | forward s (first) | forward + adjoint s (first) | "
        "(fwd + adjoint) / fwd | FD gradient s | FD / (fwd + adjoint) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for level, nonlinear in cases:
        options = swgjax.FE(resolution=level, nonlinear=nonlinear, masked=False)
        f = jax.jit(scalar(options))
        vg = jax.jit(jax.value_and_grad(scalar(options)))
        c_first, c_steady = timed(scalar(options), designs)
        f_first, f_steady = timed(f, designs)
        g_first, g_steady = timed(vg, designs)
        t = time.perf_counter()
        finite_differences(lambda d: float(f(d)), designs[-1])
        fd = time.perf_counter() - t
        n = fem.topology(seed.z_flex, seed.z_circular, seed.wave_generator, options.mesh_resolution, "rollers")[1].n
        model = "nonlinear" if nonlinear else "linear"
        print(
            f"| {level} | {model} | {n} | {c_steady:.2f} ({c_first:.1f}) | {f_steady:.2f} ({f_first:.1f}) | "
            f"{g_steady:.2f} ({g_first:.1f}) | "
            f"{g_steady / f_steady:.2f} | {fd:.1f} | {fd / g_steady:.1f} |"
        )


if __name__ == "__main__":
    main()
