"""Progress on stderr: a bar with fps and ETA for file sources, a throughput line for live ones.
Shown only on a terminal and not in quiet mode, so scripts and logs get clean output."""

import sys
import time


class Progress:
    def __init__(self, total: int | None, quiet: bool = False, every_s: float = 0.5):
        self.total = total
        self.enabled = not quiet and sys.stderr.isatty()
        self.every_s = every_s
        self.start = time.perf_counter()
        self.last = 0.0
        self.count = 0

    def tick(self, dropped: int = 0) -> None:
        self.count += 1
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < self.every_s:
            return
        self.last = now
        elapsed = max(now - self.start, 1e-9)
        fps = self.count / elapsed
        if self.total:
            done = min(self.count / self.total, 1.0)
            bar = "#" * int(30 * done) + "." * (30 - int(30 * done))
            eta = (self.total - self.count) / fps if fps > 0 else 0.0
            line = f"[{bar}] {self.count}/{self.total} frames  {fps:.0f} fps  ETA {eta:.0f} s"
        else:
            line = f"{self.count} frames  {fps:.1f} fps  {dropped} dropped"
        sys.stderr.write("\r" + line)
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.count:
            sys.stderr.write("\n")
