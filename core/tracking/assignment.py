"""Minimum-cost assignment with a gate (Hungarian algorithm, scipy)."""

import numpy as np
from scipy.optimize import linear_sum_assignment

INFEASIBLE = 1e5


def assign(cost: np.ndarray, max_cost: float) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Pairs (row, col) of minimum total cost with cost <= max_cost; unmatched rows, columns."""
    rows, cols = cost.shape
    if rows == 0 or cols == 0:
        return [], list(range(rows)), list(range(cols))
    feasible = cost <= max_cost
    if not feasible.any():  # common for the cascade's older levels: nothing to solve
        return [], list(range(rows)), list(range(cols))
    if feasible.sum(axis=0).max() <= 1 and feasible.sum(axis=1).max() <= 1:
        # no row or column has a choice (most frames of sparse traffic): the feasible pairs are
        # the optimum, as the solver would find them, in the same row order
        r, c = np.nonzero(feasible)
    else:
        gated = np.where(feasible, cost, INFEASIBLE)
        r, c = linear_sum_assignment(gated)
        ok = gated[r, c] < INFEASIBLE
        r, c = r[ok], c[ok]
    free_r = np.ones(rows, bool)
    free_r[r] = False
    free_c = np.ones(cols, bool)
    free_c[c] = False
    return (
        list(zip(r.tolist(), c.tolist(), strict=True)),
        np.flatnonzero(free_r).tolist(),
        np.flatnonzero(free_c).tolist(),
    )
