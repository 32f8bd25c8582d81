"""Least-squares lines over arbitrary windows of a growing series, in O(1) per window.

For each channel, prefix sums of w, w t, w t^2, w y and w t y (w a per-sample, per-channel weight;
0 leaves a sample out of that channel) let the slope of the least-squares line over any index
range be read off directly. Times enter relative to an origin that moves forward when the series
is trimmed, and the sums are rebuilt then, so precision does not decay on long tracks. Indices
stay absolute across trims.
"""


class RunningFit:
    """A series of samples (t, values, weights) with prefix sums for window fits."""

    __slots__ = ("_base", "_channels", "_origin", "_sums", "t", "values", "weights")

    def __init__(self, channels: int):
        self._channels = channels
        self._base = 0  # absolute index of t[0]
        self._origin: float | None = None
        self.t: list[float] = []
        self.values: list[tuple[float, ...]] = []
        self.weights: list[tuple[float, ...]] = []
        self._sums: list[list[float]] = [[0.0] * (5 * channels)]

    def __len__(self) -> int:
        return self._base + len(self.t)

    @property
    def first(self) -> int:
        return self._base

    def _push_sums(self, t: float, values: tuple[float, ...], weights: tuple[float, ...]) -> None:
        last = self._sums[-1]
        r = t - self._origin
        row = last.copy()
        for c in range(self._channels):
            w = weights[c]
            if w:
                y = values[c]
                k = 5 * c
                wr = w * r
                row[k] += w
                row[k + 1] += wr
                row[k + 2] += wr * r
                row[k + 3] += w * y
                row[k + 4] += wr * y
        self._sums.append(row)

    def append(self, t: float, values: tuple[float, ...], weights: tuple[float, ...] | None = None) -> None:
        if self._origin is None:
            self._origin = t
        weights = weights or (1.0,) * self._channels
        self._push_sums(t, values, weights)
        self.t.append(t)
        self.values.append(values)
        self.weights.append(weights)

    def time(self, index: int) -> float:
        return self.t[index - self._base]

    def slopes(self, lo: int, hi: int) -> list[float | None]:
        """Slope of each channel's least-squares line over samples lo..hi (inclusive); None for
        a channel whose window holds too little weight or too few distinct times."""
        a = self._sums[lo - self._base]
        b = self._sums[hi + 1 - self._base]
        out: list[float | None] = []
        for c in range(self._channels):
            k = 5 * c
            n = b[k] - a[k]
            st = b[k + 1] - a[k + 1]
            denominator = n * (b[k + 2] - a[k + 2]) - st * st
            if n < 1.5 or denominator <= 1e-9 * max(1.0, n * n):
                out.append(None)
            else:
                out.append((n * (b[k + 4] - a[k + 4]) - st * (b[k + 3] - a[k + 3])) / denominator)
        return out

    def trim(self, keep_from: int) -> None:
        """Forget samples before absolute index `keep_from` (in large steps, amortised)."""
        drop = keep_from - self._base
        if drop < 64 or drop * 2 < len(self.t):
            return
        del self.t[:drop]
        del self.values[:drop]
        del self.weights[:drop]
        self._base = keep_from
        self._origin = self.t[0] if self.t else None
        self._sums = [[0.0] * (5 * self._channels)]
        for t, values, weights in zip(self.t, self.values, self.weights, strict=True):
            self._push_sums(t, values, weights)
