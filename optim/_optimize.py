"""``optimize``: the design study end to end (space → objective → driver → result)."""

from __future__ import annotations

import functools

import jax
import numpy as np

from ._driver import REASONS, Settings, driver, run
from ._objective import Objective, objective_terms, total
from ._result import Result, Runs, optimality
from ._space import Space


@functools.lru_cache(maxsize=16)
def loss(space: Space, objective: Objective):
    """f(u) = objective of the design at x = to_box(u) (u unconstrained, shape (n,)).

    Cached per (space, objective) so that repeated studies reuse compiled code.
    """

    def f(u):
        return total(objective_terms(space.design(space.to_box(u)), objective), objective)

    return f


@functools.lru_cache(maxsize=16)
def terms_function(space: Space, objective: Objective):
    """Jitted x ↦ {term: value} (x in TOML units), cached."""
    return jax.jit(lambda x: objective_terms(space.design(x), objective))


def starts(space: Space, settings: Settings, x0) -> np.ndarray:
    """(S, n) starting variables: ``x0`` then S − 1 uniform draws strictly inside the box."""
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    key = jax.random.PRNGKey(settings.seed)
    t = np.asarray(jax.random.uniform(key, (settings.starts - 1, space.size), minval=0.02, maxval=0.98))
    return np.concatenate([np.asarray(x0, dtype=float)[None], lo + (hi - lo) * t])


def optimize(space: Space, objective: Objective = Objective(), settings: Settings = Settings(), *, x0=None, start_points=None, progress=None) -> Result:
    """Minimize ``objective`` over ``space`` from ``x0`` (default: the base design's values).

    With ``settings.starts`` > 1 the extra starts are drawn inside the bounds and all run
    together (vmapped); ``start_points`` (S, n) gives them explicitly instead. The best
    run is returned, and every run is kept in ``Result.runs``.
    """
    x0 = space.values(space.base) if x0 is None else np.asarray(x0, dtype=float)
    first = starts(space, settings, x0) if start_points is None else np.asarray(start_points, dtype=float)
    drv = driver(loss(space, objective), settings.name, settings.learning_rate)
    state, trace = run(drv, space.from_box(first), settings, progress)
    values, grads = np.asarray(state.value), np.asarray(state.grad)  # f and ∇_u f at state.u
    values = np.where(np.isfinite(values), values, np.inf)
    best = int(np.argmin(values))
    u = np.asarray(state.u)
    x_all = np.asarray(space.to_box(u))
    s = 1 / (1 + np.exp(-u[best]))
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    gradient = grads[best] / ((hi - lo) * s * (1 - s))  # ∂f/∂x from ∂f/∂u
    pg, active = optimality(space, x_all[best], gradient)
    k = int(np.asarray(state.step)[best])
    params = np.asarray(space.to_box(trace.u[:k, best]))
    terms = terms_function(space, objective)
    initial_terms = {n: float(v) for n, v in terms(first[0]).items()}
    return Result(
        space=space,
        initial_x=first[0],
        x=x_all[best],
        initial_objective=float(total(initial_terms, objective)),
        objective=float(values[best]),
        initial_terms=initial_terms,
        terms={n: float(v) for n, v in terms(x_all[best]).items()},
        history={
            "objective": trace.objective[:k, best],
            "grad_norm": trace.grad_norm[:k, best],
            "params": {n: params[:, i] for i, n in enumerate(space.names)},
        },
        steps=k,
        reason=REASONS[int(np.asarray(state.reason)[best])],
        gradient=gradient,
        projected_grad_norm=pg,
        active_bounds=active,
        runs=Runs(first, x_all, values, np.asarray(state.step), tuple(REASONS[int(r)] for r in np.asarray(state.reason))),
        best=best,
    )
