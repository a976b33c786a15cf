"""``swgjax optimize``: the design study from the command line (registered by entry point)."""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import numpy as np

import swgjax
from swgjax._cli_common import add_design_argument, design_from_args, json_list, write_json

from ._check import Check, check
from ._config import config_from_dict, load_config
from ._figures import optimization_figure
from ._optimize import optimize
from ._result import Result


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "optimize",
        help="optimize a design for uniform, interference-free backlash",
        description="Gradient-based design optimization (docs/optim.md) of the seed design or --design.",
    )
    add_design_argument(p)
    p.add_argument("--config", metavar="FILE.toml", help="variables, bounds, objective and optimizer (see optim._config)")
    p.add_argument("--optimizer", choices=("lbfgs", "adam"), help="override [optimizer] name")
    p.add_argument("--steps", type=int, metavar="N", help="override [optimizer] steps")
    p.add_argument("--starts", type=int, metavar="S", help="override [optimizer] starts (multi-start, vmapped)")
    p.add_argument("--seed", type=int, metavar="K", help="override [optimizer] seed")
    p.add_argument("--output", metavar="FILE.toml", help="write the final design (readable by swgjax compare --design)")
    p.add_argument("--json", metavar="FILE", help="write initial/final design and objective and the history as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="plot j+ and j- before/after and the convergence history")
    p.add_argument("--validate", action="store_true", help="rerun the final design through swgjax.fem, if installed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _config(args):
    design = design_from_args(args)
    config = load_config(args.config, design) if args.config else config_from_dict({}, design)
    overrides = {k: getattr(args, a) for k, a in (("name", "optimizer"), ("steps", "steps"), ("starts", "starts"), ("seed", "seed"))}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    return config._replace(settings=dataclasses.replace(config.settings, **overrides)) if overrides else config


def format_design(result: Result) -> str:
    lines = [f"{'variable':>20} {'lower':>9} {'upper':>9} {'initial':>12} {'final':>12}  bound"]
    sp = result.space
    for i, name in enumerate(sp.names):
        bound = result.active_bounds.get(name, "")
        lines.append(f"{name:>20} {sp.lower[i]:9.4g} {sp.upper[i]:9.4g} {result.initial_x[i]:12.6f} {result.x[i]:12.6f}  {bound}")
    return "\n".join(lines)


def format_terms(result: Result) -> str:
    lines = [f"{'term':>20} {'initial':>14} {'final':>14}"]
    for name in result.terms:
        lines.append(f"{name:>20} {result.initial_terms[name]:14.6g} {result.terms[name]:14.6g}")
    lines.append(f"{'objective':>20} {result.initial_objective:14.6g} {result.objective:14.6g}")
    return "\n".join(lines)


def format_check(label: str, c: Check) -> str:
    return (
        f"{label}: {c.engaged} of {len(c.backlash.phi)} teeth engaged; j+ min {c.min_plus:.4f} um, "
        f"{c.interfering_plus} interfering; j- min {c.min_minus:.4f} um, {c.interfering_minus} interfering; "
        f"{c.within_5um} teeth with 0 <= j+ <= 5 um ({c.within_1um} within 1 um)"
    )


def format_teeth(before: Check, after: Check) -> str:
    lines = [f"{'phi[deg]':>9} {'j+ before':>10} {'j+ after':>10} {'j- before':>10} {'j- after':>10}  [um, '-' = not engaged]"]

    def cell(j, e):
        return f"{j * 1e3:10.3f}" if e else f"{'-':>10}"

    b, a = before.backlash, after.backlash
    for k, p in enumerate(b.phi):
        lines.append(
            f"{math.degrees(p):9.3f} {cell(b.j_plus[k], b.engaged_plus[k])} {cell(a.j_plus[k], a.engaged_plus[k])} "
            f"{cell(b.j_minus[k], b.engaged_minus[k])} {cell(a.j_minus[k], a.engaged_minus[k])}"
        )
    return "\n".join(lines)


def to_json(result: Result) -> dict:
    """The ``--json`` payload; design keys are those of the design TOML format."""
    h = result.history
    return {
        "initial": {"design": swgjax.design_to_dict(result.initial_design), "objective": result.initial_objective},
        "final": {"design": swgjax.design_to_dict(result.design), "objective": result.objective},
        "history": {
            "objective": json_list(h["objective"]),
            "grad_norm": json_list(h["grad_norm"]),
            "params": {name: json_list(v) for name, v in h["params"].items()},
        },
    }


def plot(result: Result, before: Check, after: Check, path) -> None:
    """Save :func:`optimization_figure` as ``path`` (PNG, 120 dpi)."""
    optimization_figure(result, before, after).savefig(path, dpi=120)


def validate(design) -> str:
    """FEM check (linear, default mesh) of the final design when ``swgjax.fem`` exists."""
    if importlib.util.find_spec("swgjax.fem") is None:
        return "FEM validation: not available (swgjax.fem is not installed in this build); nothing was checked"
    from swgjax import fem

    mesh = fem.build_mesh(design, fem.LEVELS["default"])
    res = fem.tooth_results(mesh, design, fem.solve_linear(mesh, design).u)
    counts = []
    for label, j in (("j+", res.j_plus_min), ("j-", res.j_minus_min)):
        engaged = np.isfinite(j)
        bad = int(np.sum(engaged & (np.where(engaged, j, 0.0) < -1e-9)))
        low = f"{np.min(j[engaged]) * 1e3:.4f} um" if engaged.any() else "no engaged tooth"
        counts.append((bad, f"{label}: min {low}, {bad} interfering"))
    verdict = "agrees: interference-free" if sum(c[0] for c in counts) == 0 else "disagrees: interference found"
    return f"FEM validation (linear FEM, default mesh, min metric): {verdict}; " + "; ".join(c[1] for c in counts)


def run(args) -> int:
    config = _config(args)
    result = optimize(*config, progress=False if args.no_progress else None)
    before, after = check(result.initial_design), check(result.design)
    print(format_design(result))
    print()
    print(format_terms(result))
    print()
    print(
        f"{config.settings.name}: {result.steps} steps, stopped by {result.reason}; projected gradient norm "
        f"{result.projected_grad_norm:.3e}; active bounds: "
        + (", ".join(f"{k} ({v})" for k, v in result.active_bounds.items()) or "none")
    )
    if len(result.runs.objective) > 1:
        o = result.runs.objective
        same = int(np.sum(o <= np.min(o) + 1e-6 * max(abs(np.min(o)), 1.0)))
        print(
            f"multi-start ({len(o)} starts): best {np.min(o):.8g} (start {result.best}), median {np.median(o):.8g}, "
            f"worst {np.max(o):.8g}; {same} of {len(o)} within 1e-6 of the best"
        )
    print()
    print("per-tooth clearance by the hard min metric (256 flank samples):")
    print(format_check("before", before))
    print(format_check("after ", after))
    print(format_teeth(before, after))
    if args.validate:
        print(validate(result.design))
    if args.output:
        result.save_design(args.output)
        print(f"wrote {args.output}")
    else:
        print("\nfinal design (TOML):\n" + result.to_toml(), end="")
    if args.json:
        write_json(args.json, to_json(result))
        print(f"wrote {args.json}")
    if args.plot:
        plot(result, before, after, args.plot)
        print(f"wrote {args.plot}")
    return 0
