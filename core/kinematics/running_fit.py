"""Least-squares lines over arbitrary windows of a growing series, in O(1) per window.

Prefix sums of w, w t, w t^2, w y and w t y (w a per-sample weight, 0 to leave a sample out)
let the slope of the least-squares line over any index range be read off directly. Times enter relative to an origin that moves forward when the
series is trimmed, and the sums are rebuilt then, so precision does not decay on long tracks.
Indices stay absolute across trims.
"""


class RunningFit:
    """A series (t_i, y_i) of one or more channels with prefix sums for window fits."""

    __slots__ = ("_base", "_channels", "_origin", "_sums", "t", "values", "weights")

    def __init__(self, channels: int):
        self._channels = channels
        self._base = 0  # absolute index of t[0]
        self._origin: float | None = None
        self.t: list[float] = []
        self.values: list[tuple[float, ...]] = []
        self.weights: list[float] = []
        self._sums: list[list[float]] = [[0.0] * (3 + 2 * channels)]

    def __len__(self) -> int:
        return self._base + len(self.t)

    @property
    def first(self) -> int:
        return self._base

    def _push_sums(self, t: float, values: tuple[float, ...], w: float) -> None:
        last = self._sums[-1]
        r = t - self._origin
        row = [last[0] + w, last[1] + w * r, last[2] + w * r * r]
        for c in range(self._channels):
            y = values[c]
            row.append(last[3 + 2 * c] + w * y)
            row.append(last[4 + 2 * c] + w * r * y)
        self._sums.append(row)

    def append(self, t: float, values: tuple[float, ...], weight: float = 1.0) -> None:
        if self._origin is None:
            self._origin = t
        self._push_sums(t, values, weight)
        self.t.append(t)
        self.values.append(values)
        self.weights.append(weight)

    def time(self, index: int) -> float:
        return self.t[index - self._base]

    def value(self, index: int, channel: int) -> float:
        return self.values[index - self._base][channel]

    def slopes(self, lo: int, hi: int) -> tuple[float, ...] | None:
        """Slope of each channel's least-squares line over samples lo..hi (inclusive), or None
        when the window holds too little weight or too few distinct times."""
        a = self._sums[lo - self._base]
        b = self._sums[hi + 1 - self._base]
        n = b[0] - a[0]
        st = b[1] - a[1]
        stt = b[2] - a[2]
        denominator = n * stt - st * st
        if n < 1.5 or denominator <= 1e-9 * max(1.0, n * n):
            return None
        out = []
        for c in range(self._channels):
            sy = b[3 + 2 * c] - a[3 + 2 * c]
            sty = b[4 + 2 * c] - a[4 + 2 * c]
            out.append((n * sty - st * sy) / denominator)
        return tuple(out)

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
        self._sums = [[0.0] * (3 + 2 * self._channels)]
        for t, values, w in zip(self.t, self.values, self.weights, strict=True):
            self._push_sums(t, values, w)
