"""Cost and agreement of the contact models: one contact FE curve against the reduced model.

Run:  python benchmarks/bench_contact.py                 (about 10 min on 2 cores, coarse mesh)
      python benchmarks/bench_contact.py --resolution default --samples 16
      python benchmarks/bench_contact.py --reduced-only      (the reduced model's cost alone, about 3 min)

Work, on ``examples/profile_optimum.toml``:

* the contact FE: ``swgjax.load_curve`` both ways to ±T_R (wall time);
* the reduced model: its build ``swgjax.reduced_contact`` (wall time), then
  ``swgjax.reduced_rating`` (9 complementarity solves: ±T_LM, ±T_1, ±T_2, ±T_R and ψ = 0)
  jitted, compile (``lower().compile()``) and steady state (median of ``--repeats``
  calls) apart, once and ``vmap``-ped over ``--samples`` gap offsets;
* the reduced rating with every gap closed by a uniform δ (a CS offset), from the play to
  a preload: lost motion, preload force, inner-surface stress, roller load, residual;
* the gradient of the reduced lost motion with respect to all K gap offsets
  (``jax.grad``), compile and steady state, and its ratio to the forward lost motion
  (the two ±T_LM solves);
* the agreement: the reduced torque at every twist of the FE curve, the lost motion,
  the first contact and the twists at the catalogue torques.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

ARCMIN = 180 * 60 / np.pi

PRELOAD_STEPS = (0.0, 2.0, 2.5, 3.0, 4.0, 6.0)
"""µm: every gap closed by δ·n_θ (a uniform CS offset): from the play to a preload."""


def timed(f, *args, repeats):
    """(compile s, steady s) of jit(f) at args."""
    import jax

    t = time.perf_counter()
    compiled = jax.jit(f).lower(*args).compile()
    compile_time = time.perf_counter() - t
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        times.append(time.perf_counter() - t)
    return compile_time, statistics.median(times), compiled


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--design", default="examples/profile_optimum.toml")
    p.add_argument("--resolution", default="coarse")
    p.add_argument("--samples", type=int, default=8, help="gap-offset samples of the vmapped rating")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--reduced-only", action="store_true", help="skip the contact FE curve and the agreement tables")
    args = p.parse_args()

    import jax
    import jax.numpy as jnp

    import swgjax

    design = swgjax.load_design(args.design)
    contact = swgjax.Contact(resolution=args.resolution)
    rating = swgjax.Rating()
    t = time.perf_counter()
    curve = None if args.reduced_only else swgjax.load_curve(design, contact, rating)
    fe_time = time.perf_counter() - t
    t = time.perf_counter()
    red = swgjax.reduced_contact(design, contact)
    build_time = time.perf_counter() - t
    zero = jnp.zeros_like(red.xi)
    print(f"design {args.design}, {args.resolution} mesh, K = {red.xi.shape[0]} points, {jax.device_count()} device(s)")
    if curve is not None:
        print(f"contact FE curve (both ways to T_R): {fe_time:.1f} s")
    print(f"reduced build: {build_time:.1f} s")

    rate = lambda o: swgjax.reduced_rating(red, o, rating)
    c1, s1, single = timed(rate, zero, repeats=args.repeats)
    psi_s = np.asarray(single(zero).first_contact)
    offsets = jnp.asarray(np.random.default_rng(0).normal(scale=1e-3, size=(args.samples,) + zero.shape))  # 1 µm scatter
    cb, sb, _ = timed(jax.vmap(rate), offsets, repeats=args.repeats)
    t_lm = rating.lost_motion_torque

    def lost_motion(o):
        up = swgjax.reduced_state(red, o, t_lm, torque=True, start=psi_s[0])
        down = swgjax.reduced_state(red, o, -t_lm, torque=True, start=-psi_s[1])
        return up.psi - down.psi

    cf, sf, _ = timed(lost_motion, zero, repeats=args.repeats)
    cg, sg, _ = timed(jax.grad(lost_motion), zero, repeats=args.repeats)
    print("\n| work | compile s | steady s |\n|---|---|---|")
    print(f"| reduced rating (9 solves) | {c1:.1f} | {s1:.2f} |")
    print(f"| reduced rating, vmap over {args.samples} samples | {cb:.1f} | {sb:.2f} ({sb / args.samples:.2f} per sample) |")
    print(f"| reduced lost motion (2 solves) | {cf:.1f} | {sf:.2f} |")
    print(f"| its gradient in all K offsets | {cg:.1f} | {sg:.2f} ({sg / sf:.2f} × forward) |")
    print("\n| every gap closed by δ | lost motion | preload | inner-surface von Mises | roller load | residual |\n|---|---|---|---|---|---|")
    for delta in PRELOAD_STEPS:
        r = single(-red.conversion * delta * 1e-3)
        print(f"| {delta:g} µm | {r.lost_motion * ARCMIN:.3f}′ | {float(r.preload):.0f} N | {float(r.stress):.0f} MPa "
              f"| {float(np.max(r.roller_load)):.1f} N | {float(r.residual):.0e} mm |")
    if curve is None:
        return
    print(f"contact FE curve / one steady reduced rating: {fe_time / s1:.0f}×")

    r = single(zero)
    print(f"\nreduced residual (largest complementarity error): {float(r.residual):.1e} mm")
    print("\n| quantity | contact FE | reduced |\n|---|---|---|")
    print(f"| first contact ψ_+, ψ_− | {curve.first_contact[0] * ARCMIN:.5f}′, {curve.first_contact[1] * ARCMIN:.5f}′ "
          f"| {r.first_contact[0] * ARCMIN:.5f}′, {r.first_contact[1] * ARCMIN:.5f}′ |")
    print(f"| lost motion | {curve.lost_motion * ARCMIN:.4f}′ | {r.lost_motion * ARCMIN:.4f}′ |")
    names = ("T_LM", "T_1", "T_2", "T_R")
    torques = (rating.lost_motion_torque, rating.knee_1, rating.knee_2, rating.rated)
    for k, (name, tq) in enumerate(zip(names, torques)):
        print(f"| ψ(+{name}) | {curve.twist[(1, tq)] * ARCMIN:.4f}′ | {r.twist[0, k] * ARCMIN:.4f}′ |")
    for name, (a, b) in zip("K_1 K_2 K_3".split(), zip(curve.stiffness[0], np.asarray(r.stiffness[0]))):
        print(f"| {name} (+) | {a:.0f} N·m/rad | {b:.0f} N·m/rad |")
    state = jax.jit(lambda psi: swgjax.reduced_state(red, zero, psi))
    print("\n| ψ | T contact FE | T reduced | error |\n|---|---|---|---|")
    for s in curve.branches[0].states:
        if abs(s.torque) >= 0.05 * rating.rated:
            tr = float(state(s.psi).torque)
            print(f"| {s.psi * ARCMIN:.3f}′ | {s.torque:.3f} N·m | {tr:.3f} N·m | {100 * (tr / s.torque - 1):+.2f} % |")


if __name__ == "__main__":
    main()
