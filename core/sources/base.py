"""What every source provides."""

from abc import ABC, abstractmethod
from collections.abc import Iterator

import numpy as np

from traffic3d.core.hooks import StreamInfo
from traffic3d.core.sources.view_guard import ViewGuard
from traffic3d.schemas import FrameMeta


class Source(ABC):
    """An opened source. Iterate `frames()` once; `close()` releases the device or file.
    A source reads its frames in `read()`; `frames()` gives them stamped by the view guard
    (`view_guard.py`), where the source has one."""

    live: bool = False  # a camera or stream: it cannot be resumed or re-read
    frames_total: int | None = None  # how many frames, when known (for progress)
    description: str
    info: StreamInfo
    MAX_GAPS = 100

    def __init__(self) -> None:
        self.view_guard: ViewGuard | None = None  # set by `open_source` from the config
        self.gaps: list[dict] = []  # the first MAX_GAPS frames missing or streams lost, for the manifest
        self.gap_count = 0

    def record_gap(self, gap: dict) -> None:
        """Note frames that did not come (a stream outage, a damaged stretch of a file)."""
        self.gap_count += 1
        if len(self.gaps) < self.MAX_GAPS:
            self.gaps.append(gap)

    def frames(self) -> Iterator[tuple[FrameMeta, np.ndarray | None]]:
        """(meta, BGR image) in strictly increasing frame order, each meta saying whether the
        camera still holds its first view (where the source has a view guard)."""
        guard = self.view_guard
        for meta, image in self.read():
            yield (meta if guard is None or image is None else guard.stamp(meta, image)), image

    @abstractmethod
    def read(self) -> Iterator[tuple[FrameMeta, np.ndarray | None]]:
        """Yield (meta, BGR image) in strictly increasing frame order; the image is None from a
        source that has no pixels (a timeline)."""

    def close(self) -> None:  # noqa: B027 - most sources hold nothing
        """Release what the source holds."""

    def __enter__(self) -> "Source":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
