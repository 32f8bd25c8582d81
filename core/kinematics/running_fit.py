"""Least-squares lines over arbitrary windows of a growing two-channel series, in O(1) a window.

For each of the two channels, prefix sums of w, w t, w t^2, w y and w t y (w a per-sample,
per-channel weight; 0 leaves a sample out of that channel) let the slope of the least-squares
line over any index range be read off directly. Times enter relative to an origin that moves
forward when the series is trimmed, and the sums are rebuilt then, so precision does not decay
on long tracks. Indices stay absolute across trims. (Two channels is every use here: x and y, or
speed and heading; the arithmetic is written out for them, as this is the event stage's inner loop.)
"""


class RunningFit:
    """A series of samples (t, a, b, wa, wb) with prefix sums for window fits."""

    __slots__ = ("_origin", "_sums", "end", "first", "samples")

    def __init__(self):
        self.first = 0  # absolute index of samples[0]
        self.end = 0  # absolute index one past the last sample
        self._origin: float | None = None
        self.samples: list[tuple[float, float, float, float, float]] = []  # (t, a, b, wa, wb)
        self._sums: list[tuple[float, ...]] = [(0.0,) * 10]

    def __len__(self) -> int:
        return self.end

    def append(self, t: float, a: float, b: float, wa: float = 1.0, wb: float = 1.0) -> None:
        """Add the sample (t, (a, b)) with weights (wa, wb)."""
        if self._origin is None:
            self._origin = t
        n0, t0, tt0, y0, ty0, n1, t1, tt1, y1, ty1 = self._sums[-1]
        r = t - self._origin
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
        self.end += 1
        self.samples.append((t, a, b, wa, wb))

    def sample(self, index: int) -> tuple[float, float, float, float, float]:
        """Sample `index` (absolute) as it was added: (t, a, b, wa, wb)."""
        return self.samples[index - self.first]

    def slopes(self, lo: int, hi: int) -> tuple[float | None, float | None]:
        """Slope of each channel's least-squares line over samples lo..hi (inclusive); None for
        a channel whose window holds too little weight or too few distinct times."""
        a0, a1, a2, a3, a4, a5, a6, a7, a8, a9 = self._sums[lo - self.first]
        b0, b1, b2, b3, b4, b5, b6, b7, b8, b9 = self._sums[hi + 1 - self.first]
        # slope = (n sty - st sy) / (n stt - st^2), written out for both channels (inner loop);
        # a window needs weight 1.5 or more and distinct times (n >= 1.5, so max(1, n^2) = n^2)
        n, st = b0 - a0, b1 - a1
        d = n * (b2 - a2) - st * st
        first = (n * (b4 - a4) - st * (b3 - a3)) / d if n >= 1.5 and d > 1e-9 * n * n else None
        n, st = b5 - a5, b6 - a6
        d = n * (b7 - a7) - st * st
        second = (n * (b9 - a9) - st * (b8 - a8)) / d if n >= 1.5 and d > 1e-9 * n * n else None
        return first, second

    def trim(self, keep_from: int) -> None:
        """Forget samples before absolute index `keep_from` (in large steps, amortised)."""
        drop = keep_from - self.first
        if drop < 64 or drop * 2 < len(self.samples):
            return
        kept = self.samples[drop:]
        self.first = self.end = keep_from
        self._origin = None
        self.samples = []
        self._sums = [(0.0,) * 10]
        for sample in kept:
            self.append(*sample)
