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

    @abstractmethod
    def frames(self) -> Iterator[tuple[FrameMeta, np.ndarray]]:
        """Yield (meta, BGR image) in strictly increasing frame order."""

    def close(self) -> None:  # noqa: B027 - most sources hold nothing
        """Release what the source holds."""

    def __enter__(self) -> "Source":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
