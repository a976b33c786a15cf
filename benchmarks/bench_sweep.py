"""Throughput of swgjax.sweep: batch size, chunk size, device count, method, vs numpy/scipy.

Run:  python benchmarks/bench_sweep.py            (full, about 10 min on 2 cores)
      python benchmarks/bench_sweep.py --quick    (smaller sizes, about 3 min)
      python benchmarks/bench_sweep.py --scale-only   (just the 100k-design target)

Throughput is designs per second and (design, tooth) evaluations per second, steady state
(the compiled chunk function already cached); compile time is reported separately as
(first call) − (steady call). Device counts run in subprocesses because XLA_FLAGS
(--xla_force_host_platform_device_count) must be set before JAX initialises. The numpy/
scipy reference (tests/reference) runs on a small subset of the same designs.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
BOUNDS = {"deformation": (0.8, 1.3), "addendum": (0.6, 1.2), "pressure_angle": (0.26, 0.45), "roller_angle": (0.17, 0.70)}


def designs(n, seed=0):
    import swgjax

    return swgjax.sample(BOUNDS, n, "random", seed=seed)


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def run_pair(n, chunk, method="arclength", devices=None):
    """(first-call seconds, steady seconds, result) for a sweep of n designs."""
    import swgjax

    v = designs(n)
    first, _ = timed(lambda: swgjax.sweep(v, chunk_size=chunk, devices=devices, model=swgjax.Analytic(method)))
    steady, r = timed(lambda: swgjax.sweep(designs(n, seed=1), chunk_size=chunk, devices=devices, model=swgjax.Analytic(method)))
    return first, steady, r


def row(label, n, first, steady, teeth=36):
    compile_s = max(first - steady, 0.0)
    return f"| {label} | {n} | {compile_s:.1f} | {steady:.3f} | {n / steady:,.0f} | {n * teeth / steady:,.0f} |"


HEADER = "| case | designs | compile [s] | steady [s] | designs/s | (design, tooth)/s |\n|---|---|---|---|---|---|"


def child(args) -> None:
    """Runs inside a subprocess with its own device count; prints one JSON line."""
    import jax

    if args.cpu_devices:
        jax.config.update("jax_num_cpu_devices", args.cpu_devices)
    import swgjax

    n, chunk = args.n, args.chunk
    v = designs(n)
    t0, c0 = time.perf_counter(), time.process_time()
    r = swgjax.sweep(v, chunk_size=chunk, model=swgjax.Analytic("arclength"))
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = dict(devices=jax.device_count(), n=n, chunk=chunk, total=total, cpu=cpu, valid=int(r.valid.sum()))
    if args.steady:
        steady, _ = timed(lambda: swgjax.sweep(designs(n, seed=1), chunk_size=chunk, model=swgjax.Analytic("arclength")))
        out["steady"] = steady
    out["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    print(json.dumps(out))


def spawn(n, chunk, *, xla_devices=None, cpu_devices=None, steady=True) -> dict:
    env = dict(os.environ)
    if xla_devices:
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={xla_devices}"
    cmd = [sys.executable, __file__, "--child", "--n", str(n), "--chunk", str(chunk)]
    if cpu_devices:
        cmd += ["--cpu-devices", str(cpu_devices)]
    if steady:
        cmd.append("--steady")
    t = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["process_wall"] = time.perf_counter() - t  # including Python + JAX start-up
    return out


def reference_throughput(n: int) -> float:
    """Designs/s of the numpy/scipy reference loop (arclength preset, 36 teeth)."""
    sys.path.insert(0, os.path.join(HERE, "..", "tests"))
    from reference import SEED
    from reference import backlash as ref_backlash
    from reference import tooth_phis

    v = designs(n, seed=1)
    t = time.perf_counter()
    for i in range(n):
        p = dict(SEED, **{k: float(x[i]) for k, x in v.items()})
        ref_backlash(p, tooth_phis(p), "arclength")
    return n / (time.perf_counter() - t)


def scale(n=100_000, chunk=4096) -> None:
    print(f"\n## Scale target: {n:,} designs x 36 teeth, arclength preset, summaries only\n")
    print("CPU time is that of the sweep process (all threads); on a shared machine, CPU / devices")
    print("is the wall time the sweep needs when its cores are free.\n")
    print("| devices | sweep wall incl. compile [s] | sweep CPU [s] | CPU / devices [s] | process wall [s] | peak RSS [GB] | load avg |")
    print("|---|---|---|---|---|---|---|")
    for d in (2, 1):
        r = spawn(n, chunk, cpu_devices=d, steady=False)
        print(
            f"| {d} (jax_num_cpu_devices) | {r['total']:.1f} | {r['cpu']:.1f} | {r['cpu'] / d:.1f} | "
            f"{r['process_wall']:.1f} | {r['peak_rss_gb']:.2f} | {os.getloadavg()[0]:.1f} |",
            flush=True,
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--scale-only", action="store_true")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--chunk", type=int, default=4096, help=argparse.SUPPRESS)
    ap.add_argument("--cpu-devices", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--steady", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args)
    print(f"# swgjax.sweep benchmark ({os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at start)")
    if args.scale_only:
        return scale()

    import jax

    print(f"\nJAX {jax.__version__}, {jax.device_count()} device(s) in this process\n")
    print("## Batch size (arclength, chunk 4096, 1 device)\n")
    print(HEADER)
    sizes = [1, 10, 100, 1000, 10_000] + ([] if args.quick else [100_000])
    for n in sizes:
        if n == 100_000:  # same chunk shape as 10,000: already compiled, one steady run
            steady, _ = timed(lambda: __import__("swgjax").sweep(designs(n), chunk_size=4096))
            print(row("batch", n, steady, steady), flush=True)
            continue
        first, steady, _ = run_pair(n, 4096)
        print(row("batch", n, first, steady), flush=True)

    n = 4096 if args.quick else 16_384
    print(f"\n## Chunk size (arclength, {n} designs, 1 device)\n")
    print(HEADER)
    for chunk in (256, 1024, 4096, 16_384):
        first, steady, _ = run_pair(n, chunk)
        print(row(f"chunk {chunk}", n, first, steady), flush=True)

    n = 2048 if args.quick else 4096
    print(f"\n## Where the time goes: method (chunk {n}, {n} designs, 1 device)\n")
    print(HEADER)
    for method in ("arclength", "arclength:tip", "linear:min", "linear:tip", "arclength:softmin"):
        first, steady, _ = run_pair(n, n, method)
        print(row(method, n, first, steady), flush=True)

    n = 4096 if args.quick else 16_384
    print(f"\n## Device count (forced host devices, arclength, {n} designs, chunk 4096; each in a subprocess)\n")
    print("| devices | compile [s] | steady [s] | designs/s | speed-up |\n|---|---|---|---|---|")
    base = None
    for d in (1, 2, 4):
        r = spawn(n, 4096, xla_devices=d)
        base = base or r["steady"]
        print(f"| {d} | {max(r['total'] - r['steady'], 0):.1f} | {r['steady']:.2f} | {n / r['steady']:,.0f} | {base / r['steady']:.2f}x |", flush=True)

    m = 2 if args.quick else 4
    ref = reference_throughput(m)
    _, steady, _ = run_pair(4096, 4096)
    print(f"\n## numpy/scipy reference loop (tests/reference, arclength, {m} designs x 36 teeth)\n")
    print(f"reference: {ref:.3f} designs/s; sweep (1 device, chunk 4096): {4096 / steady:,.0f} designs/s; ratio {4096 / steady / ref:,.0f}x")

    if not args.quick:
        scale()


if __name__ == "__main__":
    main()
