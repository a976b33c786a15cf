"""Throughput of swgjax.tolerance_study: 1 device, 2 forced host devices, 2 processes.

Run:  python benchmarks/bench_tolerance.py                    (≈ 3 min on 2 cores)
      python benchmarks/bench_tolerance.py --samples 500 --method displacement:tip   (≈ 1 min)
      python benchmarks/bench_tolerance.py --only 1dev,2proc --json tolerance.json

Throughput is (samples × WG angles × teeth) / s: every sample judges every FS tooth at
every wave-generator angle of the full mesh cycle (z_f/G revolutions of z_b·N angles,
N = ``positions``; 70 × 568 = 39,760 angles for the seed at N = 4), read from the result's
``cycle``, or given by ``--wg-angles``; ``--study-option KEY=VALUE`` (VALUE as JSON) passes
further keywords to the study (e.g. ``--study-option positions=8`` or
``--study-option linearize='"all"'``).

Each configuration runs in fresh processes (XLA_FLAGS and the distributed runtime must be
set before JAX starts): "1dev" one process with one CPU device, "2dev" one process with
XLA_FLAGS=--xla_force_host_platform_device_count=2, "2proc" two processes of one device
each, joined by swgjax.initialize_distributed on 127.0.0.1 (process 0's timings are the
job's: the processes wait for each other at every chunk). In each process the first call
(seed 0) compiles and runs, the next ones (seeds 1..R, same shapes) only run: steady = the
fastest of those R calls (``--repeats R``, default 3), compile = first − steady. Each
configuration runs twice with one persistent compilation cache directory: "cold" (empty) and
"warm" (filled by the cold run; in a multi-process CPU run only process 0 reads it, see
docs/sweep.md). CPU time is that of the fastest steady call, summed over the processes; "per
CPU-s" is the throughput per CPU second, the figure a loaded machine distorts least. Startup
is launch → ready to call the study (Python, import, join).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time

CONFIGS = {"1dev": (1, 1), "2dev": (1, 2), "2proc": (2, 1)}
"""name -> (processes, devices per process)."""


def child(args) -> None:
    """One process of a configuration; prints one JSON line."""
    ready_from = args.launched
    import swgjax  # no JAX computation at import: joining comes first

    swgjax.enable_compile_cache()  # $SWGJAX_CACHE_DIR, as the CLI
    if args.coordinator:
        swgjax.initialize_distributed(args.coordinator, args.num_processes, args.process_id)
    import jax

    design = swgjax.seed_design()
    tol = swgjax.Tolerances(w0=0.002, pitch_flex=0.002)
    kw = dict(model=swgjax.Analytic(args.method), **dict(_option(o) for o in args.study_option))
    startup = time.time() - ready_from
    t = time.perf_counter()
    swgjax.tolerance_study(design, tol, args.samples, seed=0, **kw)
    first = time.perf_counter() - t
    steady = cpu = float("inf")
    for seed in range(1, args.repeats + 1):  # the fastest of the steady calls (a shared machine)
        t, c = time.perf_counter(), time.process_time()
        r = swgjax.tolerance_study(design, tol, args.samples, seed=seed, **kw)
        wall, used = time.perf_counter() - t, time.process_time() - c
        steady, cpu = (wall, used) if wall < steady else (steady, cpu)
    teeth = design.z_flex
    angles = args.wg_angles or r.cycle.revolutions * r.cycle.angles_per_revolution  # the full mesh cycle
    out = dict(
        process=jax.process_index(),
        processes=jax.process_count(),
        devices=jax.device_count(),
        samples=args.samples,
        valid=int(r.valid.sum()),
        teeth=teeth,
        angles=angles,
        startup=startup,
        first=first,
        steady=steady,
        cpu=cpu,
    )
    print(json.dumps(out), flush=True)
    if args.coordinator:
        jax.distributed.shutdown()


def _option(text: str):
    key, sep, value = text.partition("=")
    if not sep:
        sys.exit(f"--study-option {text!r}: allowed is KEY=VALUE (VALUE as JSON)")
    return key, json.loads(value)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spawn(name: str, cache: str, args) -> dict:
    """Run configuration ``name`` once; process 0's timings, CPU summed over the processes."""
    processes, devices = CONFIGS[name]
    env = dict(os.environ, JAX_PLATFORMS="cpu", SWGJAX_CACHE_DIR=cache)
    env.pop("XLA_FLAGS", None)
    if devices > 1:
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    base = [sys.executable, os.path.abspath(__file__), "--child", "--samples", str(args.samples), "--method", args.method, "--repeats", str(args.repeats)]
    base += [f"--study-option={o}" for o in args.study_option] + (["--wg-angles", str(args.wg_angles)] if args.wg_angles else [])
    port = _free_port()
    procs = []
    for i in range(processes):
        cmd = base + ["--launched", repr(time.time())]
        if processes > 1:
            cmd += ["--coordinator", f"127.0.0.1:{port}", "--num-processes", str(processes), "--process-id", str(i)]
        procs.append(subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    rows = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=3600)
        if p.returncode != 0:
            sys.exit(f"{name}: a process exited {p.returncode}:\n{stderr[-3000:]}")
        rows.append(json.loads(next(line for line in reversed(stdout.splitlines()) if line.startswith("{"))))
    zero = next(r for r in rows if r["process"] == 0)
    return dict(zero, cpu=sum(r["cpu"] for r in rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=2000, help="Monte Carlo samples per call (default 2000)")
    ap.add_argument("--repeats", type=int, default=3, help="steady calls per process, each with another seed; the fastest counts (default 3)")
    ap.add_argument("--method", default="arclength", help="backlash method (default arclength, the CLI's)")
    ap.add_argument("--only", default=",".join(CONFIGS), help=f"configurations, comma-separated, of {', '.join(CONFIGS)}")
    ap.add_argument("--wg-angles", type=int, default=0, help="WG angles per sample (default: read from the result)")
    ap.add_argument("--study-option", action="append", default=[], metavar="KEY=VALUE", help="a further keyword of tolerance_study (VALUE as JSON)")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--launched", type=float, default=0.0, help=argparse.SUPPRESS)
    ap.add_argument("--coordinator", help=argparse.SUPPRESS)
    ap.add_argument("--num-processes", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--process-id", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args)
    names = [n for n in args.only.split(",") if n]
    unknown = [n for n in names if n not in CONFIGS]
    if unknown:
        sys.exit(f"--only {args.only!r}: unknown {unknown}: allowed are {', '.join(CONFIGS)}")
    print(f"# swgjax.tolerance_study benchmark ({os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at start)")
    print(f"\n{args.samples} samples per call, method {args.method}, seed design, sigma w0 = 2 um, pitch_flex = 2 um\n")
    print("| configuration | cache | startup [s] | first call [s] | compile [s] | steady [s] | samples/s | (sample, WG angle, tooth)/s | speed-up | steady CPU [s] | per CPU-s | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows, reference = [], None
    for name in names:
        cache = tempfile.mkdtemp(prefix=f"swgjax-bench-tolerance-{name}-")  # empty: the cold run fills it
        for kind in ("cold", "warm"):
            r = spawn(name, cache, args)
            rate = r["samples"] * r["angles"] * r["teeth"] / r["steady"]
            reference = reference or rate
            per = r["devices"] // r["processes"]
            label = f"{name}: {r['processes']} process{'es' if r['processes'] > 1 else ''} × {per} device{'s' if per > 1 else ''}"
            print(
                f"| {label} | {kind} | {r['startup']:.1f} | {r['first']:.2f} | {max(r['first'] - r['steady'], 0.0):.2f} | {r['steady']:.2f} | "
                f"{r['samples'] / r['steady']:,.0f} | {rate:,.0f} | {rate / reference:.2f}x | {r['cpu']:.2f} | {rate * r['steady'] / r['cpu']:,.0f} | "
                f"{os.getloadavg()[0]:.1f} |",
                flush=True,
            )
            rows.append(dict(r, config=name, cache=kind, rate=rate, load=os.getloadavg()[0]))
        shutil.rmtree(cache, ignore_errors=True)
    print(f"\nWG angles per sample: {rows[0]['angles']} ({'given' if args.wg_angles else 'from the result'}); teeth: {rows[0]['teeth']}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
