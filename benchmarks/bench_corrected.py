"""How well the FE-corrected analytic model predicts the FE between the WG positions it
was built from (docs/models.md, "The FE-corrected model").

Run: ``python benchmarks/bench_corrected.py`` (``--resolution coarse`` for a quick run,
``--offsets N`` for N_FE). For three designs (the seed, the default study's optimum and
the robust study's optimum of docs/robust.md) it builds the corrected model from N_FE FE
solves per FS pitch (δ = i·p/N_FE) and compares it and the analytic model (arclength:min)
with the FE at the N_FE positions halfway between (δ = (i + ½)·p/N_FE), over every flank
both models engage there: the largest |j − j_FE| in µm, and the build time.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import swgjax  # noqa: E402

SEED = swgjax.seed_design()
DESIGNS = {
    "seed": SEED,
    "default-study optimum": dataclasses.replace(SEED, deformation=0.92688, roller_angle=math.radians(40.0), addendum=0.83422, pressure_angle=math.radians(20.481)),
    "robust-study optimum": dataclasses.replace(SEED, deformation=0.8, roller_angle=math.radians(37.64755), addendum=0.75, pressure_angle=math.radians(27.5)),
}


def error(b, fe) -> float:
    """max |j − j_FE| over the flanks both engage, µm."""
    out = 0.0
    for side in ("plus", "minus"):
        e = np.asarray(getattr(b, "engaged_" + side)) & np.asarray(getattr(fe, "engaged_" + side))
        out = max(out, float(np.max(np.abs(np.asarray(getattr(b, "j_" + side))[e] - np.asarray(getattr(fe, "j_" + side))[e]), initial=0.0)))
    return out * 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="default")
    ap.add_argument("--offsets", type=int, default=4)
    args = ap.parse_args()
    fe = swgjax.FE(metric="min", resolution=args.resolution)
    analytic = swgjax.Analytic("arclength:min")
    print(f"| design | build s ({args.offsets} FE solves) | analytic: max \\|j − j_FE\\| µm | corrected: max \\|j − j_FE\\| µm | ratio |")
    print("|---|---|---|---|---|")
    for name, design in DESIGNS.items():
        t = time.perf_counter()
        model = swgjax.corrected(design, analytic, fe, args.offsets)
        build = time.perf_counter() - t
        pitch = 2 * math.pi / design.z_flex
        a_err = c_err = 0.0
        for i in range(args.offsets):
            offset = (i + 0.5) * pitch / args.offsets
            f = swgjax.backlash(design, model=fe, offset=offset)
            a_err = max(a_err, error(swgjax.backlash(design, model=analytic, offset=offset), f))
            c_err = max(c_err, error(swgjax.backlash(design, model=model, offset=offset), f))
        print(f"| {name} | {build:.1f} | {a_err:.3f} | {c_err:.3f} | {c_err / a_err:.3f} |", flush=True)


if __name__ == "__main__":
    main()
