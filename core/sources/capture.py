"""Live sources: a local camera by index, or a stream URL (RTSP, HTTP, ...), via cv2.VideoCapture.

Frames are numbered as they arrive and stamped with the time since the stream opened.
"""

import time
from collections.abc import Iterator
from typing import Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.errors import SourceError
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.sources.base import Source
from traffic3d.schemas import FrameMeta


class CameraSourceConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: Literal["camera"]
    index: int = Field(0, ge=0, description="the camera's device index")
    fps: float | None = Field(None, gt=0, description="frame rate, when the device does not report one")


class UrlSourceConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: Literal["url"]
    url: str = Field(min_length=1)
    fps: float | None = Field(None, gt=0, description="frame rate, when the stream does not report one")


class LiveCaptureSource(Source):
    live = True

    def __init__(self, config: CameraSourceConfig | UrlSourceConfig):
        if isinstance(config, CameraSourceConfig):
            target: int | str = config.index
            self.description = f"camera:{config.index}"
        else:
            target = config.url
            self.description = f"url:{config.url}"
        self._capture = cv2.VideoCapture(target)
        if not self._capture.isOpened():
            raise SourceError(f"{self.description} cannot be opened")
        fps = config.fps or self._capture.get(cv2.CAP_PROP_FPS) or 30.0
        width = int(self._capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(self._capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        if width <= 0 or height <= 0:
            raise SourceError(f"{self.description} reports no frame size")
        self.info = StreamInfo(self.description, float(fps), width, height)

    def frames(self) -> Iterator[tuple[FrameMeta, np.ndarray]]:
        start = time.monotonic()
        index = 0
        while True:
            ok, image = self._capture.read()
            if not ok:
                return
            height, width = image.shape[:2]
            meta = FrameMeta(
                frame=index,
                source=self.description,
                timestamp_s=time.monotonic() - start,
                width_px=width,
                height_px=height,
            )
            yield meta, image
            index += 1

    def close(self) -> None:
        self._capture.release()
