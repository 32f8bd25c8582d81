"""What every source provides."""

from abc import ABC, abstractmethod
from collections.abc import Iterator

import numpy as np

from traffic3d.core.hooks import StreamInfo
from traffic3d.schemas import FrameMeta


class Source(ABC):
    """An opened source. Iterate `frames()` once; `close()` releases the device or file."""

    live: bool = False  # a camera or stream: it cannot be resumed or re-read
    frames_total: int | None = None  # how many frames, when known (for progress)
    description: str
    info: StreamInfo
    MAX_GAPS = 100

    def __init__(self) -> None:
        self.gaps: list[dict] = []  # the first MAX_GAPS frames missing or streams lost, for the manifest
        self.gap_count = 0

    def record_gap(self, gap: dict) -> None:
        """Note frames that did not come (a stream outage, a damaged stretch of a file)."""
        self.gap_count += 1
        if len(self.gaps) < self.MAX_GAPS:
            self.gaps.append(gap)

    @abstractmethod
    def frames(self) -> Iterator[tuple[FrameMeta, np.ndarray | None]]:
        """Yield (meta, BGR image) in strictly increasing frame order; the image is None from a
        source that has no pixels (a timeline)."""

    def close(self) -> None:  # noqa: B027 - most sources hold nothing
        """Release what the source holds."""

    def __enter__(self) -> "Source":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
