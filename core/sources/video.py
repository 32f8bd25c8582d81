"""A video file through cv2.VideoCapture, with frame indices from the container's timestamps.

Some containers (MEVA's AVI files among them) make the decoder skip frames now and then.
Counting decoded frames would then shift every later index; the index is instead read off the
frame's presentation time, `round((t - t0) * fps)` with t0 the first frame's time (AVI files
often start at a decoder delay of a few frames), whenever the container gives increasing times.

Damage is reported, never hidden: a jump in the times is recorded as a gap (the frames it
skips), and a file that ends well short of the frame count its container lists (cut, or with
garbage inside, after which the demuxer's times may run behind the pictures) ends with a
warning naming both counts and the last frame read.
"""

import warnings
from collections.abc import Iterator
from typing import Literal

import cv2
import numpy as np
from pydantic import ConfigDict, Field

from traffic3d.core.errors import SourceError, Traffic3dWarning
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.core.sources.base import Source
from traffic3d.core.sources.view_guard import GuardedSourceConfig
from traffic3d.schemas import FrameMeta

COUNT_SLACK_FRAMES = 3
"""Frames a decoder may hold back at the end of a sound file (AVI decoder delay) before the
shortfall against the container's count is damage."""


class VideoSourceConfig(GuardedSourceConfig):
    """A video file as a source."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["video"]
    path: ConfigPath
    fps: float | None = Field(
        None,
        gt=0,
        description="the clip's real frame rate, where the file's tag is known to be wrong (a recorder "
        "that keeps every other frame): frames are still counted by the file's times, and timed by this",
    )
    seconds: float | None = Field(
        None, gt=0, description="read only the first this many seconds of the video"
    )


def frame_index_from_time(timestamp_s: float, fps: float, previous: int | None) -> int:
    """The frame index a presentation time stands for; falls back to counting when the times
    do not increase (no timestamps, or a container that repeats them)."""
    index = round(timestamp_s * fps)
    if previous is not None and index <= previous:
        return previous + 1
    return index


class VideoFileSource(Source):
    """The frames of a video file, decoded by OpenCV; a file cut short or damaged is warned of with how many
    frames could be decoded."""

    def __init__(self, config: VideoSourceConfig):
        super().__init__()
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
        # the frame at `seconds` is the first not read (rounded: a tag of 60.0002 fps is 60)
        self.stop_frame = None if config.seconds is None else round(config.seconds * self.info.fps)
        if self.stop_frame is not None and self.frames_total is not None:
            self.frames_total = min(self.frames_total, self.stop_frame)

    def read(self) -> Iterator[tuple[FrameMeta, np.ndarray]]:
        """Yield the video's frames in order, numbered by their container timestamps (a gap in them is
        recorded); a video that ends before its container says is warned of."""
        previous: int | None = None
        first_time_s: float | None = None
        tagged, fps = self.tagged_fps, self.info.fps
        decoded = 0
        while True:
            ok, image = self._capture.read()
            if not ok:
                if previous is None:
                    raise SourceError(f"video file {self.path}: no frame could be decoded")
                self._check_complete(decoded, previous)
                return
            decoded += 1
            timestamp_s = max(self._capture.get(cv2.CAP_PROP_POS_MSEC) / 1000.0, 0.0)
            if first_time_s is None:
                first_time_s = timestamp_s
            index = frame_index_from_time(timestamp_s - first_time_s, tagged, previous)
            if previous is not None and index > previous + 1:
                self.record_gap({"after_frame": previous, "frames_missing": index - previous - 1})
            if self.stop_frame is not None and index >= self.stop_frame:
                return  # as far as asked: not a cut file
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

    def _check_complete(self, decoded: int, last_frame: int) -> None:
        listed = self.frames_total
        missing = 0 if listed is None else listed - decoded - sum(g["frames_missing"] for g in self.gaps)
        if missing > max(COUNT_SLACK_FRAMES, 0.01 * (listed or 0)):
            self.record_gap({"after_frame": last_frame, "frames_missing": missing, "end": True})
            warnings.warn(
                f"video file {self.path}: its container lists {listed} frames, {decoded} could be "
                f"decoded (the last is frame {last_frame}); the file is cut or damaged, and frame "
                "numbers after a damaged stretch may run behind",
                Traffic3dWarning,
                stacklevel=2,
            )

    def close(self) -> None:
        """Release the capture."""
        self._capture.release()
