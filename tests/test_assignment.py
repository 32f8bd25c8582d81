"""The gated assignment against the Hungarian solver run on every matrix, sparse and dense."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from traffic3d.core.tracking.assignment import INFEASIBLE, assign


def _solver_pairs(cost: np.ndarray, max_cost: float) -> list[tuple[int, int]]:
    gated = np.where(cost <= max_cost, cost, INFEASIBLE)
    rows, cols = linear_sum_assignment(gated)
    return [(r, c) for r, c in zip(rows.tolist(), cols.tolist(), strict=True) if gated[r, c] < INFEASIBLE]


@settings(max_examples=300, deadline=None)
@given(
    rows=st.integers(0, 6),
    cols=st.integers(0, 6),
    density=st.sampled_from([0.05, 0.2, 0.5, 1.0]),
    seed=st.integers(0, 2**31),
)
def test_assign_gives_the_solvers_pairs_and_the_rest_unmatched(rows, cols, density, seed):
    rng = np.random.default_rng(seed)
    cost = np.where(rng.random((rows, cols)) < density, rng.random((rows, cols)) * 0.7, 1.0)
    pairs, free_rows, free_cols = assign(cost, 0.7)
    expected = _solver_pairs(cost, 0.7) if rows and cols else []
    assert pairs == expected
    assert free_rows == sorted(set(range(rows)) - {r for r, _ in pairs})
    assert free_cols == sorted(set(range(cols)) - {c for _, c in pairs})
