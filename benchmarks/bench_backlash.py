"""Throughput of swgjax.backlash (arclength preset): forward, gradient, vs numpy/scipy.

Run:  python benchmarks/bench_backlash.py               (about 2 min CPU time on 2 cores)
      python benchmarks/bench_backlash.py --designs 200 --repeats 3 --reference-designs 5
      python benchmarks/bench_backlash.py --variants --designs 200   (where gradients cost)

Work: a batch of designs (the seed with w0* and β on a grid inside the valid space) ×
the 36 tooth positions 0 ≤ φ ≤ π/2, both flanks. One (design, tooth) evaluation gives
j₊ and j₋. Every JAX function is ``jit(vmap(...))`` over designs; compile time is the
ahead-of-time ``lower(...).compile()`` time, steady state the median of ``--repeats``
calls of the compiled function (``block_until_ready``). Gradients are of all 36 × 2
clearances per design with respect to (w0*, β, h_a*, α):

* ``jacfwd``: the full Jacobian (36, 2, 4) per design, forward mode (4 tangents);
* ``jacrev``: the same Jacobian, reverse mode (72 cotangents; on ``--jacrev-designs``);
* ``vjp``: the gradient (4,) of one scalar, the sum of the engaged clearances (not the
  whole distribution; a lower bound on the cost of any reverse-mode objective).

The numpy/scipy reference (tests/reference/numpy_backlash.py) runs on the first
``--reference-designs`` designs of the same batch, with its default dense flank
sampling (n_samples=4001) and with n_samples=401. Ratios: JAX steady throughput over the
reference throughput (speed-up), and gradient time over forward time (cost of the
gradient). ``--chunk`` also times forward and jacfwd as ``lax.map`` over vmapped chunks of
designs: on CPU one vmap over all 1,000 designs is slower per evaluation than chunks of a
few hundred (intermediates outgrow the caches).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
METHOD = "arclength"
W0_RANGE = (0.85, 1.15)  # w0*, the seed is 1.0
BETA_RANGE_DEG = (20.0, 40.0)  # β, the seed is 30°; the four-roller limit is 43.9°
VARIABLES = ("deformation", "roller_angle", "addendum", "pressure_angle")


def grid_values(n):
    """(w0*, β) of n designs: a near-square grid over the two ranges, row-major."""
    rows = int(np.ceil(np.sqrt(n)))
    cols = int(np.ceil(n / rows))
    w0, beta = np.meshgrid(np.linspace(*W0_RANGE, rows), np.deg2rad(np.linspace(*BETA_RANGE_DEG, cols)), indexing="ij")
    return w0.ravel()[:n], beta.ravel()[:n]


def batched_design(w0, beta):
    """The seed design with arrays w0*, β (other leaves broadcast); validated concretely."""
    import swgjax

    seed = swgjax.seed_design()
    fields = {f: np.full(w0.shape, float(getattr(seed, f))) for f in swgjax.REAL_FIELDS}
    fields.update(deformation=w0, roller_angle=beta)
    design = dataclasses.replace(seed, **fields)
    bad = swgjax.violations(design)
    if bad:
        raise ValueError(f"benchmark designs are invalid: {bad[:3]}")
    return design


def jax_functions(options=None):
    """name -> function of one design (to be vmapped), for ``swgjax.backlash(design, model=options)``."""
    import jax
    import jax.numpy as jnp

    import swgjax

    def run(design):
        return swgjax.backlash(design, model=options or swgjax.Analytic(METHOD), check=False)

    def forward(design):
        b = run(design)
        return b.j_plus, b.j_minus

    def with_variables(x, design):
        return dataclasses.replace(design, **dict(zip(VARIABLES, x)))

    def clearances(x, design):
        b = run(with_variables(x, design))
        return jnp.stack([b.j_plus, b.j_minus], axis=-1)  # (teeth, 2), NaN off-engagement

    def engaged_sum(x, design):
        b = run(with_variables(x, design))
        return jnp.sum(jnp.where(b.engaged_plus, b.j_plus, 0.0)) + jnp.sum(jnp.where(b.engaged_minus, b.j_minus, 0.0))

    def per_design(transform):
        return lambda design: transform(jnp.stack([getattr(design, v) for v in VARIABLES]), design)

    return {
        "forward": forward,
        "jacfwd": per_design(jax.jacfwd(clearances)),
        "vjp": per_design(jax.grad(engaged_sum)),
        "jacrev": per_design(jax.jacrev(clearances)),
    }


def time_jax(fn, design, repeats, chunk=0):
    """(compile s, steady median s, output) of fn over the batched design.

    chunk=0: ``jit(vmap(fn))``; else ``jit(lax.map(fn, batch_size=chunk))`` (vmapped chunks
    in a loop: smaller intermediates, better cache use on CPU).
    """
    import jax

    batched = jax.vmap(fn) if chunk == 0 else lambda d: jax.lax.map(fn, d, batch_size=chunk)
    t = time.perf_counter()
    compiled = jax.jit(batched).lower(design).compile()
    compile_s = time.perf_counter() - t
    out = jax.block_until_ready(compiled(design))  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(compiled(design))
        times.append(time.perf_counter() - t)
    print(f"    ({len(times)} steady calls: {min(times):.4f} .. {max(times):.4f} s)")
    return compile_s, statistics.median(times), out


def time_reference(w0, beta, n_samples):
    """(seconds, list of (j_plus, j_minus)) of the numpy/scipy reference, design by design."""
    sys.path.insert(0, os.path.join(HERE, "..", "tests"))
    from reference import SEED, backlash, tooth_phis

    results = []
    t = time.perf_counter()
    for a, b in zip(w0, beta):
        params = dict(SEED, deformation=float(a), roller_angle=float(b))
        r = backlash(params, tooth_phis(params), METHOD, n_samples=n_samples)
        results.append((r["j_plus"], r["j_minus"]))
    return time.perf_counter() - t, results


def max_deviation_um(jax_fwd, ref_results):
    """Largest |JAX − reference| over the reference designs' engaged flanks, µm."""
    dev = 0.0
    for i, (rp, rm) in enumerate(ref_results):
        for j_jax, j_ref in ((jax_fwd[0][i], rp), (jax_fwd[1][i], rm)):
            j_jax = np.asarray(j_jax)
            if not np.array_equal(np.isnan(j_jax), np.isnan(j_ref)):
                return float("inf")
            both = ~np.isnan(j_ref)
            dev = max(dev, float(np.max(np.abs(j_jax[both] - j_ref[both]), initial=0.0)) * 1e3)
    return dev


def environment():
    import jax
    import jaxlib

    load = os.getloadavg()
    cpus = os.cpu_count()
    lines = [
        f"python {platform.python_version()}, jax {jax.__version__}, jaxlib {jaxlib.__version__}, numpy {np.__version__}",
        f"devices: {jax.devices()}; CPU count: {cpus}",
        f"load average (1, 5, 15 min): {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}",
    ]
    if load[0] > 0.5 * cpus:
        lines.append(
            f"NOTE: the 1-min load average {load[0]:.1f} on {cpus} CPUs means other processes are "
            "loading the machine; absolute times are inflated (ratios less so)."
        )
    return lines


VARIANTS = {
    "arclength:min (preset)": dict(method="arclength:min"),
    "arclength:min unrolled": dict(method="arclength:min", implicit=False),
    "arclength:tip": dict(method="arclength:tip"),
    "displacement:min": dict(method="displacement:min"),
    "arclength:min flank_samples=16": dict(method="arclength:min", flank_samples=16),
    "arclength:min newton_iterations=3 quadrature_nodes=12": dict(
        method="arclength:min", newton_iterations=3, quadrature_nodes=12
    ),
}
"""Variants timed by ``--variants`` (keyword arguments of ``swgjax.Analytic``): where the gradient's cost goes."""

WORK = {
    "forward": "j+, j-",
    "jacfwd": "full Jacobian d(j+, j-)/d(w0*, β, h_a*, α)",
    "vjp": "grad of one scalar (sum of engaged j)",
    "jacrev": "full Jacobian d(j+, j-)/d(w0*, β, h_a*, α)",
}


def table(rows):
    lines = ["| backend | work (designs×teeth) | compile s | steady s | evals/s | ratio |", "|---|---|---|---|---|---|"]
    lines += [f"| {b} | {w} | {c} | {s} | {rate:,.0f} | {r} |" for b, w, c, s, rate, r in rows]
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=1000, help="batch size (default 1000)")
    parser.add_argument("--repeats", type=int, default=5, help="steady-state repeats, median reported (default 5)")
    parser.add_argument(
        "--reference-designs", type=int, default=10, help="designs run by the numpy/scipy reference (default 10)"
    )
    parser.add_argument(
        "--jacrev-designs", type=int, default=10, help="designs for the (slow) jacrev Jacobian; 0 skips it (default 10)"
    )
    parser.add_argument(
        "--chunk", type=int, default=250, help="also time forward and jacfwd in lax.map chunks of this many designs; 0 skips (default 250)"
    )
    parser.add_argument(
        "--variants", action="store_true", help="instead: forward and jacfwd for method/solver variants (VARIANTS)"
    )
    args = parser.parse_args(argv)
    if args.designs < 1 or args.repeats < 1 or not 1 <= args.reference_designs <= args.designs:
        parser.error("need designs >= 1, repeats >= 1 and 1 <= reference-designs <= designs")
    if not 0 <= args.jacrev_designs <= args.designs:
        parser.error("need 0 <= jacrev-designs <= designs")

    import swgjax

    print("\n".join(environment()))
    w0, beta = grid_values(args.designs)
    design = batched_design(w0, beta)
    teeth = len(swgjax.tooth_angles(design))
    print(
        f"work: {args.designs} designs (w0* {W0_RANGE[0]}..{W0_RANGE[1]}, β {BETA_RANGE_DEG[0]:.0f}..{BETA_RANGE_DEG[1]:.0f}°"
        f" grid) × {teeth} teeth; swgjax.backlash defaults ({swgjax.Analytic(METHOD)}); "
        f"steady = median of {args.repeats}"
    )
    if args.variants:
        rows = []
        for label, options in VARIANTS.items():
            fns = jax_functions(swgjax.Analytic(**options))
            (fc, fs, _), (gc, gs, _) = (time_jax(fns[k], design, args.repeats) for k in ("forward", "jacfwd"))
            n = args.designs * teeth
            rows.append((label + " forward", f"{args.designs}×{teeth}", f"{fc:.1f}", f"{fs:.4f}", n / fs, "1 (base)"))
            rows.append((label + " jacfwd", f"{args.designs}×{teeth}", f"{gc:.1f}", f"{gs:.4f}", n / gs, f"{gs / fs:.2f}× forward"))
            print(f"  {label}: forward {fs:.4f} s, jacfwd {gs:.4f} s")
        print("\n" + table(rows))
        return

    rows, results = [], {}
    for name, fn in jax_functions().items():
        n = args.jacrev_designs if name == "jacrev" else args.designs
        if n == 0:
            continue
        subset = design if n == args.designs else batched_design(w0[:n], beta[:n])
        compile_s, steady_s, out = time_jax(fn, subset, args.repeats)
        rate = n * teeth / steady_s
        results[name] = (compile_s, steady_s, rate, out)
        finite = np.isfinite(np.asarray(out if name != "forward" else out[0])).mean()
        print(f"  {name} ({n} designs): compile {compile_s:.1f} s, steady {steady_s:.4f} s, finite fraction {finite:.3f}")
        ratio = "1 (base)" if name == "forward" else f"{results['forward'][2] / rate:.2f}× forward (per eval)"
        rows.append((f"JAX {name}", f"{n}×{teeth}, {WORK[name]}", f"{compile_s:.1f}", f"{steady_s:.4f}", rate, ratio))

    if args.chunk:
        chunked = {}
        for name in ("forward", "jacfwd"):
            compile_s, steady_s, _ = time_jax(jax_functions()[name], design, args.repeats, args.chunk)
            chunked[name] = args.designs * teeth / steady_s
            print(f"  {name} (lax.map chunks of {args.chunk}): compile {compile_s:.1f} s, steady {steady_s:.4f} s")
            ratio = "1 (base, chunked)" if name == "forward" else f"{chunked['forward'] / chunked[name]:.2f}× chunked forward"
            rows.append((f"JAX {name}, chunks of {args.chunk}", f"{args.designs}×{teeth}, {WORK[name]}", f"{compile_s:.1f}", f"{steady_s:.4f}", chunked[name], ratio))
    best = max([results["forward"][2]] + ([chunked["forward"]] if args.chunk else []))

    n_ref = args.reference_designs
    for n_samples in (4001, 401):
        ref_s, ref_out = time_reference(w0[:n_ref], beta[:n_ref], n_samples)
        ref_rate = n_ref * teeth / ref_s
        dev = max_deviation_um(results["forward"][3], ref_out)
        rows.append(
            (
                f"numpy/scipy reference, n_samples={n_samples}",
                f"{n_ref}×{teeth}, j+, j- (max abs JAX−ref {dev:.1g} µm)",
                "-",
                f"{ref_s:.3f}",
                ref_rate,
                f"JAX forward {results['forward'][2] / ref_rate:,.0f}× (best {best / ref_rate:,.0f}×), jacfwd {results['jacfwd'][2] / ref_rate:,.0f}× its rate",
            )
        )

    print("\n" + table(rows))
    print(
        f"\ngradient of the whole distribution: jacfwd costs {results['forward'][2] / results['jacfwd'][2]:.2f}× the "
        "forward pass (goal ≤ 5×)"
        + (f", jacrev {results['forward'][2] / results['jacrev'][2]:.0f}×" if "jacrev" in results else "")
    )
    print("evals/s = (design, tooth) evaluations per second, steady state, both flanks per evaluation.")


if __name__ == "__main__":
    main()
