"""``swgjax fem`` (the FEM model alone) and ``swgjax validate`` (FEM vs every analytic method)."""

from __future__ import annotations

import sys
import time

from .._cli_common import add_design_argument, design_from_args, write_json
from ._study import deviation_table, run_study, verdicts
from ._inp import write_inp
from ._mesh import LEVELS, Resolution, build_mesh
from ._post import rim_von_mises, tooth_results
from ._report import (
    fem_payload,
    format_deviation,
    format_errors,
    format_linear_vs_nonlinear,
    format_solver,
    format_stress,
    format_teeth,
    format_verdicts,
    plot_study,
    study_payload,
)
from ._solve import Material, solve_linear, solve_nonlinear


def _add_model_arguments(p) -> None:
    add_design_argument(p)
    p.add_argument("--level", choices=list(LEVELS), default="default", help="mesh refinement level (default: default)")
    for name, text in (
        ("rim", "element layers through the rim (even)"),
        ("height", "element layers along the tooth height"),
        ("tooth", "elements across a half tooth"),
        ("space", "elements across the tooth space at the root"),
    ):
        p.add_argument(f"--{name}", type=int, metavar="N", help=f"override the level: {text}")
    p.add_argument("--E", type=float, default=Material().E, help="Young's modulus, MPa (default 206000)")
    p.add_argument("--nu", type=float, default=Material().nu, help="Poisson's ratio (default 0.3)")
    p.add_argument("--steps", type=int, default=2, help="load steps of the nonlinear solve (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--json", metavar="FILE", help="write per-tooth arrays, mesh statistics, residuals and timings")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "fem",
        help="FEM model of the toothed flexspline ring under the wave generator",
        description="Quarter-ring FEM (CPS8, plane stress): per-tooth clearances and neutral-layer fields.",
    )
    _add_model_arguments(p)
    p.add_argument("--solve", choices=("linear", "nonlinear", "both"), default="both")
    p.add_argument("--inp", metavar="FILE.inp", help="export the model as an Abaqus/CalculiX deck")
    p.set_defaults(func=run_fem)
    p = subparsers.add_parser(
        "validate",
        help="FEM (linear and nonlinear) against every analytic method",
        description="Theory vs FEM: deviation table, clearance errors and verdicts on the seed's claims.",
    )
    _add_model_arguments(p)
    p.add_argument("--plot-dir", metavar="DIR", help="write the comparison figures into DIR")
    p.set_defaults(func=run_validate)


def _setup(args):
    design = design_from_args(args)
    overrides = {k: getattr(args, k) for k in Resolution._fields if getattr(args, k) is not None}
    resolution = LEVELS[args.level]._replace(**overrides)
    material = Material(args.E, args.nu)
    material.validate()

    def progress(msg):
        print(f"[swgjax {args.command}] {msg}", file=sys.stderr, flush=True)

    return design, resolution, material, None if args.quiet else progress


def run_fem(args) -> int:
    design, resolution, material, progress = _setup(args)
    t0 = time.perf_counter()
    mesh = build_mesh(design, resolution)
    timings = {"mesh": time.perf_counter() - t0}
    s = mesh.stats()
    print(f"mesh: {s['elements']} CPS8 elements ({s['rim_elements']} in the rim), {s['nodes']} nodes, {s['dofs']} dofs, {resolution}")
    if args.inp:
        write_inp(args.inp, mesh, design, material, nlgeom=args.solve == "nonlinear")
        print(f"wrote {args.inp}")
    kinds = ("linear", "nonlinear") if args.solve == "both" else (args.solve,)
    solutions, results, stress = {}, {}, {}
    for kind in kinds:
        if kind == "linear":
            sol = solve_linear(mesh, design, material, progress=progress)
        else:
            sol = solve_nonlinear(mesh, design, material, steps=args.steps, progress=progress)
        solutions[kind], timings[kind] = sol, sol.timings["total"]
        results[kind] = tooth_results(mesh, design, sol.u)
        stress[kind] = rim_von_mises(mesh, sol.u, material, kind == "nonlinear")
        print(f"\n{kind} FEM (um; '-' = tip out of radial overlap):")
        print(format_teeth(results[kind]))
        print(format_solver(kind, sol))
        print(format_stress(kind, stress[kind]))
    timings["total"] = time.perf_counter() - t0
    if args.json:
        write_json(args.json, fem_payload(design, mesh, solutions, results, stress, timings))
        print(f"wrote {args.json}")
    return 0


def run_validate(args) -> int:
    design, resolution, material, progress = _setup(args)
    study = run_study(design, resolution, material, steps=args.steps, progress=progress)
    s = study.mesh.stats()
    print(f"mesh: {s['elements']} CPS8 elements, {s['nodes']} nodes, {s['dofs']} dofs, {resolution}")
    print(format_solver("linear", study.linear))
    print(format_solver("nonlinear", study.nonlinear))
    for kind, st in study.stress.items():
        print(format_stress(kind, st))
    print()
    dev = deviation_table(study)
    print(format_deviation(dev, "deviation table: theory vs nonlinear FEM (tooth-axis node on r_m)"))
    print()
    print(format_deviation(deviation_table(study, "linear"), "same, vs linear FEM"))
    print()
    print(format_errors(study))
    print()
    print(format_linear_vs_nonlinear(study))
    print()
    ver = verdicts(study)
    print(format_verdicts(ver))
    if args.plot_dir:
        for path in plot_study(study, args.plot_dir):
            print(f"wrote {path}")
    if args.json:
        write_json(args.json, study_payload(study, dev, ver))
        print(f"wrote {args.json}")
    return 0
