"""Small dense linear algebra in plain ``jax.numpy``, without LAPACK.

On the CPU, jaxlib 0.10's batched LAPACK kernels (LU, triangular solves: what
``jnp.linalg.det``, ``inv`` and ``solve`` call) split a batch of at least 2·10⁵ flops
over XLA's intra-op thread pool and block the calling pool thread until every piece is
done. When two such kernels run at once in one program, each can occupy a pool thread
while it waits for pieces that no free thread is left to run: the program never returns.
The traced FE on the fine mesh (5,600 elements × 9 Gauss points of 2×2 Jacobians) hung
that way; ``benchmarks/bench_lapack_deadlock.py`` reproduces it in ten lines. The
project's programs therefore use these unrolled forms (exact, fusable, differentiable),
and ``tests/test_no_lapack.py`` checks that no compiled program of the FE or the as-built
gear calls LAPACK.
"""

from __future__ import annotations

import jax.numpy as jnp


def det2(a):
    """Determinants of (..., 2, 2) matrices."""
    return a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]


def inv2(a):
    """Inverses of (..., 2, 2) matrices (by the adjugate)."""
    row0 = jnp.stack([a[..., 1, 1], -a[..., 0, 1]], axis=-1)
    row1 = jnp.stack([-a[..., 1, 0], a[..., 0, 0]], axis=-1)
    return jnp.stack([row0, row1], axis=-2) / det2(a)[..., None, None]


def solve_unpivoted(a, b):
    """x with a x = b for one small (n, n) matrix ``a`` (n static) and (n,) ``b``.

    Gaussian elimination without pivoting, unrolled: valid (and stable enough) when every
    leading principal minor of ``a`` is well away from zero, as for a symmetric positive
    definite matrix or the saddle-point matrix [[G, E], [Eᵀ, 0]] with G SPD and E of full
    column rank (the pivots are those of G, then of the negative definite −EᵀG⁻¹E).
    Batches come by ``jax.vmap``.
    """
    n = a.shape[-1]
    rows, rhs = [a[i] for i in range(n)], [b[i] for i in range(n)]
    for k in range(n):
        for i in range(k + 1, n):
            f = rows[i][k] / rows[k][k]
            rows[i] = rows[i] - f * rows[k]
            rhs[i] = rhs[i] - f * rhs[k]
    x = [None] * n
    for i in reversed(range(n)):
        s = rhs[i] - sum((rows[i][j] * x[j] for j in range(i + 1, n)), jnp.zeros_like(rhs[i]))
        x[i] = s / rows[i][i]
    return jnp.stack(x)
