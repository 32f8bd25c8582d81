"""Latency percentiles in constant memory: a histogram over log-spaced bins.

A live camera runs for months; keeping every frame's latency to take percentiles at the end
grows without bound. Bins 1 % wide from 1 µs to about 3 hours cover every latency a run can
see with a relative error under 0.5 % at any percentile (the DDSketch idea, with fixed bins):
about 2,200 counters, whatever the run's length.
"""

import math

import numpy as np

SMALLEST_S = 1e-6
GROWTH = 1.01
BINS = math.ceil(math.log(1e4 / SMALLEST_S) / math.log(GROWTH)) + 2


class LatencySketch:
    """Counts of latencies per log-spaced bin; percentiles to within half a bin."""

    def __init__(self) -> None:
        self.counts = np.zeros(BINS, dtype=np.int64)
        self.count = 0
        self.max_s = 0.0

    def add(self, latencies_s) -> None:
        """Count latencies (seconds; NaNs left out)."""
        values = np.asarray(latencies_s, dtype=np.float64).ravel()
        if not values.size:
            return
        values = values[np.isfinite(values)]
        index = np.ceil(np.log(np.maximum(values, SMALLEST_S) / SMALLEST_S) / math.log(GROWTH))
        np.add.at(self.counts, np.clip(index.astype(np.int64), 0, BINS - 1), 1)
        self.count += int(values.size)
        if values.size:
            self.max_s = max(self.max_s, float(values.max()))

    def percentile(self, q: float) -> float:
        """The `q`-th percentile (0-100), the geometric middle of its bin; 0 when empty."""
        if self.count == 0:
            return 0.0
        rank = q / 100.0 * (self.count - 1)
        index = int(np.searchsorted(np.cumsum(self.counts), rank + 1, side="left"))
        if index == 0:
            return SMALLEST_S
        middle = SMALLEST_S * GROWTH ** (index - 0.5)
        return min(middle, self.max_s)
