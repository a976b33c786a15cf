"""The FE at any WG angle: cost of the half ring against the quarter, and the seed's j₊.

Run: ``python benchmarks/bench_fem_offset.py`` (``--levels coarse,default``, ``--levels ""``
for the table alone, ``--repeats R``, ``--table-level L``).

1. Cost: the FE model (``swgjax.FE``) of the concrete seed design (nonlinear, rollers support; Newton
   driven from Python), the quarter (δ = 0) against the half ring (δ = π/(2 z_f)) at each
   level: unknowns, first call (meshing, compilation) and steady state (median of
   ``--repeats`` calls on designs moved slightly, so nothing is reused), the residual.
2. The seed's j₊ (µm) of the teeth at 55–75° (where the engagement zone ends) at
   δ = 0, π/(2 z_f), π/z_f, 3π/(2 z_f): the FE (``--table-level``) against the analytic
   model (``arclength:min``) at the same tooth angles φ = Θ_k.

Printed as markdown tables (docs/fem.md, "The FE at any WG angle").
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import statistics
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import swgjax  # noqa: E402
from swgjax import fem  # noqa: E402


def cost(level: str, offset: float, repeats: int):
    seed = swgjax.seed_design()
    o = swgjax.FE(resolution=level)
    t = time.perf_counter()
    b = swgjax.backlash(seed, model=o, offset=offset)
    first = time.perf_counter() - t
    steady = []
    for i in range(repeats):
        d = dataclasses.replace(seed, deformation=seed.deformation * (1 + 1e-6 * (i + 1)))
        t = time.perf_counter()
        swgjax.backlash(d, model=o, offset=offset)
        steady.append(time.perf_counter() - t)
    system = fem.topology(seed.z_flex, seed.z_circular, seed.wave_generator, o.mesh_resolution, "rollers", offset, offset != 0.0)[1]
    return system.n, first, statistics.median(steady), float(b.residual[0])


def table(level: str, lo: float, hi: float):
    """{k: {δ/p: (Θ_k deg, FE j₊ µm, analytic j₊ µm)}} of the teeth k with 2πk/z_f in [lo, hi] deg."""
    seed = swgjax.seed_design()
    pitch = 2 * math.pi / seed.z_flex
    o = swgjax.FE(resolution=level)
    rows = {}
    for frac in FRACTIONS:
        b = swgjax.backlash(seed, model=o, offset=frac * pitch)
        phi = np.asarray(b.phi)
        a = swgjax.backlash(seed, phi, model=swgjax.Analytic("arclength:min"))
        for p, jf, ja in zip(phi, np.asarray(b.j_plus), np.asarray(a.j_plus)):
            k = round((p - frac * pitch) / pitch)
            if lo <= math.degrees(k * pitch) <= hi:
                rows.setdefault(k, {})[frac] = (math.degrees(p), jf * 1e3, ja * 1e3)
    return rows


FRACTIONS = (0.0, 0.25, 0.5, 0.75)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="coarse,default,fine")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--table-level", default="default")
    args = ap.parse_args()
    seed = swgjax.seed_design()
    pitch = 2 * math.pi / seed.z_flex
    print(f"load average {os.getloadavg()[0]:.1f}, jax {jax.__version__}")
    print("| mesh | model | unknowns | first call s | steady s | residual |")
    print("|---|---|---|---|---|---|")
    for level in filter(None, args.levels.split(",")):
        for name, offset in (("quarter, δ = 0", 0.0), ("half ring, δ = π/(2 z_f)", pitch / 4)):
            n, first, steady, res = cost(level, offset, args.repeats)
            print(f"| {level} | {name} | {n} | {first:.2f} | {steady:.2f} | {res:.1e} |", flush=True)
    print(f"\nj+ (um) of the seed, {args.table_level} mesh, FE / analytic (arclength:min); tooth k at 2*pi*k/z_f + delta")
    print("| k | " + " | ".join(f"δ = {f:g} p: Θ_k, FE / analytic" for f in FRACTIONS) + " |")
    print("|---|" + "---|" * len(FRACTIONS))

    def cell(v):
        return "–" if np.isnan(v) else f"{v:.2f}"

    for k, r in sorted(table(args.table_level, 55.0, 75.0).items()):
        print(f"| {k} | " + " | ".join(f"{r[f][0]:.2f}°: {cell(r[f][1])} / {cell(r[f][2])}" for f in FRACTIONS) + " |")

if __name__ == "__main__":
    main()
