"""Live sources: a local camera by index, or a stream URL (RTSP, HTTP, ...), via cv2.VideoCapture.

Frames are stamped with the time since the stream opened, and numbered from that time
(`round(t * fps)`), so a stall or a reconnection leaves a gap in the indices instead of
squeezing time. With `seconds`, the source ends that long after it opened (a stretch of a live
camera's traffic: `calibrate --auto URL`). A URL stream that drops is reopened with exponential backoff (0.5 s doubling to
`backoff_max_s`) until `reconnect_for_s` have passed without a frame; each gap is recorded, and
a stream that does not come back ends the source with a warning. Opening and reading give up
after `timeout_s` (FFmpeg's own default is 30 s), so the deadline holds. A URL of a finite file
(HTTP of an MP4) that reaches its last frame has ended; that is not a drop.
"""

import time
import warnings
from collections.abc import Iterator
from typing import Literal

import cv2
import numpy as np
from pydantic import ConfigDict, Field

from traffic3d.core.errors import SourceError, Traffic3dWarning
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.sources.base import Source
from traffic3d.core.sources.view_guard import GuardedSourceConfig
from traffic3d.schemas import FrameMeta

END_FRAMES = 5  # a finite stream that stops this close to its frame count has ended


def open_stream(url: str, timeout_s: float) -> cv2.VideoCapture:
    """A stream URL through FFmpeg, whose opening and each read give up after `timeout_s`."""
    ms = max(1, round(timeout_s * 1000))
    return cv2.VideoCapture(
        url, cv2.CAP_FFMPEG, [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv2.CAP_PROP_READ_TIMEOUT_MSEC, ms]
    )


class CameraSourceConfig(GuardedSourceConfig):
    """A local camera device as a live source."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["camera"]
    index: int = Field(0, ge=0, description="the camera's device index")
    fps: float | None = Field(None, gt=0, description="frame rate, when the device does not report one")
    seconds: float | None = Field(None, gt=0, description="end the source after this long (None: never)")


class UrlSourceConfig(GuardedSourceConfig):
    """A stream URL (RTSP, HTTP, HLS) as a live source, reopened with backoff when it drops."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["url"]
    url: str = Field(min_length=1)
    fps: float | None = Field(None, gt=0, description="frame rate, when the stream does not report one")
    seconds: float | None = Field(None, gt=0, description="end the source after this long (None: never)")
    reconnect_for_s: float = Field(60.0, ge=0, description="keep trying to reopen a dropped stream this long")
    backoff_max_s: float = Field(10.0, gt=0, description="longest wait between two tries")
    timeout_s: float = Field(10.0, gt=0, description="give up opening or reading the stream after this long")


class LiveCaptureSource(Source):
    """A live source read by OpenCV: frames are numbered by their capture time, so a stall or a reconnection
    leaves a gap in the indices, recorded with its cause."""

    live = True

    def __init__(self, config: CameraSourceConfig | UrlSourceConfig):
        super().__init__()
        self.config = config
        if isinstance(config, CameraSourceConfig):
            self.target: int | str = config.index
            self.description = f"camera:{config.index}"
        else:
            self.target = config.url
            self.description = f"url:{config.url}"
        self._capture = self._open(getattr(config, "timeout_s", None))
        if not self._capture.isOpened():
            raise SourceError(f"{self.description} cannot be opened")
        fps = config.fps or self._capture.get(cv2.CAP_PROP_FPS) or 30.0
        width = int(self._capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(self._capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        if width <= 0 or height <= 0:
            raise SourceError(f"{self.description} reports no frame size")
        self.info = StreamInfo(self.description, float(fps), width, height)

    def _open(self, timeout_s: float | None) -> cv2.VideoCapture:
        if isinstance(self.target, int) or timeout_s is None:
            return cv2.VideoCapture(self.target)
        return open_stream(self.target, timeout_s)

    def _reconnect(self) -> int | None:
        """Reopen the stream with exponential backoff, within `reconnect_for_s`; the number of
        tries it took, or None when the time allowed ran out."""
        c = self.config
        if not isinstance(c, UrlSourceConfig) or c.reconnect_for_s == 0:
            return None
        deadline = time.monotonic() + c.reconnect_for_s
        wait = 0.5
        tries = 0
        while time.monotonic() < deadline:
            self._capture.release()
            time.sleep(min(wait, max(0.0, deadline - time.monotonic())))
            left = deadline - time.monotonic()
            if left <= 0:
                break
            tries += 1
            self._capture = self._open(min(c.timeout_s, left))
            if self._capture.isOpened():
                return tries
            wait = min(wait * 2, c.backoff_max_s)
        return None

    def _at_end(self) -> bool:
        """A finite stream (a file over HTTP) read to its last frames: within END_FRAMES of the
        count its container gives (an AVI's index can count a frame or two that never
        decode), which a reconnection would only replay from the start."""
        total = self._capture.get(cv2.CAP_PROP_FRAME_COUNT)
        return 0 < total < 1e12 and self._capture.get(cv2.CAP_PROP_POS_FRAMES) >= total - END_FRAMES

    def read(self) -> Iterator[tuple[FrameMeta, np.ndarray]]:
        """Yield frames as they are captured, numbered by their time since the first; a dropped stream is
        reopened within `reconnect_for_s`."""
        start = time.monotonic()
        previous = -1
        fps = self.info.fps
        while True:
            ok, image = self._capture.read()
            if not ok:
                if previous >= 0 and self._at_end():
                    return  # the stream's last frame: an end, not a drop
                lost_at = time.monotonic()
                tries = self._reconnect()
                gap = {"after_frame": previous, "seconds": round(time.monotonic() - lost_at, 3)}
                if tries is None:
                    self.record_gap({**gap, "reopened": False})
                    warnings.warn(
                        f"{self.description}: the stream dropped after frame {previous} and did not "
                        f"come back within {getattr(self.config, 'reconnect_for_s', 0):g} s; the source ends",
                        Traffic3dWarning,
                        stacklevel=2,
                    )
                    return
                self.record_gap({**gap, "reopened": True, "reconnects": tries})
                continue
            t = time.monotonic() - start
            if self.config.seconds is not None and t >= self.config.seconds:
                return  # the stretch asked for is over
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
        """Release the capture."""
        self._capture.release()
