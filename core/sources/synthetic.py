"""A synthetic pattern source: grey frames with bright squares moving across them.

Needs no file, so it serves benchmarks, tests and the embedded default config. The squares
move deterministically, so every run of the same config sees the same pixels.
"""

import time
from collections.abc import Iterator
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import StreamInfo
from traffic3d.core.sources.base import Source
from traffic3d.schemas import FrameMeta


class SyntheticSourceConfig(BaseModel):
    """Moving squares on grey: a source with no file, for the spine's tests and benchmarks."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["synthetic"]
    frames: int = Field(300, ge=0)
    width_px: int = Field(320, gt=0)
    height_px: int = Field(240, gt=0)
    fps: float = Field(30.0, gt=0)
    objects: int = Field(3, ge=0, description="how many squares move across the frame")
    delay_s: float = Field(0.0, ge=0, description="sleep per frame, to stand in for a slow camera")


def draw_pattern(config: SyntheticSourceConfig, index: int) -> np.ndarray:
    """Frame `index` of the synthetic pattern."""
    image = np.full((config.height_px, config.width_px, 3), 96, np.uint8)
    side = max(4, config.height_px // 12)
    for k in range(config.objects):
        speed_px = 2 + k
        x = (index * speed_px + k * 53) % max(1, config.width_px - side)
        y = (config.height_px // (config.objects + 1)) * (k + 1) - side // 2
        image[max(0, y) : y + side, x : x + side] = 230
    return image


class SyntheticSource(Source):
    """The frames of the synthetic pattern."""

    def __init__(self, config: SyntheticSourceConfig):
        super().__init__()
        self.config = config
        self.description = f"synthetic:{config.width_px}x{config.height_px}x{config.frames}"
        self.info = StreamInfo(self.description, config.fps, config.width_px, config.height_px)
        self.frames_total = config.frames

    def read(self) -> Iterator[tuple[FrameMeta, np.ndarray]]:
        """Yield the pattern's frames."""
        c = self.config
        for index in range(c.frames):
            if c.delay_s:
                time.sleep(c.delay_s)
            meta = FrameMeta(
                frame=index,
                source=self.description,
                timestamp_s=index / c.fps,
                width_px=c.width_px,
                height_px=c.height_px,
            )
            yield meta, draw_pattern(c, index)
