"""A video file through cv2.VideoCapture, with frame indices from the container's timestamps.

Some containers (MEVA's AVI files among them) make the decoder skip frames now and then.
Counting decoded frames would then shift every later index; the index is instead read off the
frame's presentation time, `round((t - t0) * fps)` with t0 the first frame's time (AVI files
often start at a decoder delay of a few frames), whenever the container gives increasing times.
"""

import os
from collections.abc import Iterator
from typing import Literal

# FFmpeg's own complaints ("moov atom not found") would precede our one-line error; our errors
# say what failed. Set before the first capture opens; a user's own setting wins.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.errors import SourceError
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.core.sources.base import Source
from traffic3d.schemas import FrameMeta


class VideoSourceConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: Literal["video"]
    path: ConfigPath
    fps: float | None = Field(
        None,
        gt=0,
        description="the clip's real frame rate, where the file's tag is known to be wrong (a recorder "
        "that keeps every other frame): frames are still counted by the file's times, and timed by this",
    )


def frame_index_from_time(timestamp_s: float, fps: float, previous: int | None) -> int:
    """The frame index a presentation time stands for; falls back to counting when the times
    do not increase (no timestamps, or a container that repeats them)."""
    index = round(timestamp_s * fps)
    if previous is not None and index <= previous:
        return previous + 1
    return index


class VideoFileSource(Source):
    def __init__(self, config: VideoSourceConfig):
        self.path = config.path
        self.description = f"video:{self.path}"
        if not self.path.is_file():
            raise SourceError(f"video file {self.path} does not exist")
        self._capture = cv2.VideoCapture(str(self.path))
        if not self._capture.isOpened():
            raise SourceError(f"video file {self.path} cannot be opened (not a video, or no codec)")
        fps = self._capture.get(cv2.CAP_PROP_FPS)
        width = int(self._capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(self._capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        if not fps or fps <= 0 or width <= 0 or height <= 0:
            raise SourceError(f"video file {self.path} reports no frame rate or size")
        self.tagged_fps = float(fps)
        self.info = StreamInfo(self.description, float(config.fps or fps), width, height)
        count = int(self._capture.get(cv2.CAP_PROP_FRAME_COUNT))
        self.frames_total = count if count > 0 else None

    def frames(self) -> Iterator[tuple[FrameMeta, np.ndarray]]:
        previous: int | None = None
        first_time_s: float | None = None
        tagged, fps = self.tagged_fps, self.info.fps
        while True:
            ok, image = self._capture.read()
            if not ok:
                if previous is None:
                    raise SourceError(f"video file {self.path}: no frame could be decoded")
                return
            timestamp_s = max(self._capture.get(cv2.CAP_PROP_POS_MSEC) / 1000.0, 0.0)
            if first_time_s is None:
                first_time_s = timestamp_s
            index = frame_index_from_time(timestamp_s - first_time_s, tagged, previous)
            previous = index
            height, width = image.shape[:2]
            meta = FrameMeta(
                frame=index,
                source=self.description,
                timestamp_s=index / fps,
                width_px=width,
                height_px=height,
            )
            yield meta, image

    def close(self) -> None:
        self._capture.release()
