"""``optimize``: the design study end to end (space → objective → driver → result)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ._driver import REASONS, Settings, evaluate, run
from ._objective import Objective, objective_terms, total
from ._result import Result, Runs, optimality
from ._space import Space


@dataclasses.dataclass(frozen=True)
class Loss:
    """f(u; space) = the objective of the design at x = space.to_box(u), with its terms.

    A hashable function of the unconstrained variables u (n,) and of the space (data): the
    static part of the optimizer's compiled code, equal for equal objectives.
    """

    objective: Objective

    def __call__(self, u, space: Space):
        terms = objective_terms(space.design(space.to_box(u)), self.objective)
        return total(terms, self.objective), terms


def starts(space: Space, settings: Settings, x0) -> np.ndarray:
    """(S, n) starting variables: ``x0`` then S − 1 uniform draws strictly inside the box."""
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    t = np.zeros((0, space.size))
    if settings.starts > 1:
        key = jax.random.PRNGKey(settings.seed)
        t = np.asarray(jax.random.uniform(key, (settings.starts - 1, space.size), minval=0.02, maxval=0.98))
    return np.concatenate([np.asarray(x0, dtype=float)[None], lo + (hi - lo) * t])


def as_data(space: Space) -> Space:
    """``space`` with strongly typed float arrays as leaves (the base design's and the
    bounds), so that every base design of the same structure meets the same compiled code."""
    return jax.tree_util.tree_map(lambda v: np.asarray(v, dtype=float), space)


@jax.jit
def _box_slope(space: Space, u):
    """dx/du of the box transform at u (it is elementwise: its Jacobian is diagonal)."""
    return jax.jvp(space.to_box, (u,), (jnp.ones_like(u),))[1]


def optimize(space: Space, objective: Objective = Objective(), settings: Settings = Settings(), *, x0=None, start_points=None, progress=None) -> Result:
    """Minimize ``objective`` over ``space`` from ``x0`` (default: the base design's values).

    ``x0`` and ``start_points`` are in library units (as :attr:`Space.lower`). With
    ``settings.starts`` > 1 the extra starts are drawn inside the bounds and all run
    together (vmapped); ``start_points`` (S, n) gives them explicitly instead. The best
    run is returned, and every run is kept in ``Result.runs``. ``progress(message)``, if
    given, receives status lines (compilation, steps).
    """
    if progress is not None and not callable(progress):
        raise TypeError(f"progress={progress!r} is invalid: allowed is None or a function of one message string")
    x0 = space.values(space.base) if x0 is None else np.asarray(x0, dtype=float)
    first = starts(space, settings, x0) if start_points is None else np.asarray(start_points, dtype=float)
    data, fun = as_data(space), Loss(objective)
    state, initial_terms, trace = run(fun, space.from_box(first), data, settings, progress)
    _, _, final_terms = evaluate(fun, state.u, data)  # the executable of the first evaluation
    values, grads = np.asarray(state.value), np.asarray(state.grad)  # f and ∇_u f at state.u
    values = np.where(np.isfinite(values), values, np.inf)
    best = int(np.argmin(values))
    u = np.asarray(state.u)
    x_all = space.to_box(u)
    gradient = grads[best] / np.asarray(_box_slope(data, u[best]))  # ∂f/∂x = ∂f/∂u / (dx/du)
    pg, active = optimality(space, x_all[best], gradient)
    k = int(np.asarray(state.step)[best])
    params = space.to_file(space.to_box(trace.u[:k, best]))
    initial_terms = {n: float(v[0]) for n, v in initial_terms.items()}
    return Result(
        space=space,
        initial_x=first[0],
        x=x_all[best],
        initial_objective=float(total(initial_terms, objective)),
        objective=float(values[best]),
        initial_terms=initial_terms,
        terms={n: float(v[best]) for n, v in final_terms.items()},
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
