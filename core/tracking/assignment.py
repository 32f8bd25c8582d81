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
    r, c = np.nonzero(feasible)
    if not len(r):  # common for the cascade's older levels: nothing to solve
        return [], list(range(rows)), list(range(cols))
    pairs_r, pairs_c = r.tolist(), c.tolist()
    if len(set(pairs_r)) < len(pairs_r) or len(set(pairs_c)) < len(pairs_c):
        # some row or column has a choice: solve. Otherwise (most frames of sparse traffic) the
        # feasible pairs are the optimum, as the solver would find them, in the same row order
        gated = np.where(feasible, cost, INFEASIBLE)
        r, c = linear_sum_assignment(gated)
        ok = gated[r, c] < INFEASIBLE
        pairs_r, pairs_c = r[ok].tolist(), c[ok].tolist()
    taken_r, taken_c = set(pairs_r), set(pairs_c)
    return (
        list(zip(pairs_r, pairs_c, strict=True)),
        [i for i in range(rows) if i not in taken_r],
        [j for j in range(cols) if j not in taken_c],
    )
