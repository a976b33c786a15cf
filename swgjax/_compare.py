"""``swgjax compare``: the per-tooth backlash of one design by several methods."""

from __future__ import annotations

import math

import numpy as np

from ._backlash import backlash
from ._options import PRESETS, Options
from ._cli_common import add_design_argument, design_from_args, json_list, write_json
from .figures import backlash_figure
from ._io import design_to_dict
from ._summary import flank_summary, interference_zones

UM = 1e3  # µm per mm


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "compare",
        help="per-tooth backlash of a design by several methods",
        description="Per-tooth backlash (µm) of the seed design or --design, by each --method.",
    )
    add_design_argument(p)
    p.add_argument(
        "--method",
        action="append",
        metavar="M",
        help="preset (" + ", ".join(PRESETS) + ") or POSITIONING:METRIC; repeatable (default: all presets)",
    )
    p.add_argument("--flank-samples", type=int, default=32, metavar="N", help="samples along the flank for min/softmin")
    p.add_argument("--plot", metavar="FILE.png", help="plot j+ and j- against phi for every method")
    p.add_argument("--json", metavar="FILE", help="write the per-tooth results as JSON")
    p.set_defaults(func=run)


def evaluate(design, methods, flank_samples):
    """{method: Backlash (numpy)} for each method name, at the default tooth angles."""
    options = [Options(m, flank_samples=flank_samples) for m in methods]  # fail fast, before any computation
    out = {}
    for m, opt in zip(methods, options):
        res = backlash(design, options=opt)
        out[m] = type(res)(*(np.asarray(x) for x in res))
    return out


def _cell(j, engaged) -> str:
    return f"{j * UM:9.3f}" if engaged else f"{'-':>9}"


def format_table(results) -> str:
    """Per-tooth table: φ in degrees, then j+ and j− in µm per method ("-" = not engaged)."""
    names = list(results)
    phi = next(iter(results.values())).phi
    lines = [
        f"{'':>9} " + " ".join(f"{n[:19]:^19}" for n in names),
        f"{'phi[deg]':>9} " + " ".join(f"{'j+ [um]':>9} {'j- [um]':>9}" for _ in names),
    ]
    for k, p in enumerate(phi):
        cells = [f"{_cell(r.j_plus[k], r.engaged_plus[k])} {_cell(r.j_minus[k], r.engaged_minus[k])}" for r in results.values()]
        lines.append(f"{math.degrees(p):9.3f} " + " ".join(cells))
    return "\n".join(lines)


def format_summary(name, res) -> str:
    """Minimum clearance per flank and where, interference zones, near-contact counts."""
    engaged_teeth = int(np.sum(res.engaged_plus | res.engaged_minus))
    lines = [f"{name}: {engaged_teeth} of {len(res.phi)} teeth engaged"]
    for label, j, eng in (("j+", res.j_plus, res.engaged_plus), ("j-", res.j_minus, res.engaged_minus)):
        s = flank_summary(res.phi, j, eng)
        zones = interference_zones(res.phi, j, eng)
        ztext = ", ".join(f"{math.degrees(a):.2f}-{math.degrees(b):.2f} deg" for a, b in zones) or "none"
        if np.isfinite(s.min):
            where = f"{float(s.min) * UM:.4f} um at {math.degrees(float(s.argmin_phi)):.2f} deg"
        else:
            where = "no engaged tooth"
        lines.append(
            f"  {label}: min {where}; interference ({int(s.interfering)} teeth): {ztext}; "
            f"within 1 um of contact: {int(s.within_1um)}, within 5 um: {int(s.within_5um)}"
        )
    return "\n".join(lines)


def plot(results, path) -> None:
    """Save :func:`backlash_figure` of ``results`` as ``path`` (PNG, 120 dpi)."""
    backlash_figure(results).savefig(path, dpi=120)


def to_json(design, results) -> dict:
    """The ``--json`` payload: design keys, φ and per-method clearances (null = not engaged)."""
    first = next(iter(results.values()))
    return {
        "design": design_to_dict(design),
        "phi_rad": json_list(first.phi),
        "methods": {
            name: {
                "j_plus_mm": json_list(r.j_plus, r.engaged_plus),
                "j_minus_mm": json_list(r.j_minus, r.engaged_minus),
                "engaged": [bool(e) for e in r.engaged],
            }
            for name, r in results.items()
        },
    }


def run(args) -> int:
    design = design_from_args(args)
    methods = args.method or list(PRESETS)
    results = evaluate(design, methods, args.flank_samples)
    print(format_table(results))
    print()
    for name, r in results.items():
        print(format_summary(name, r))
    if args.plot:
        plot(results, args.plot)
        print(f"wrote {args.plot}")
    if args.json:
        write_json(args.json, to_json(design, results))
        print(f"wrote {args.json}")
    return 0
