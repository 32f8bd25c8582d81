"""A timeline: frames with times and a size but no pixels, for runs whose tracks come from
annotations (the MEVA benchmark) rather than from a detector. Each frame's image is None."""

from collections.abc import Iterator
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import StreamInfo
from traffic3d.core.sources.base import Source
from traffic3d.schemas import FrameMeta


class TimelineSourceConfig(BaseModel):
    """Frames without pixels: a timeline for records that come from elsewhere (replayed detections, annotated
    tracks)."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["timeline"]
    name: str = Field(min_length=1, description="what the frames belong to, e.g. a clip name")
    frames: int = Field(ge=0)
    fps: float = Field(gt=0)
    width_px: int = Field(gt=0)
    height_px: int = Field(gt=0)


class TimelineSource(Source):
    """The frames of a timeline: their numbers, times and size, with no image."""

    def __init__(self, config: TimelineSourceConfig):
        super().__init__()
        self.config = config
        self.description = f"timeline:{config.name}"
        self.info = StreamInfo(self.description, config.fps, config.width_px, config.height_px)
        self.frames_total = config.frames

    def read(self) -> Iterator[tuple[FrameMeta, np.ndarray | None]]:
        """Yield the timeline's frames, with no image."""
        c = self.config
        for index in range(c.frames):
            yield (
                FrameMeta(
                    frame=index,
                    source=self.description,
                    timestamp_s=index / c.fps,
                    width_px=c.width_px,
                    height_px=c.height_px,
                ),
                None,
            )
