"""The Pareto front of a sweep: designs not dominated in (low cost, high gain)."""

from __future__ import annotations

import numpy as np


def pareto_front(cost: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Indices of the designs not dominated in (low cost, high gain), by increasing cost.

    Designs with a non-finite cost or gain are left out.
    """
    ok = np.flatnonzero(np.isfinite(cost) & np.isfinite(gain))
    order = ok[np.lexsort((-gain[ok], cost[ok]))]
    front, best = [], -np.inf
    for i in order:
        if gain[i] > best:
            front.append(i)
            best = gain[i]
    return np.array(front, dtype=np.int64)
