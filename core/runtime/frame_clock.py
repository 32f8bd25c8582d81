"""The media time of any frame seen so far, in memory that grows with the stream's gaps, not
its length: anchors are kept only where a frame's timestamp leaves the constant-rate line
through the last anchor (a dropped frame, a reconnect, a variable-rate file)."""

from bisect import bisect_right


class FrameClock:
    """The media time of any frame seen so far: an anchor is kept only where a frame's timestamp leaves the
    constant-rate line through the last anchor, and other frames are read off that line."""

    def __init__(self, fps: float):
        self.period_s = 1.0 / fps if fps > 0 else 0.0
        self.frames: list[int] = []
        self.times: list[float] = []

    def _predicted(self, frame: int) -> float | None:
        if not self.frames:
            return None
        k = bisect_right(self.frames, frame) - 1
        k = max(k, 0)
        return self.times[k] + (frame - self.frames[k]) * self.period_s

    def see(self, frame: int, timestamp_s: float) -> None:
        """Record a frame's timestamp (frames in increasing order: a frame at or after the last
        anchor is predicted from it, without a search; this runs at every frame)."""
        frames = self.frames
        if frames and frame >= frames[-1]:
            predicted: float | None = self.times[-1] + (frame - frames[-1]) * self.period_s
        else:
            predicted = self._predicted(frame)
        if predicted is None or abs(timestamp_s - predicted) > 0.25 * self.period_s:
            frames.append(frame)
            self.times.append(timestamp_s)

    def time_s(self, frame: int) -> float:
        """The media time of a frame: exact for frames seen, at the constant rate in between."""
        predicted = self._predicted(frame)
        return 0.0 if predicted is None else max(predicted, 0.0)
