"""Progress on stderr: a bar with its rate and ETA where the total is known (a file source's
frames, a download's bytes), a throughput line where it is not (a live source). Shown only on a
terminal and not in quiet mode, so scripts and logs get clean output."""

import sys
import time


class Progress:
    """`unit` names what is counted; `scale` divides the counts for display (1e6 for MB)."""

    def __init__(
        self,
        total: int | None,
        quiet: bool = False,
        every_s: float = 0.5,
        unit: str = "frames",
        scale: float = 1.0,
        label: str = "",
    ):
        self.total = total
        self.enabled = not quiet and sys.stderr.isatty()
        self.every_s = every_s
        self.unit = unit
        self.scale = scale
        self.label = f"{label}: " if label else ""
        self.start = time.perf_counter()
        self.last = 0.0
        self.count = 0

    def _amount(self, n: float) -> str:
        return f"{n:.0f}" if self.scale == 1 else f"{n / self.scale:.1f}"

    def _rate(self, per_s: float, digits: int) -> str:
        if self.unit == "frames":
            return f"{per_s:.{digits}f} fps"
        return f"{per_s / self.scale:.1f} {self.unit}/s"

    def tick(self, amount: int = 1, dropped: int = 0) -> None:
        """Count `amount` more (and `dropped` frames); redraw the line at most every `every_s`."""
        self.count += amount
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < self.every_s and not (self.total and self.count >= self.total):
            return
        self.last = now
        per_s = self.count / max(now - self.start, 1e-9)
        if self.total:
            done = min(self.count / self.total, 1.0)
            bar = "#" * int(30 * done) + "." * (30 - int(30 * done))
            eta = (self.total - self.count) / per_s if per_s > 0 else 0.0
            line = (
                f"{self.label}[{bar}] {self._amount(self.count)}/{self._amount(self.total)} {self.unit}  "
                f"{self._rate(per_s, 0)}  ETA {max(eta, 0.0):.0f} s"
            )
        else:
            line = f"{self.label}{self._amount(self.count)} {self.unit}  {self._rate(per_s, 1)}  {dropped} dropped"
        sys.stderr.write("\r" + line)
        sys.stderr.flush()

    def close(self) -> None:
        """End the progress line."""
        if self.enabled and self.count:
            sys.stderr.write("\n")
