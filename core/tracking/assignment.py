"""Minimum-cost assignment with a gate (Hungarian algorithm, scipy)."""

import numpy as np
from scipy.optimize import linear_sum_assignment

INFEASIBLE = 1e5


def assign(cost: np.ndarray, max_cost: float) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Pairs (row, col) of minimum total cost with cost <= max_cost; unmatched rows, columns."""
    rows, cols = cost.shape
    if rows == 0 or cols == 0:
        return [], list(range(rows)), list(range(cols))
    gated = np.where(cost > max_cost, INFEASIBLE, cost)
    r, c = linear_sum_assignment(gated)
    pairs = [(int(i), int(j)) for i, j in zip(r, c, strict=True) if gated[i, j] < INFEASIBLE]
    used_r = {i for i, _ in pairs}
    used_c = {j for _, j in pairs}
    return pairs, [i for i in range(rows) if i not in used_r], [j for j in range(cols) if j not in used_c]
