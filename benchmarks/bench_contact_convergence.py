"""Mesh convergence of the contact FE's load curve (docs/contact.md, "Mesh convergence").

Run: ``python benchmarks/bench_contact_convergence.py`` (``--levels coarse,default,fine``,
``--directions +1`` for one direction, ``--design FILE``, ``--json FILE``,
``--progress``, ``--first-contact`` for ψ_s alone). For each mesh level and direction d: first contact ψ_s, ψ(T_R),
K_1–K_3, the peak contact pressure, the inner-surface von Mises and the loaded teeth at T_R,
the wall time of assembly + branches + the catalogue twists; with both directions also the
lost motion (with one, the mirror symmetry gives it as 2·ψ(T_LM)). Prints a markdown table after each
level, the differences of each level from the finest one run and, with three levels or
more (each halves the element size), the observed order p = log2((q_1 − q_2)/(q_2 − q_3))
of the last three and the Richardson estimate q_3 + (q_3 − q_2)/(2^p − 1) where the
differences are of one sign and shrink.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import jax

jax.config.update("jax_enable_x64", True)

import swgjax  # noqa: E402
from swgjax.contact._curve import ARCMIN, assemble, branch, first_contact, twist_at  # noqa: E402
from swgjax.contact._load import _stiffness  # noqa: E402
from swgjax.contact._problem import problem  # noqa: E402


def run(design, level: str, directions, rating: swgjax.Rating, progress=None, first_only: bool = False) -> dict:
    """The quantities of one mesh level (angles arcmin, K N·m/rad, stresses MPa, time s)."""
    t0 = time.perf_counter()
    prob, _, eq0 = assemble(problem(design, swgjax.Contact(resolution=level)), progress)
    out = {"level": level, "dofs": prob.system.n_dofs, "gap_um": 1e3 * float(eq0.points.c[eq0.points.candidate].min())}
    torques = (rating.lost_motion_torque, rating.knee_1, rating.knee_2, rating.rated)
    for d in directions:
        if first_only:  # the angle alone: the finer meshes' curves take hours
            psi_s = abs(first_contact(prob, eq0, d)[0]) * ARCMIN
            out[d] = {"psi_s": psi_s, "psi_lm": math.nan, "psi_R": math.nan, "K": (math.nan,) * 3, "pressure": math.nan,
                      "inner": math.nan, "teeth": "–", "states": "–"}
            continue
        br = branch(prob, eq0, d, rating, progress)
        twist = {}
        for t in torques:
            twist[(d, t)], at_rated = twist_at(prob, br, d * t, rating)  # the last: T_R
        out[d] = {
            "psi_s": br.first_contact * ARCMIN,
            "psi_lm": twist[(d, torques[0])] * ARCMIN,
            "psi_R": abs(twist[(d, rating.rated)]) * ARCMIN,
            "K": _stiffness(twist, d, rating),
            "pressure": at_rated.peak_pressure,
            "inner": at_rated.inner_max,
            "teeth": len(at_rated.engaged),
            "states": len(br.states),
        }
    out["time"] = time.perf_counter() - t0
    # ψ(+T_LM) − ψ(−T_LM); with one direction twice its |ψ(T_LM)| (the ring is mirror-symmetric)
    out["lost_motion"] = out[1]["psi_lm"] - out[-1]["psi_lm"] if len(directions) == 2 else 2 * abs(out[directions[0]]["psi_lm"])
    return out


COLUMNS = ("ψ_s ′", "ψ(T_R) ′", "K_1", "K_2", "K_3", "p_max MPa", "σ_inner MPa")
FORMATS = ("{:.5f}", "{:.4f}", "{:.0f}", "{:.0f}", "{:.0f}", "{:.1f}", "{:.1f}")


def _values(r: dict, d: int) -> tuple:
    q = r[d]
    return (q["psi_s"], q["psi_R"], *q["K"], q["pressure"], q["inner"])


def _lost_motion(r: dict, d: int, directions) -> list:
    return [r["lost_motion"]] if d == directions[0] else []


def _order(q1: float, q2: float, q3: float) -> tuple:
    """(p, Richardson estimate) of three levels at refinement ratio 2, or (nan, nan)."""
    a, b = q1 - q2, q2 - q3
    if a * b <= 0 or abs(b) >= abs(a):
        return math.nan, math.nan
    p = math.log2(a / b)
    return p, q3 + (q3 - q2) / (2**p - 1)


def table(results: list, directions) -> str:
    """The markdown table: one row per level and direction, then the differences from the
    finest level and, with three levels or more, the observed order and Richardson's value."""
    head = "| level | dofs | d | " + " | ".join(COLUMNS) + " | lost motion ′ | teeth at T_R | states | wall s |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    fmt = FORMATS + ("{:.4f}",)

    def row(label, dofs, d, values, rest, fmt=fmt):
        cells = [f.format(v) if math.isfinite(v) else "–" for f, v in zip(fmt, values)]
        cells += [""] * (len(COLUMNS) + 1 - len(cells))
        return f"| {label} | {dofs} | {d:+d} | " + " | ".join(cells) + " | " + " | ".join(rest) + " |"

    for r in results:
        for d in directions:
            wall = f"{r['time']:.0f}" if d == directions[0] else ""
            lines.append(row(r["level"], r["dofs"], d, (*_values(r, d), *_lost_motion(r, d, directions)), (str(r[d]["teeth"]), str(r[d]["states"]), wall)))
    finest = results[-1]
    signed = tuple(f.replace("{:", "{:+") for f in fmt)
    for r in results[:-1]:
        for d in directions:
            diff = [a - b for a, b in zip((*_values(r, d), *_lost_motion(r, d, directions)), (*_values(finest, d), *_lost_motion(finest, d, directions)))]
            lines.append(row(f"{r['level']} − {finest['level']}", "", d, diff, ("", "", ""), signed))
    if len(results) >= 3:
        for d in directions:
            qs = [(*_values(r, d), *_lost_motion(r, d, directions)) for r in results[-3:]]
            fits = [_order(*q) for q in zip(*qs)]
            lines.append(row("order p", "", d, [p for p, _ in fits], ("", "", ""), ("{:.2f}",) * len(fmt)))
            lines.append(row("Richardson", "", d, [e for _, e in fits], ("", "", "")))
    return "\n".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--levels", default="coarse,default,fine")
    p.add_argument("--directions", default="+1,-1")
    p.add_argument("--design", default="examples/profile_optimum.toml")
    p.add_argument("--json", metavar="FILE", help="write the figures as JSON (after each level)")
    p.add_argument("--progress", action="store_true", help="print the solver's status lines")
    p.add_argument("--first-contact", action="store_true", help="only assembly and first contact at each level")
    a = p.parse_args()
    design = swgjax.load_design(a.design)
    directions = tuple(int(d) for d in a.directions.split(","))
    print(f"load average {os.getloadavg()[0]:.1f}, jax {jax.__version__}, {a.design}, {swgjax.Rating()}", flush=True)
    results = []
    for level in a.levels.split(","):
        results.append(run(design, level, directions, swgjax.Rating(), (lambda m: print(f"  {level}: {m}", flush=True)) if a.progress else None, a.first_contact))
        print(f"{level}: {results[-1]['dofs']} dofs, smallest gap at assembly {results[-1]['gap_um']:.3f} µm, "
              f"{results[-1]['time']:.0f} s, load average {os.getloadavg()[0]:.1f}", flush=True)
        if a.json:
            with open(a.json, "w") as fh:
                json.dump([{str(k): v for k, v in r.items()} for r in results], fh, indent=1)
        print(table(results, directions), flush=True)


if __name__ == "__main__":
    main()
