"""Least-squares lines over arbitrary windows of a growing two-channel series, in O(1) a window.

For each of the two channels, prefix sums of w, w t, w t^2, w y and w t y (w a per-sample,
per-channel weight; 0 leaves a sample out of that channel) let the slope of the least-squares
line over any index range be read off directly. Times enter relative to an origin that moves
forward when the series is trimmed, and the sums are rebuilt then, so precision does not decay
on long tracks. Indices stay absolute across trims. (Two channels is every use here: x and y, or
speed and heading; the arithmetic is written out for them, as this is the event stage's inner loop.)
"""


class RunningFit:
    """A series of samples (t, (a, b), (wa, wb)) with prefix sums for window fits."""

    __slots__ = ("_base", "_origin", "_sums", "t", "values", "weights")

    def __init__(self, channels: int = 2):
        if channels != 2:
            raise ValueError("RunningFit holds two channels")
        self._base = 0  # absolute index of t[0]
        self._origin: float | None = None
        self.t: list[float] = []
        self.values: list[tuple[float, float]] = []
        self.weights: list[tuple[float, float]] = []
        self._sums: list[tuple[float, ...]] = [(0.0,) * 10]

    def __len__(self) -> int:
        return self._base + len(self.t)

    @property
    def first(self) -> int:
        return self._base

    def _push_sums(self, t: float, values: tuple[float, float], weights: tuple[float, float]) -> None:
        n0, t0, tt0, y0, ty0, n1, t1, tt1, y1, ty1 = self._sums[-1]
        r = t - self._origin
        wa, wb = weights
        a, b = values
        ra, rb = wa * r, wb * r
        self._sums.append(
            (
                n0 + wa,
                t0 + ra,
                tt0 + ra * r,
                y0 + wa * a,
                ty0 + ra * a,
                n1 + wb,
                t1 + rb,
                tt1 + rb * r,
                y1 + wb * b,
                ty1 + rb * b,
            )
        )

    def append(
        self, t: float, values: tuple[float, float], weights: tuple[float, float] = (1.0, 1.0)
    ) -> None:
        if self._origin is None:
            self._origin = t
        self._push_sums(t, values, weights)
        self.t.append(t)
        self.values.append(values)
        self.weights.append(weights)

    def time(self, index: int) -> float:
        return self.t[index - self._base]

    def slopes(self, lo: int, hi: int) -> tuple[float | None, float | None]:
        """Slope of each channel's least-squares line over samples lo..hi (inclusive); None for
        a channel whose window holds too little weight or too few distinct times."""
        a = self._sums[lo - self._base]
        b = self._sums[hi + 1 - self._base]
        return _slope(b[0] - a[0], b[1] - a[1], b[2] - a[2], b[3] - a[3], b[4] - a[4]), _slope(
            b[5] - a[5], b[6] - a[6], b[7] - a[7], b[8] - a[8], b[9] - a[9]
        )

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
        self._sums = [(0.0,) * 10]
        for t, values, weights in zip(self.t, self.values, self.weights, strict=True):
            self._push_sums(t, values, weights)


def _slope(n: float, st: float, stt: float, sy: float, sty: float) -> float | None:
    denominator = n * stt - st * st
    if n < 1.5 or denominator <= 1e-9 * max(1.0, n * n):
        return None
    return (n * sty - st * sy) / denominator
