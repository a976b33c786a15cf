"""Why the traced FE hung on the fine mesh: jaxlib's batched LAPACK deadlocks the CPU pool.

Run:  python benchmarks/bench_lapack_deadlock.py            (≈ 3 min on 2 cores)
      python benchmarks/bench_lapack_deadlock.py --runs 4 --timeout 10

jaxlib 0.10 splits a batched LAPACK call (LU, triangular solve: ``jnp.linalg.inv``,
``det``, ``solve``) of at least 2·10⁵ flops over XLA's intra-op thread pool, and the pool
thread that runs the call blocks until its pieces are done. Two such calls that run at
once can hold every pool thread of a 2-core machine, each waiting for pieces no free
thread is left to run. The reproduction below is the whole mechanism: two independent
inverses of n 2×2 matrices in one jitted program (a 2×2 LU costs 8 flops, so the
threshold is n = 25,000). Each case runs ``--runs`` times in a fresh process under a
``--timeout``; a run that times out is a hang (every thread idle: ``gdb -p PID`` shows two
``jax::ParallelBatchMap`` waits in ``lapack_dgetrf_ffi``).

The traced FE on the fine mesh (5,600 elements × 9 Gauss points = 50,400 Jacobians) ran
exactly this: ``jnp.linalg.inv`` and ``jnp.linalg.det`` of the element Jacobians. The FE
now uses the closed forms of ``swgjax/_small_linalg.py``; the last row runs the traced
fine-mesh FE (``jax.jit`` of a scalar of its clearances) in the same way.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import textwrap
import time

import jax

REPRO = textwrap.dedent(
    """
    import sys, jax, jax.numpy as jnp
    jax.config.update("jax_enable_x64", True)
    n = int(sys.argv[1])
    a = jnp.eye(2) + 0.1 * jax.random.normal(jax.random.key(0), (n, 2, 2))
    f = jax.jit(lambda x, y: jnp.sum(jnp.linalg.inv(x)) + jnp.sum(jnp.linalg.inv(y)))
    print(float(f(a, a + 0.01)))
    """
)

FE = textwrap.dedent(
    """
    import jax, jax.numpy as jnp, swgjax
    from swgjax import fem
    opts = swgjax.FE(resolution="fine", nonlinear=True, masked=False)
    def f(d):
        b = swgjax.backlash(d, model=opts)
        return jnp.sum(jnp.where(b.engaged_plus, b.j_plus, 0.0) ** 2)
    print(float(jax.jit(f)(swgjax.seed_design())))
    """
)


def trial(code, args, timeout):
    t = time.perf_counter()
    try:
        subprocess.run([sys.executable, "-c", code, *args], check=True, capture_output=True, timeout=timeout)
        return time.perf_counter() - t
    except subprocess.TimeoutExpired:
        return None


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8, help="fresh processes per case")
    parser.add_argument("--timeout", type=float, default=15.0, help="seconds before a run counts as a hang")
    args = parser.parse_args(argv)
    print(f"jax {jax.__version__}, {args.runs} fresh processes per case, a hang = no result after {args.timeout:g} s")
    print()
    print("| program | batch of 2×2 matrices per call | hung | returned | median wall time of a process that returned (import, compile, run) [s] |")
    print("|---|---|---|---|---|")
    cases = [("two `jnp.linalg.inv`", f"{n:,}", REPRO, [str(n)], args.timeout) for n in (20_000, 50_000, 200_000)]
    cases.append(("traced FE, fine mesh (closed-form 2×2)", "50,400", FE, [], 10 * args.timeout))
    for name, batch, code, extra, timeout in cases:
        times = [trial(code, extra, timeout) for _ in range(args.runs)]
        done = sorted(t for t in times if t is not None)
        median = f"{done[len(done) // 2]:.1f}" if done else "-"
        print(f"| {name} | {batch} | {len(times) - len(done)} | {len(done)} | {median} |", flush=True)


if __name__ == "__main__":
    main()
