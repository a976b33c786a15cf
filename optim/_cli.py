"""``swgjax optimize``: the design study from the command line (registered by entry point).

It follows the conventions of every ``swgjax`` command (:mod:`swgjax.cli`): inputs
``--design``/``--config``, artifacts under fixed names in ``--out DIR``, ``--json``/``--plot``
for the main result, ``--output`` for the final design, progress on stderr unless
``--quiet``; every path is checked before the (long) computation starts.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

import swgjax
from swgjax import cli

from ._config import config_from_dict, load_config
from ._optimize import optimize
from ._result import Result
from ._robust import crn_summary
from ._verify import Between, RobustCheck, Verification, between_teeth, robust_check, verify

ARTIFACTS = {
    "design.toml": "the final design (readable by --design)",
    "optimize.json": "initial and final design and objective, and the history (as --json)",
    "optimize.png": "j+ and j- before and after, and the convergence (as --plot)",
}
"""The fixed file names of ``--out DIR``."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "optimize",
        help="optimize a design for uniform, interference-free backlash",
        description="Gradient-based design optimization (docs/optim.md) of the seed design or --design.",
    )
    cli.add_design_argument(p)
    cli.add_config_argument(p, what="study config: [variables], [backlash], [objective], [optimizer] (see docs/optim.md)")
    p.add_argument("--optimizer", choices=("lbfgs", "adam"), help="override [optimizer] name")
    p.add_argument("--steps", type=int, metavar="N", help="override [optimizer] steps")
    p.add_argument("--starts", type=int, metavar="S", help="override [optimizer] starts (multi-start, vmapped)")
    p.add_argument("--seed", type=int, metavar="K", help="override [optimizer] seed")
    p.add_argument("--fidelity", help="override [optimizer] fidelity: analytic, or fem (then an FE stage of the [fem] table)")
    cli.add_out_argument(p, ARTIFACTS)
    cli.add_json_argument(p, "initial/final design and objective and the history")
    cli.add_plot_argument(p, "j+ and j- before/after and the convergence history")
    p.add_argument("--output", metavar="FILE.toml", help="write the final design (readable by swgjax compare --design)")
    p.add_argument("--validate", action="store_true", help="rerun the final design through the linear FEM (swgjax.fem)")
    cli.add_quiet_argument(p)
    cli.add_renamed(p, "--no-progress", "--quiet")
    p.set_defaults(func=run)


def _config(args):
    design = cli.design_from_args(args)
    config = load_config(cli.input_file(args.config, "--config"), design) if args.config else config_from_dict({}, design)
    keys = (("name", "optimizer"), ("steps", "steps"), ("starts", "starts"), ("seed", "seed"), ("fidelity", "fidelity"))
    overrides = {k: getattr(args, a) for k, a in keys}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    return config._replace(settings=dataclasses.replace(config.settings, **overrides)) if overrides else config


def format_design(result: Result) -> str:
    """Bounds, start and result of every variable, in file keys and units."""
    sp = result.space
    columns = [sp.to_file(v) for v in (sp.lower, sp.upper, result.initial_x, result.x)]
    rows = [
        [name, f"{columns[0][i]:.4g}", f"{columns[1][i]:.4g}", f"{columns[2][i]:.6f}", f"{columns[3][i]:.6f}", result.active_bounds.get(name, "")]
        for i, name in enumerate(sp.names)
    ]
    return cli.table(["variable", "lower", "upper", "initial", "final", "bound"], rows)


def format_terms(result: Result) -> str:
    lines = [f"{'term':>20} {'initial':>14} {'final':>14}"]
    for name in result.terms:
        lines.append(f"{name:>20} {result.initial_terms[name]:14.6g} {result.terms[name]:14.6g}")
    lines.append(f"{'objective':>20} {result.initial_objective:14.6g} {result.objective:14.6g}")
    return "\n".join(lines)


def format_verification(label: str, c: Verification) -> str:
    return (
        f"{label}: {c.engaged} of {len(c.backlash.phi)} teeth engaged; j+ min {c.min_plus:.4f} um, "
        f"{c.interfering_plus} interfering; j- min {c.min_minus:.4f} um, {c.interfering_minus} interfering; "
        f"{c.within_5um} teeth with 0 <= j+ <= 5 um ({c.within_1um} within 1 um)"
    )


def format_between(c: Between) -> str:
    """The result's clearance over every WG position (every tooth passes every φ)."""
    verdict = "interference-free" if c.interference_free else "INTERFERES"
    return (
        f"after, every WG position ({c.positions} per pitch; each tooth passes them all as the WG turns): "
        f"j+ min {c.min_plus:.4f} um at {c.phi_plus:.2f} deg, j- min {c.min_minus:.4f} um at {c.phi_minus:.2f} deg: {verdict}"
    )


def format_teeth(before: Verification, after: Verification) -> str:
    """Per-tooth j+ and j- before and after, µm (``-`` = not engaged)."""
    b, a = before.backlash, after.backlash
    rows = [
        [f"{math.degrees(p):.3f}", cli.um(b.j_plus[k], b.engaged_plus[k]), cli.um(a.j_plus[k], a.engaged_plus[k]), cli.um(b.j_minus[k], b.engaged_minus[k]), cli.um(a.j_minus[k], a.engaged_minus[k])]
        for k, p in enumerate(b.phi)
    ]
    return cli.table(["phi[deg]", "j+ before[um]", "j+ after[um]", "j- before[um]", "j- after[um]"], rows)


def format_check(stages, zone_deg: float) -> str:
    """The final FE check of every stage's optimum, one row each (clearances in µm)."""
    rows = [
        [f"{s.name} optimum", str(s.check.interfering_teeth), f"{s.check.min_plus:.3f}", f"{s.check.min_minus:.3f}", str(s.check.within_5um), f"{s.check.spread(zone_deg):.3f}"]
        for s in stages
    ]
    header = ["design", "interfering", "min j+[um]", "min j-[um]", "0<=j+<=5um", "spread[um]"]
    notes = (
        "interfering: engaged teeth with j < 0 on either flank; 0<=j+<=5um: engaged teeth with the working "
        f"flank within 5 um of contact; spread: max - min of j+ over the engaged teeth with phi <= {zone_deg:g} deg"
    )
    return cli.table(header, rows, sep="  ") + "\n" + notes


def _history(h: dict) -> dict:
    return {
        "objective": cli.json_list(h["objective"]),
        "grad_norm": cli.json_list(h["grad_norm"]),
        "params": {name: cli.json_list(v) for name, v in h["params"].items()},
    }


def _stage_json(s) -> dict:
    t = s.teeth
    out = {
        "name": s.name,
        "model": s.model,
        "seconds": s.seconds,
        "steps": s.result.steps,
        "reason": s.result.reason,
        "initial": {"design": swgjax.design_to_dict(s.result.initial_design), "objective": s.result.initial_objective},
        "final": {"design": swgjax.design_to_dict(s.result.design), "objective": s.result.objective, "terms": s.result.terms},
        "history": _history(s.result.history),
        "teeth": {name: cli.json_list(getattr(t, name)) for name in t._fields},
    }
    if s.check is not None:
        b = s.check.backlash
        out["check"] = {"phi": cli.json_list(b.phi), "j_plus": cli.json_list(b.j_plus * swgjax.UM, b.engaged_plus), "j_minus": cli.json_list(b.j_minus * swgjax.UM, b.engaged_minus)}
    return out


def to_json(result: Result) -> dict:
    """The ``--json`` payload; design keys are those of the design TOML format; per-tooth
    clearances of the stages in µm (``teeth``: the stage's model, unmasked; ``check``: the
    final FE check, fine mesh, min metric, null where not engaged)."""
    h = result.history
    return {
        "initial": {"design": swgjax.design_to_dict(result.initial_design), "objective": result.initial_objective},
        "final": {"design": swgjax.design_to_dict(result.design), "objective": result.objective},
        "history": _history(h),
        "stages": [_stage_json(s) for s in result.stages],
    }




def format_robust(label: str, crn: dict, check: RobustCheck | None) -> str:
    """The robust objective's view of a design (its S gears) and the independent check."""
    lines = [
        f"{label}: the optimizer's {crn['samples']} gears (common random numbers): smoothed {crn['level']:.4g}-quantile of the "
        f"worst clearance over the full cycle {float(crn['quantile']) * swgjax.UM:+.3f} um (constraint >= 0), "
        f"{int(crn['interfering'])} gears with soft worst < 0"
    ]
    if check is not None:
        p = check.probability
        verdict = f"meets p_max = {check.p_max:g}" if check.passed else f"FAILS p_max = {check.p_max:g}"
        lines.append(
            f"{label}: independent Monte Carlo ({check.samples} fresh gears, numpy seed {check.seed}, first order; {check.check_samples} re-run "
            f"with the global deviations exact: max difference {check.linearization:.4f} um): {check.interfering} interfere over the full cycle "
            f"(+{check.ambiguous} within that difference of 0): P <= {p.estimate:.5f}, Clopper-Pearson 95% [{p.low:.5f}, {p.high:.5f}]: {verdict}; "
            f"median worst {check.median_worst:+.3f} um, {check.p_max:g}-quantile {check.quantile_worst:+.3f} um"
        )
    return "\n".join(lines)


def validate(design) -> str:
    """FEM check of the final design: linear FEM, default mesh, ``min`` metric (swgjax.fem)."""
    fem = swgjax.fem
    mesh = fem.build_mesh(design, fem.LEVELS["default"])
    res = fem.tooth_results(mesh, design, fem.solve_linear(mesh, design).u)
    counts = []
    for label, j in (("j+", res.j_plus_min), ("j-", res.j_minus_min)):
        engaged = np.isfinite(j)
        bad = int(np.sum(engaged & (np.where(engaged, j, 0.0) < -swgjax.CONTACT_TOL)))
        low = f"{np.min(j[engaged]) * swgjax.UM:.4f} um" if engaged.any() else "no engaged tooth"
        counts.append((bad, f"{label}: min {low}, {bad} interfering"))
    verdict = "agrees: interference-free" if sum(c[0] for c in counts) == 0 else "disagrees: interference found"
    return f"FEM validation (linear FEM, default mesh, min metric): {verdict}; " + "; ".join(c[1] for c in counts)


def run(args) -> int:
    cli.check_outputs(args)  # every path before the computation
    if args.config:
        cli.input_file(args.config, "--config")
    config = _config(args)
    progress = cli.Progress("optimize", args.quiet)
    try:
        result = optimize(*config, progress=progress)
    except swgjax.fem.ConvergenceError as e:
        print(f"swgjax optimize: error: {e}", file=sys.stderr)
        return 1
    progress("verifying the start and the result by the hard min metric (256 flank samples) ...")
    before, after = verify(result.initial_design), verify(result.design)
    if config.settings.fidelity == "fem":
        print("the FE stage: initial = the analytic optimum (its start); the terms by the FE clearances")
    print(format_design(result))
    print()
    print(format_terms(result))
    print()
    for stage in result.stages:
        name = "lbfgs" if stage.name == "fem" else config.settings.name
        print(f"{stage.name} stage, {stage.model}: {name} {stage.result.steps} steps, stopped by {stage.result.reason}, {stage.seconds:.1f} s")
    print(
        f"projected gradient norm {result.projected_grad_norm:.3e}; active bounds: "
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
    start = "the analytic optimum" if config.settings.fidelity == "fem" else "the start"
    print(f"per-tooth clearance by the analytic model, hard min metric (256 flank samples); before = {start}:")
    print(format_verification("before", before))
    print(format_verification("after ", after))
    print(format_between(between_teeth(result.design)))
    print(format_teeth(before, after))
    if config.settings.fidelity == "fem":
        support = swgjax.fem.default_support(result.design)
        print(f"\nfinal FE check (nonlinear, {support} support, {config.fem.final_resolution} mesh, min metric):")
        print(format_check(result.stages, config.objective.zone_deg))
    robust = config.objective.robust
    if robust is not None:
        check = None
        if robust.verify_samples:
            progress(f"independent Monte Carlo of the result: {robust.verify_samples} fresh gears over the full mesh cycle ...")
            check = robust_check(result.design, robust, samples=robust.verify_samples, seed=robust.verify_seed, positions=robust.verify_positions)
        print()
        print(format_robust("before", crn_summary(result.initial_design, config.objective), None))
        print(format_robust("after ", crn_summary(result.design, config.objective), check))
    if args.validate:
        progress("FEM validation of the result (linear FEM, default mesh) ...")
        print(validate(result.design))
    outputs = []
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        outputs += [(out / "design.toml", "design"), (out / "optimize.json", "json"), (out / "optimize.png", "plot")]
    outputs += [(p, kind) for p, kind in ((args.output, "design"), (args.json, "json"), (args.plot, "plot")) if p]
    if not any(kind == "design" for _, kind in outputs):
        print("\nfinal design (TOML):\n" + result.to_toml(), end="")
    for path, kind in outputs:
        if kind == "design":
            result.save_design(path)
        elif kind == "json":
            cli.write_json(path, to_json(result))
        else:
            from ._figures import optimization_figure  # matplotlib only when a plot is asked for

            cli.save_figure(optimization_figure(result, before, after), path)
        print(f"wrote {path}")
    return 0
