"""Live sources: a local camera by index, or a stream URL (RTSP, HTTP, ...), via cv2.VideoCapture.

Frames are stamped with the time since the stream opened, and numbered from that time
(`round(t * fps)`), so a stall or a reconnection leaves a gap in the indices instead of
squeezing time. A URL stream that drops is reopened with exponential backoff (0.5 s doubling to
`backoff_max_s`) until `reconnect_for_s` have passed without a frame; each gap is recorded.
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
    reconnect_for_s: float = Field(60.0, ge=0, description="keep trying to reopen a dropped stream this long")
    backoff_max_s: float = Field(10.0, gt=0, description="longest wait between two tries")


class LiveCaptureSource(Source):
    live = True

    def __init__(self, config: CameraSourceConfig | UrlSourceConfig):
        self.config = config
        if isinstance(config, CameraSourceConfig):
            self.target: int | str = config.index
            self.description = f"camera:{config.index}"
        else:
            self.target = config.url
            self.description = f"url:{config.url}"
        self._capture = cv2.VideoCapture(self.target)
        if not self._capture.isOpened():
            raise SourceError(f"{self.description} cannot be opened")
        fps = config.fps or self._capture.get(cv2.CAP_PROP_FPS) or 30.0
        width = int(self._capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(self._capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        if width <= 0 or height <= 0:
            raise SourceError(f"{self.description} reports no frame size")
        self.info = StreamInfo(self.description, float(fps), width, height)
        self.gaps: list[dict] = []  # {"after_frame", "seconds", "reconnects"}

    def _reconnect(self) -> bool:
        """Reopen the stream with exponential backoff; False when the time allowed runs out."""
        c = self.config
        if not isinstance(c, UrlSourceConfig) or c.reconnect_for_s == 0:
            return False
        deadline = time.monotonic() + c.reconnect_for_s
        wait = 0.5
        tries = 0
        while time.monotonic() < deadline:
            self._capture.release()
            time.sleep(min(wait, max(0.0, deadline - time.monotonic())))
            tries += 1
            self._capture = cv2.VideoCapture(self.target)
            if self._capture.isOpened():
                self.reconnects = tries
                return True
            wait = min(wait * 2, c.backoff_max_s)
        return False

    def frames(self) -> Iterator[tuple[FrameMeta, np.ndarray]]:
        start = time.monotonic()
        previous = -1
        fps = self.info.fps
        while True:
            ok, image = self._capture.read()
            if not ok:
                lost_at = time.monotonic()
                if not self._reconnect():
                    return
                self.gaps.append(
                    {
                        "after_frame": previous,
                        "seconds": round(time.monotonic() - lost_at, 3),
                        "reconnects": getattr(self, "reconnects", 1),
                    }
                )
                continue
            t = time.monotonic() - start
            index = max(previous + 1, round(t * fps))
            previous = index
            height, width = image.shape[:2]
            yield (
                FrameMeta(
                    frame=index, source=self.description, timestamp_s=t, width_px=width, height_px=height
                ),
                image,
            )

    def close(self) -> None:
        self._capture.release()
