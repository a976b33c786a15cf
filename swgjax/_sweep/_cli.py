"""``swgjax sweep`` and ``swgjax tolerance``: design-space sweeps and tolerance Monte Carlo.

``swgjax sweep --config FILE.toml --out DIR``; the config has the tables

    design = "base.toml"        # optional base design file (relative to the config),
    [design]                    # ... or its keys inline (TOML design keys); default seed
    [variables]                 # swept variables, TOML design keys: [low, high]
    deformation = [0.8, 1.3]
    pressure_angle_deg = [15.0, 25.0]
    [sweep]                     # all optional
    sampler = "sobol"           # grid | random | sobol | lhs
    count = 1024                # points per axis for grid, else designs
    seed = 0
    method = "arclength"
    chunk_size = 4096
    flank_samples = 32
    per_tooth = false
    [metrics]                   # optional: name = "module:callable", fn(design, backlash)
    uniformity = "mypackage.metrics:uniformity"
    [plots]                     # optional
    heatmaps = [["deformation", "pressure_angle_deg"]]   # default: first two variables
    uniformity = "uniformity"   # summary field for the Pareto plot (default: first metric, else spread_plus)
"""

from __future__ import annotations

import importlib
import math
import os
import sys
from pathlib import Path

import jax
import numpy as np

from .._cli_common import add_design_argument, design_from_args, write_json
from .._io import design_from_dict, design_to_dict, field_of_key, from_file_units, load_design, read_toml, to_file_units
from .._options import Options
from ._figures import heatmap_figure, pareto_figure, tolerance_figure
from ._run import sweep
from ._sampling import sample
from ._tolerance import Tolerances, tolerance_study

UM = 1e3
_TABLES = {
    "design": None,
    "variables": None,
    "sweep": {"sampler", "count", "seed", "method", "chunk_size", "flank_samples", "per_tooth"},
    "metrics": None,
    "plots": {"heatmaps", "uniformity"},
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="backlash summaries over a sampled design space",
        description="Evaluate backlash summaries over the design space of --config; write arrays and plots to --out.",
    )
    p.add_argument("--config", required=True, metavar="FILE.toml", help="variables, bounds, sampler, count, metrics")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    _common(p)
    p.set_defaults(func=run_sweep)

    t = subparsers.add_parser(
        "tolerance",
        help="Monte Carlo of min clearance and interference probability under tolerances",
        description="Normal deviations of w0, tooth thickness, pitch and beta around a design.",
    )
    add_design_argument(t)
    t.add_argument("--samples", type=int, default=1000, metavar="N", help="Monte Carlo samples (default 1000)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--method", default="arclength", help="backlash method (default arclength)")
    t.add_argument("--confidence", type=float, default=0.95, help="interval level (default 0.95)")
    t.add_argument("--sigma-w0", type=float, default=0.0, metavar="MM", help="sigma of the WG deformation w0, mm")
    t.add_argument("--sigma-thickness-flex", type=float, default=0.0, metavar="MM", help="sigma of the FS tooth thickness, mm")
    t.add_argument("--sigma-space-circular", type=float, default=0.0, metavar="MM", help="sigma of the CS space width, mm")
    t.add_argument("--sigma-pitch-flex", type=float, default=0.0, metavar="MM", help="sigma of each FS tooth's pitch deviation, mm")
    t.add_argument("--sigma-pitch-circular", type=float, default=0.0, metavar="MM", help="sigma of each CS space's pitch deviation, mm")
    t.add_argument("--sigma-roller-angle-deg", type=float, default=0.0, metavar="DEG", help="sigma of beta, deg")
    t.add_argument("--out", metavar="DIR", help="write tolerance.npz, tolerance.json and tolerance.png here")
    _common(t)
    t.set_defaults(func=run_tolerance)


def _common(p) -> None:
    p.add_argument("--cpu-devices", type=int, metavar="N", help="expose N CPU devices to shard over (e.g. one per core)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _set_cpu_devices(n) -> None:
    """Make ``n`` CPU devices visible: XLA reads the device count once, when JAX starts
    (``import swgjax`` already starts it), so the command re-executes itself with
    ``XLA_FLAGS=--xla_force_host_platform_device_count=n`` unless that is already so."""
    if n is None:
        return
    if n < 1:
        raise ValueError(f"--cpu-devices={n} is invalid: allowed is an integer >= 1")
    if jax.default_backend() == "cpu" and jax.device_count() == n:
        return
    if os.environ.get(_REEXEC) or jax.default_backend() != "cpu":
        raise ValueError(f"--cpu-devices={n} cannot be applied: JAX sees {jax.device_count()} {jax.default_backend()} device(s)")
    flags = os.environ.get("XLA_FLAGS", "")
    env = dict(os.environ, XLA_FLAGS=f"{flags} --xla_force_host_platform_device_count={n}".strip(), **{_REEXEC: "1"})
    os.execve(sys.executable, [sys.executable, "-m", "swgjax", *sys.argv[1:]], env)


_REEXEC = "SWGJAX_CPU_DEVICES_SET"


def _callable(spec: str):
    module, sep, name = spec.partition(":")
    if not sep:
        raise ValueError(f"metric {spec!r} is invalid: allowed is 'module:callable'")
    fn = getattr(importlib.import_module(module), name, None)
    if not callable(fn):
        raise ValueError(f"metric {spec!r}: {module} has no callable {name!r}")
    return fn


def load_config(path) -> dict:
    """Parse and check a sweep config; returns the arguments of sample/sweep and plots."""
    path = Path(path)
    cfg = read_toml(path)
    unknown = set(cfg) - set(_TABLES)
    if unknown:
        raise ValueError(f"{path}: unknown table(s) {sorted(unknown)}: allowed are {', '.join(_TABLES)}")
    for table, keys in _TABLES.items():
        extra = keys and set(cfg.get(table, {})) - keys
        if extra:
            raise ValueError(f"{path}: unknown key(s) {sorted(extra)} in [{table}]: allowed are {', '.join(sorted(keys))}")
    design = cfg.get("design", {})
    base = load_design(path.parent / design) if isinstance(design, str) else design_from_dict(design)
    variables = cfg.get("variables", {})
    bounds = {}
    for key, pair in variables.items():
        try:
            field = field_of_key(key, real=True)
        except ValueError as e:
            raise ValueError(f"{path}: [variables] {e}") from None
        if not isinstance(pair, list) or len(pair) != 2:
            raise ValueError(f"{path}: [variables] {key} = {pair!r} is invalid: allowed is [low, high]")
        bounds[field] = tuple(from_file_units(field, v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v for v in pair)
    s = cfg.get("sweep", {})
    metrics = {name: _callable(spec) for name, spec in cfg.get("metrics", {}).items()}
    plots = cfg.get("plots", {})
    keys = list(variables)
    pairs = plots.get("heatmaps", [keys[:2]] if len(keys) >= 2 else [])
    for pair in pairs:
        if len(pair) != 2 or any(k not in variables for k in pair):
            raise ValueError(f"{path}: [plots] heatmap {pair!r} is invalid: allowed is a pair of [variables] keys")
    return dict(
        base=base,
        bounds=bounds,
        sampler=s.get("sampler", "sobol"),
        count=s.get("count", 1024),
        seed=s.get("seed", 0),
        chunk_size=s.get("chunk_size", 4096),
        options=Options.from_dict({k: s[k] for k in ("method", "flank_samples") if k in s}, f"{path}: [sweep]"),
        per_tooth=bool(s.get("per_tooth", False)),
        metrics=metrics,
        heatmaps=[tuple(field_of_key(k) for k in pair) for pair in pairs],
        uniformity=plots.get("uniformity", next(iter(metrics), "spread_plus")),
    )


def run_sweep(args) -> int:
    _set_cpu_devices(args.cpu_devices)
    c = load_config(args.config)
    values = sample(c["bounds"], c["count"], c["sampler"], c["seed"])
    result = sweep(
        values,
        base=c["base"],
        options=c["options"],
        metrics=c["metrics"],
        per_tooth=c["per_tooth"],
        chunk_size=c["chunk_size"],
        progress=not args.no_progress,
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result.save_npz(out / "sweep.npz")
    result.save_csv(out / "sweep.csv")
    for x, y in c["heatmaps"]:
        heatmap_figure(result, x, y).savefig(out / f"heatmap_{x}_{y}.png", dpi=120)
    pareto_figure(result, c["uniformity"]).savefig(out / "pareto.png", dpi=120)
    s, v = result.summary, result.valid
    free = v & (s["interfering"] == 0) & (s["engaged"] > 0)
    print(f"{v.sum()} of {len(v)} designs valid and evaluated on {result.devices} device(s); {len(result.invalid)} invalid")
    for index, reason in result.invalid[:5]:
        print(f"  invalid design {index}: {reason}")
    print(f"interference-free (and engaged): {free.sum()} designs")
    if free.any():
        best = np.flatnonzero(free)[np.nanargmin(s[c["uniformity"]][free])]
        row = ", ".join(f"{k}={_display(k, x[best]):.6g}" for k, x in result.values.items())
        print(f"interference-free design #{best} with the lowest {c['uniformity']}: {row}; min clearance {s['min_clearance'][best] * UM:.3f} um")
    print(f"wrote {out}/sweep.npz, sweep.csv and plots")
    return 0


def _display(name, value):
    return to_file_units(name, value)


def run_tolerance(args) -> int:
    _set_cpu_devices(args.cpu_devices)
    design = design_from_args(args)
    tol = Tolerances(
        w0=args.sigma_w0,
        thickness_flex=args.sigma_thickness_flex,
        space_circular=args.sigma_space_circular,
        pitch_flex=args.sigma_pitch_flex,
        pitch_circular=args.sigma_pitch_circular,
        roller_angle=math.radians(args.sigma_roller_angle_deg),
    )
    r = tolerance_study(
        design, tol, args.samples, seed=args.seed, options=Options(args.method), confidence=args.confidence, progress=not args.no_progress
    )
    level = f"{100 * r.confidence:g}%"
    p, e = r.probability, r.probability_exact
    print(f"{int(r.valid.sum())} of {len(r.valid)} samples valid; {len(r.invalid)} invalid")
    print(f"nominal min clearance {r.nominal['min_clearance'] * UM:.3f} um, {int(r.nominal['interfering'])} interfering teeth of {len(r.phi)}")
    print(f"interference probability {p.estimate:.4f}  {level} Wilson [{p.low:.4f}, {p.high:.4f}]  Clopper-Pearson [{e.low:.4f}, {e.high:.4f}]")
    print(f"min clearance mean {r.mean.estimate * UM:.3f} um  {level} CI [{r.mean.low * UM:.3f}, {r.mean.high * UM:.3f}]")
    for q, iv in r.quantiles.items():
        print(f"  quantile {q:<6g} {iv.estimate * UM:9.3f} um  {level} CI [{iv.low * UM:.3f}, {iv.high * UM:.3f}]")
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            out / "tolerance.npz",
            min_clearance=r.min_clearance,
            min_plus=r.min_plus,
            min_minus=r.min_minus,
            interfering=r.interfering,
            valid=r.valid,
            phi=r.phi,
            **{f"deviation_{k}": v for k, v in r.deviations.items()},
        )
        write_json(
            out / "tolerance.json",
            {
                "design": design_to_dict(design),
                "sigma": {**{k: getattr(tol, k) for k in ("w0", "thickness_flex", "space_circular", "pitch_flex", "pitch_circular")}, "roller_angle_deg": args.sigma_roller_angle_deg},
                "samples": len(r.valid),
                "valid": int(r.valid.sum()),
                "confidence": r.confidence,
                "interference_probability": {"estimate": p.estimate, "wilson": [p.low, p.high], "clopper_pearson": [e.low, e.high]},
                "min_clearance_mm": {"nominal": r.nominal["min_clearance"], "mean": list(r.mean), "quantiles": {str(q): list(iv) for q, iv in r.quantiles.items()}},
            },
        )
        tolerance_figure(r).savefig(out / "tolerance.png", dpi=120)
        print(f"wrote {out}/tolerance.npz, tolerance.json, tolerance.png")
    return 0

