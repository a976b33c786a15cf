"""Cold and warm start of the swgjax commands with the persistent compilation cache.

Run:  python benchmarks/bench_startup.py                   (all commands: ≈ 6 min on 2 cores at load 4,
                                                          ≈ 8 min with --baseline; twice that at load 8)
      python benchmarks/bench_startup.py --only compare,fem
      python benchmarks/bench_startup.py --json startup.json --baseline

Every command runs as a subprocess (stdout discarded). "cold" is the first run with a
fresh, empty cache directory (SWGJAX_CACHE_DIR, one per command), "warm" the next run
with the same directory. The goal is warm ≤ 0.25 × cold. ``--baseline`` adds a run with
``SWGJAX_CACHE_DIR=off`` (what every run cost before the cache; the cold run on top of it
pays for writing the cache).

The commands run with ``JAX_LOG_COMPILES=1``; their stderr is parsed for the time JAX
spent tracing, lowering (jaxpr → MLIR) and in XLA compilation (a cache hit still logs an
"XLA compilation", i.e. loading the executable), and for the number of compilations and
persistent cache hits. The sums can overlap: a program compiled while another function is
being traced (e.g. eager work on first use under ``jit``) counts in both, so "rest" can
come out too small. What the cache cannot save in a warm run is everything but the XLA
time: Python start and ``import swgjax``, tracing and lowering, and the computation itself.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PYTHON = sys.executable
SWGJAX = [PYTHON, "-m", "swgjax"]
GOAL = 0.25

SWEEP_CONFIG = """\
[variables]
deformation = [0.8, 1.3]
pressure_angle_deg = [15.0, 25.0]
[sweep]
sampler = "sobol"
count = 4096
"""

MODULES_PROBE = (
    "import sys, json, swgjax; "
    "print(json.dumps({m: m in sys.modules for m in ('matplotlib', 'scipy.sparse', 'scipy', 'optax')}))"
)


def commands(work: Path) -> dict[str, list[str]]:
    (work / "sweep.toml").write_text(SWEEP_CONFIG)
    return {
        "import": [PYTHON, "-c", "import swgjax"],
        "compare": SWGJAX + ["compare"],
        "fem": SWGJAX + ["fem", "--quiet"],
        "optimize": SWGJAX + ["optimize", "--quiet"],
        "sweep": SWGJAX + ["sweep", "--config", str(work / "sweep.toml"), "--out", str(work / "sweep_out"), "--quiet"],
    }


_FINISHED = re.compile(r"Finished (tracing|jaxpr to MLIR module conversion|XLA compilation) .*? in ([0-9.]+) sec")
_KIND = {"tracing": "trace", "jaxpr to MLIR module conversion": "lower", "XLA compilation": "compile"}


def parse_log(text: str) -> dict:
    """Seconds of tracing/lowering/XLA compilation, compilations and cache hits in a JAX log."""
    out = {"trace": 0.0, "lower": 0.0, "compile": 0.0, "compilations": 0, "hits": 0}
    for line in text.splitlines():
        m = _FINISHED.search(line)
        if m:
            kind = _KIND[m.group(1)]
            out[kind] += float(m.group(2))
            out["compilations"] += kind == "compile"
        elif "Persistent compilation cache hit" in line:
            out["hits"] += 1
    return out


def run(argv, cache: str, cwd: Path, log: Path | None = None) -> dict:
    env = dict(os.environ, SWGJAX_CACHE_DIR=cache, JAX_LOG_COMPILES="1")
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    t = time.perf_counter()
    p = subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    if log is not None:
        log.write_text(p.stderr)
    if p.returncode != 0:
        sys.exit(f"{' '.join(argv)} failed ({p.returncode}):\n{p.stderr[-3000:]}")
    return {"wall": wall, **parse_log(p.stderr)}


def files_in(directory: Path) -> tuple[int, int]:
    files = [f for f in directory.iterdir() if f.is_file()] if directory.exists() else []
    return len(files), sum(f.stat().st_size for f in files)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated subset of: import,compare,fem,optimize,sweep")
    ap.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    ap.add_argument("--baseline", action="store_true", help="also time each command with the cache off")
    ap.add_argument("--logs", metavar="DIR", help="keep each run's stderr (the JAX compile log) as DIR/COMMAND-RUN.log")
    ap.add_argument("--warm-runs", type=int, default=1, metavar="N", help="warm runs per command (min reported)")
    args = ap.parse_args()

    load = os.getloadavg()
    cpus = os.cpu_count() or 1
    print(f"python {sys.version.split()[0]}, {cpus} CPUs, load average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}")
    if load[0] > 0.5 * cpus:
        print(f"NOTE: load average {load[0]:.1f} on {cpus} CPUs: other processes inflate the absolute times.")

    with tempfile.TemporaryDirectory(prefix="swgjax-bench-startup-") as tmp:
        work = Path(tmp)
        cmds = commands(work)
        names = args.only.split(",") if args.only else list(cmds)
        unknown = set(names) - set(cmds)
        if unknown:
            sys.exit(f"--only: unknown {', '.join(sorted(unknown))}; allowed are {', '.join(cmds)}")

        probe = subprocess.run([PYTHON, "-c", MODULES_PROBE], capture_output=True, text=True, check=True)
        modules = json.loads(probe.stdout.strip().splitlines()[-1])
        print("after `import swgjax`, in sys.modules: " + ", ".join(f"{m} {'yes' if v else 'no'}" for m, v in modules.items()))

        logs = Path(args.logs) if args.logs else None
        if logs:
            logs.mkdir(parents=True, exist_ok=True)

        def log(name, kind):
            return logs / f"{name}-{kind}.log" if logs else None

        results = {}
        for name in names:
            cache = work / f"cache-{name}"
            row = {"argv": [Path(a).name if a == PYTHON else a for a in cmds[name]]}
            if args.baseline:
                row["off"] = run(cmds[name], "off", work, log(name, "off"))
            row["cold"] = run(cmds[name], str(cache), work, log(name, "cold"))
            row["files"], row["bytes"] = files_in(cache)
            warm = [run(cmds[name], str(cache), work, log(name, f"warm{k}")) for k in range(max(args.warm_runs, 1))]
            row["warm"] = min(warm, key=lambda r: r["wall"])
            row["ratio"] = row["warm"]["wall"] / row["cold"]["wall"]
            results[name] = row
            print(f"  {name}: cold {row['cold']['wall']:.1f} s, warm {row['warm']['wall']:.1f} s", flush=True)

    print()
    head = "| command | " + ("no cache [s] | " if args.baseline else "") + "cold [s] | warm [s] | warm/cold | goal ≤ 0.25 |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for name, r in results.items():
        off = f"{r['off']['wall']:.1f} | " if args.baseline else ""
        ok = "n/a (nothing compiled)" if not r["cold"]["compilations"] else "yes" if r["ratio"] <= GOAL else "no"
        print(f"| {name} | {off}{r['cold']['wall']:.1f} | {r['warm']['wall']:.1f} | {r['ratio']:.2f} | {ok} |")

    print()
    print("JAX time inside each run (from JAX_LOG_COMPILES): tracing + lowering + XLA compile (a hit = loading), s")
    print("| command | run | trace | lower | XLA compile/load | compilations | cache hits | rest (Python, import, compute) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in results.items():
        for kind in ("off", "cold", "warm"):
            if kind in r:
                x = r[kind]
                rest = x["wall"] - x["trace"] - x["lower"] - x["compile"]
                print(
                    f"| {name} | {kind} | {x['trace']:.1f} | {x['lower']:.1f} | {x['compile']:.1f} | "
                    f"{x['compilations']} | {x['hits']} | {rest:.1f} |"
                )
    print()
    print("cache size: " + ", ".join(f"{n} {r['files']} files {r['bytes'] / 1e6:.1f} MB" for n, r in results.items()))

    if args.json:
        payload = {"load_average": load, "cpus": cpus, "modules_after_import": modules, "goal": GOAL, "results": results}
        Path(args.json).write_text(json.dumps(payload, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
