"""Sparse direct solvers for the FE Newton tangent: factorization, solve, transposed solve.

Run:  python benchmarks/bench_fem_solvers.py            (default and fine mesh, ≈ 2–3 min on 2 cores)
      python benchmarks/bench_fem_solvers.py --quick    (default mesh only, ≈ 40 s)
      python benchmarks/bench_fem_solvers.py --repeats 7 --markdown out.md --json out.json

For the seed design the nonlinear FE model is solved (rollers support), and its tangent J
((2N + 1)², CSC, non-symmetric: identity rows for the prescribed dofs and one border row/
column for the roller scale) is built at the converged z with ``swgjax.fem.state``
and ``tangent``, the matrix each Newton iteration factorizes (``_solve.py``) and the one an
adjoint gradient solves with Jᵀ. Each backend gets, in one process, its first call
(factorization, solve and transposed solve of a fresh J, including imports and any JIT
compilation) reported apart from the steady state (median of ``--repeats`` calls each), and
the relative residuals ‖J x − b‖/‖b‖ and ‖Jᵀ x − b‖/‖b‖ for a random b. "ratio" is the
steady factor + solve (one Newton iteration's linear algebra) over SuperLU's with its
default COLAMD ordering (what ``_solve.py`` uses). Backends whose package is not installed
are listed as such; none of them is a dependency of the project (see the header of the
printed table for the versions found). The same run times the rest of a Newton iteration:
``state`` (JAX residual and element tangents) and ``tangent`` (scipy assembly of J).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from importlib import metadata

import numpy as np
import scipy
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import swgjax
from swgjax.fem import LEVELS, Material, build_mesh, solve_nonlinear
from swgjax.fem import fe_system, state, tangent


def version(dist):
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


# -- backends: factor(J) -> handle; solve(handle, J, b) -> x; tsolve(handle, J, b) -> x with Jᵀ x = b


def superlu(permc_spec="COLAMD", **kw):
    def factor(J):
        return spla.splu(J, permc_spec=permc_spec, **kw)

    return factor, lambda lu, J, b: lu.solve(b), lambda lu, J, b: lu.solve(b, trans="T")


def spsolve():
    # One call factorizes and solves (SuperLU, COLAMD); nothing to reuse, so "factor" is
    # a no-op and each solve pays the factorization. The transposed system is J.T (CSR).
    return (
        lambda J: None,
        lambda _, J, b: spla.spsolve(J, b, use_umfpack=False),
        lambda _, J, b: spla.spsolve(J.T.tocsc(), b, use_umfpack=False),
    )


def pardiso():
    import pypardiso

    def factor(J):
        s = pypardiso.PyPardisoSolver()  # mtype 11: real non-symmetric
        s.factorize(J)  # a CSC J is factorized as the CSR matrix Jᵀ (iparm 12 = 1 solves J x = b)
        return s

    def tsolve(s, J, b):
        # The stored factorization is of Jᵀ read as CSR; iparm 12 = 0 solves with it as is.
        s.set_iparm(12, 0)
        s.set_phase(33)
        x = s._call_pardiso(J, np.asfortranarray(b))
        s.set_iparm(12, 1)
        return x

    return factor, lambda s, J, b: s.solve(J, b), tsolve


def klu():
    import jax.numpy as jnp
    import klujax

    def factor(J):
        c = J.tocoo()
        Ai, Aj = jnp.asarray(c.row, jnp.int32), jnp.asarray(c.col, jnp.int32)
        sym = klujax.analyze(Ai, Aj, J.shape[1])
        return sym, klujax.factor(Ai, Aj, jnp.asarray(c.data), sym)

    def solve(h, J, b):
        return np.asarray(klujax.solve_with_numeric(h[1], jnp.asarray(b), h[0]))

    def tsolve(h, J, b):
        return np.asarray(klujax.tsolve_with_numeric(h[1], jnp.asarray(b), h[0]))

    return factor, solve, tsolve


def cvxopt_umfpack():
    import cvxopt
    from cvxopt import umfpack

    def factor(J):
        c = J.tocoo()
        A = cvxopt.spmatrix(c.data, c.row.astype(int).tolist(), c.col.astype(int).tolist(), J.shape)
        return A, umfpack.numeric(A, umfpack.symbolic(A))

    def run(h, b, trans):
        x = cvxopt.matrix(b)
        umfpack.solve(h[0], h[1], x, trans=trans)
        return np.asarray(x).ravel()

    return factor, lambda h, J, b: run(h, b, "N"), lambda h, J, b: run(h, b, "T")


def scikits_umfpack():
    from scikits import umfpack

    return (
        lambda J: umfpack.splu(J),
        lambda lu, J, b: lu.solve(b),
        lambda lu, J, b: lu.solve(b, trans="T"),
    )


def mumps_backend():
    import mumps

    def factor(J):
        ctx = mumps.Context()
        ctx.factor(J)
        return ctx

    return factor, lambda c, J, b: c.solve(b), lambda c, J, b: c.solve(b, transpose=True)


BACKENDS = [
    # name, package (distribution) or None for scipy, constructor
    ("SuperLU splu COLAMD (current)", None, lambda: superlu("COLAMD")),
    ("SuperLU splu MMD_AT_PLUS_A", None, lambda: superlu("MMD_AT_PLUS_A")),
    ("SuperLU splu MMD_AT_PLUS_A symmetric mode", None,
     lambda: superlu("MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))),
    ("SuperLU splu MMD_ATA", None, lambda: superlu("MMD_ATA")),
    ("SuperLU splu NATURAL", None, lambda: superlu("NATURAL")),
    ("scipy spsolve (SuperLU, refactors)", None, spsolve),
    ("PARDISO (pypardiso, MKL)", "pypardiso", pardiso),
    ("KLU (klujax)", "klujax", klu),
    ("UMFPACK (cvxopt)", "cvxopt", cvxopt_umfpack),
    ("UMFPACK (scikit-umfpack)", "scikit-umfpack", scikits_umfpack),
    ("MUMPS (python-mumps)", "python-mumps", mumps_backend),
]
SLOW_ON_FINE = {"SuperLU splu NATURAL"}  # fill-in of the mesh numbering: skipped on the fine mesh


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def median_time(fn, repeats):
    return statistics.median(timed(fn)[0] for _ in range(repeats))


def rel(A, x, b):
    return float(np.linalg.norm(A @ x - b) / np.linalg.norm(b))


def tangent_at_solution(level, design, repeats):
    mesh = build_mesh(design, LEVELS[level])
    t_nl, sol = timed(lambda: solve_nonlinear(mesh, design))
    system = fe_system(mesh, sol.support)
    mat = Material()
    st = state(sol.z, design, system, mat, True)  # compiled for this mesh by solve_nonlinear
    J = tangent(st, system, mat)
    t_state = median_time(lambda: state(sol.z, design, system, mat, True), repeats)
    t_tangent = median_time(lambda: tangent(st, system, mat), repeats)
    newton = dict(
        nonlinear_solve_s=t_nl, iterations=len(sol.history), state_s=t_state, tangent_s=t_tangent,
        solver_share=sol.timings["solve"] / sol.timings["total"],
    )
    return J, newton


def bench_backend(make, J, repeats, rng):
    n = J.shape[0]
    factor, solve, tsolve = make()
    b = rng.standard_normal(n)
    JT = J.T.tocsr()
    f0, h = timed(lambda: factor(J))
    s0, x = timed(lambda: solve(h, J, b))
    t0, xt = timed(lambda: tsolve(h, J, b))
    res, res_t = rel(J, np.ravel(x), b), rel(JT, np.ravel(xt), b)
    fill = h.L.nnz + h.U.nnz if isinstance(h, spla.SuperLU) else None  # load-independent cost measure
    f = median_time(lambda: factor(J), repeats)
    h = factor(J)
    s = median_time(lambda: solve(h, J, b), repeats)
    t = median_time(lambda: tsolve(h, J, b), repeats)
    return dict(fill=fill, first_s=f0 + s0 + t0, factor_s=f, solve_s=s, tsolve_s=t, residual=res, residual_t=res_t)


HEADER = (
    "| backend | mesh | unknowns | factor [s] | solve [s] | transposed solve [s] | first call [s] | "
    "residual J / Jᵀ | ratio to SuperLU | nnz(L + U) |\n|---|---|---|---|---|---|---|---|---|---|"
)


def row(name, level, n, r, base):
    if "skipped" in r:
        return f"| {name} | {level} | {n} | – | – | – | – | {r['skipped']} | – | – |"
    ratio = (r["factor_s"] + r["solve_s"]) / (base["factor_s"] + base["solve_s"])
    fill = "–" if r["fill"] is None else f"{r['fill'] / 1e6:.2f} M"
    return (
        f"| {name} | {level} | {n} | {r['factor_s']:.4f} | {r['solve_s']:.4f} | {r['tsolve_s']:.4f} | "
        f"{r['first_s']:.3f} | {r['residual']:.1e} / {r['residual_t']:.1e} | {ratio:.2f} | "
        f"{fill} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="default mesh only")
    ap.add_argument("--repeats", type=int, default=5, help="steady-state repeats, median reported (default 5)")
    ap.add_argument("--only", help="comma-separated substrings of backend names to run (SuperLU COLAMD always runs)")
    ap.add_argument("--markdown", metavar="FILE", help="also write the tables as markdown")
    ap.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    levels = ("default",) if args.quick else ("default", "fine")
    design = swgjax.seed_design()
    rng = np.random.default_rng(0)
    load = os.getloadavg()[0]
    versions = {"scipy": scipy.__version__, "numpy": np.__version__}
    for _, dist, _ in BACKENDS:
        if dist:
            versions[dist] = version(dist) or "not installed"
    lines = [
        f"{os.cpu_count()} cores, load average {load:.2f}{' (others load the CPUs: timings are noisy)' if load > 0.5 else ''}; "
        f"steady = median of {args.repeats}; seed design, nonlinear solution, rollers support",
        "versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()),
        "",
        HEADER,
    ]
    print("\n".join(lines[:2]) + "\n", flush=True)
    results, newton_rows = {}, []
    wanted = [s.strip() for s in args.only.split(",")] if args.only else None
    for level in levels:
        J, newton = tangent_at_solution(level, design, args.repeats)
        n = J.shape[0]
        newton_rows.append((level, n, J.nnz, newton))
        print(f"{level}: {n} unknowns, {J.nnz} nonzeros; Newton: {newton['iterations']} iterates, "
              f"state {newton['state_s']:.3f} s + tangent {newton['tangent_s']:.3f} s per iteration", flush=True)
        results[level] = {}
        for i, (name, dist, make) in enumerate(BACKENDS):
            if i and wanted and not any(w in name for w in wanted):
                continue
            if dist and version(dist) is None:
                r = {"skipped": "not installed"}
            elif level != "default" and name in SLOW_ON_FINE:
                r = {"skipped": "skipped on fine (fill-in)"}
            else:
                try:
                    r = bench_backend(make, J, args.repeats, rng)
                except Exception as e:  # an installed but broken binding (e.g. built for numpy 1)
                    r = {"skipped": f"fails: {type(e).__name__}: {str(e).splitlines()[0][:60]}"}
            results[level][name] = r
            line = row(name, level, n, r, results[level][BACKENDS[0][0]])
            lines.append(line)
            print(line, flush=True)
    lines += [
        "",
        "| mesh | unknowns | nnz(J) | Newton iterates | state (JAX) [s] | tangent (scipy) [s] | SuperLU factor + solve [s] | solver share |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for level, n, nnz, nw in newton_rows:
        base = results[level][BACKENDS[0][0]]
        lin = base["factor_s"] + base["solve_s"]
        share = lin / (lin + nw["state_s"] + nw["tangent_s"])
        lines.append(f"| {level} | {n} | {nnz} | {nw['iterations']} | {nw['state_s']:.3f} | {nw['tangent_s']:.3f} | "
                     f"{lin:.3f} | {share:.0%} |")
    print("\n" + "\n".join(lines[-len(newton_rows) - 2:]))
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write("\n".join(lines) + "\n")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(dict(versions=versions, load=load, repeats=args.repeats, results=results,
                           newton={lv: dict(unknowns=n, nnz=nnz, **nw) for lv, n, nnz, nw in newton_rows}), fh, indent=1)


if __name__ == "__main__":
    main()
