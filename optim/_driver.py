"""Jitted optax loops (adam, L-BFGS) over a batch of starts, with convergence and history.

The loop runs in Python around one jitted, vmapped step so that a progress bar and the
history can be updated between steps; the step is traced and compiled once per batch
shape (:attr:`Driver.traces` counts traces). Every start stops on its own criterion:

- gradient norm ‖∇_u f‖ ≤ ``gtol`` (u the unconstrained variables);
- relative change |f_k − f_{k−1}| ≤ ``rtol``·max(|f_k|, 1e-300);
- ``steps`` steps.

A stopped start is frozen while the others go on.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

OPTIMIZERS = ("lbfgs", "adam")
REASONS = ("running", "gradient norm", "relative change", "max steps")


@dataclasses.dataclass(frozen=True)
class Settings:
    """Optimizer settings.

    Attributes:
        name: ``"lbfgs"`` (optax L-BFGS with zoom line search) or ``"adam"``.
        steps: maximum number of steps per start.
        learning_rate: adam step size (in u, the unconstrained variables); unused by lbfgs.
        gtol, rtol: gradient-norm and relative-change tolerances (see module docstring).
        starts: number of starts (1 = only the given design; more are drawn uniformly
            inside the bounds from ``seed``, and the best run is returned).
        seed: PRNG seed of the extra starts.
    """

    name: str = "lbfgs"
    steps: int = 200
    learning_rate: float = 0.05
    gtol: float = 1e-6
    rtol: float = 1e-12
    starts: int = 1
    seed: int = 0

    def __post_init__(self):
        if self.name not in OPTIMIZERS:
            raise ValueError(f"optimizer={self.name!r} is invalid: allowed are " + ", ".join(OPTIMIZERS))
        for key in ("steps", "starts", "seed"):
            value = getattr(self, key)
            low = 0 if key == "seed" else 1
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{key}={value!r} is invalid: allowed is an integer >= {low}")
        for key in ("learning_rate", "gtol", "rtol"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{key}={value!r} is invalid: allowed is a finite number >= 0")
        if not self.learning_rate > 0:
            raise ValueError(f"learning_rate={self.learning_rate!r} is invalid: allowed is a number > 0")


class State(NamedTuple):
    """Loop state of a batch of S starts over n unconstrained variables."""

    u: jax.Array  # (S, n) current iterates
    opt_state: optax.OptState  # optax state, batched over S
    value: jax.Array  # (S,) objective at u (inf before the first step)
    grad: jax.Array  # (S, n) its gradient ∇_u f at u
    step: jax.Array  # (S,) steps taken
    reason: jax.Array  # (S,) int index into REASONS; 0 while running


class Driver:
    """A jitted, vmapped optimizer step for the objective ``fun(u) -> scalar``.

    ``step(state, limits)`` takes ``limits = [steps, gtol, rtol]`` as data, so changing
    them does not recompile; :attr:`traces` counts how often the step was traced.
    """

    def __init__(self, fun, name: str, learning_rate: float):
        self.name = name
        self.traces = 0
        self._fun = fun
        self._opt = optax.lbfgs() if name == "lbfgs" else optax.adam(learning_rate)
        self.step = jax.jit(self._step)

    def init(self, u0) -> State:
        u0 = jnp.asarray(u0, dtype=float)
        starts, n = u0.shape
        state = State(
            u=u0,
            opt_state=jax.vmap(self._opt.init)(u0),
            value=jnp.full(starts, jnp.inf),
            grad=jnp.zeros((starts, n)),
            step=jnp.zeros(starts, jnp.int32),
            reason=jnp.zeros(starts, jnp.int32),
        )
        return _strong(state)  # optax marks some counters weak-typed: avoid a 2nd compile

    def _one(self, u, opt_state, value, grad, step, reason, limits):
        steps, gtol, rtol = limits[0], limits[1], limits[2]
        if self.name == "lbfgs":
            value, grad = optax.value_and_grad_from_state(self._fun)(u, state=opt_state)
            updates, new_opt = self._opt.update(grad, opt_state, u, value=value, grad=grad, value_fn=self._fun)
            new_u = optax.apply_updates(u, updates)
            new_value = optax.tree_utils.tree_get(new_opt, "value")  # f and ∇f at new_u
            new_grad = optax.tree_utils.tree_get(new_opt, "grad")
        else:  # the first step only evaluates f and ∇f at the start
            first = ~jnp.isfinite(value)
            updates, new_opt = self._opt.update(grad, opt_state, u)
            new_u = jnp.where(first, u, optax.apply_updates(u, updates))
            new_opt = jax.tree_util.tree_map(lambda a, b: jnp.where(first, a, b), opt_state, new_opt)
            new_value, new_grad = jax.value_and_grad(self._fun)(new_u)
        small = jnp.linalg.norm(new_grad) <= gtol
        flat = jnp.abs(new_value - value) <= rtol * jnp.maximum(jnp.abs(new_value), 1e-300)
        new_reason = jnp.where(small, 1, jnp.where(flat, 2, jnp.where(step + 1 >= steps, 3, 0)))
        new = (new_u, new_opt, new_value, new_grad, step + 1, new_reason)
        old = (u, opt_state, value, grad, step, reason)
        return jax.tree_util.tree_map(lambda a, b: jnp.where(reason > 0, a, b), old, new)

    def _step(self, state: State, limits) -> State:
        self.traces += 1  # runs only while tracing
        out = jax.vmap(self._one, in_axes=(0, 0, 0, 0, 0, 0, None))(*state, limits)
        return _strong(State(*out))


def _strong(tree):
    """The same pytree with strongly typed leaves of unchanged dtype."""
    return jax.tree_util.tree_map(lambda x: jax.lax.convert_element_type(x, jnp.asarray(x).dtype), tree)


@functools.lru_cache(maxsize=16)
def driver(fun, name: str, learning_rate: float) -> Driver:
    """A cached :class:`Driver` (``fun`` must be hashable, e.g. a cached closure)."""
    return Driver(fun, name, learning_rate)


class Trace(NamedTuple):
    """Per-step history of a batch of starts (numpy)."""

    objective: np.ndarray  # (k, S) the state's objective after step i (see State.value)
    grad_norm: np.ndarray  # (k, S) ‖∇_u f‖ there
    u: np.ndarray  # (k, S, n) the iterates after step i


def run(drv: Driver, u0, settings: Settings, progress: bool | None = None) -> tuple[State, Trace]:
    """Run ``drv`` from the starts ``u0`` (S, n) until every start has stopped.

    ``progress=None`` shows a tqdm bar only when stderr is a terminal.
    """
    state = drv.init(u0)
    limits = jnp.array([settings.steps, settings.gtol, settings.rtol], dtype=float)
    show = sys.stderr.isatty() if progress is None else progress
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(total=settings.steps, desc=f"optimize ({settings.name})", unit="step", leave=False)
    objective, grad_norm, iterates = [], [], []
    try:
        for _ in range(settings.steps):
            state = drv.step(state, limits)
            value, grad, reason = (np.asarray(a) for a in (state.value, state.grad, state.reason))
            objective.append(value)
            grad_norm.append(np.linalg.norm(grad, axis=-1))
            iterates.append(np.asarray(state.u))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(objective=f"{np.min(value):.6g}", grad=f"{np.max(grad_norm[-1]):.2e}")
            if np.all(reason > 0):
                break
    finally:
        if bar is not None:
            bar.close()
    return state, Trace(np.array(objective), np.array(grad_norm), np.array(iterates))
