"""A run's frames read again by number, for whatever draws over them (the page, `render`).

A video file is decoded again: forward from where it was for a frame a little ahead (what a
page following a live run and `render` ask for), by a seek only for one far away (a seek
decodes from the keyframe before). An image folder gives its k-th file for frame k, as the
source numbered them. A camera or a stream cannot be read again: its run's stills
(`core/runtime/stills.py`) give the picture nearest the frame, which says which frame it is of,
so that a caller draws that frame's boxes over it.
"""

import threading
import time
from bisect import bisect_left
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.errors import Traffic3dError
from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.stills import kept_frames, still_path
from traffic3d.core.sources.images import image_files

SKIP_AHEAD_FRAMES = 90  # frames decoded forward rather than seeking
STILLS_RELIST_S = 0.5  # how often a live run's stills are listed again


class RunPictures:
    """The pictures of one run's frames, at the source's size (see the module docstring)."""

    def __init__(self, run_dir: Path, source: dict, size: tuple[int, int]):
        """`source`: the run's source config (as its manifest resolved it); `size`: its frames'."""
        self.run_dir = Path(run_dir)
        self.size = size
        self.kind = source.get("kind")
        self.video = Path(source["path"]) if self.kind == "video" and source.get("path") else None
        self.images = (
            image_files(Path(source["path"]), source.get("pattern", "*"))
            if self.kind == "images" and Path(source.get("path", "")).is_dir()
            else []
        )
        self._lock = threading.Lock()
        self._capture: cv2.VideoCapture | None = None
        self._position = 0
        self._stills: list[int] = []
        self._stills_listed_s = 0.0

    @property
    def available(self) -> str | None:
        """What the pictures come from: "video", "images", "stills", or None (nothing to read)."""
        if self.video is not None and self.video.is_file():
            return "video"
        if self.images:
            return "images"
        return "stills" if self._still_near(0) is not None else None

    def picture(self, frame: int) -> tuple[np.ndarray, int] | None:
        """The picture of `frame` and the frame it is of (a still's may be another), or None."""
        if self.video is not None:
            image = self._decoded(frame)
            return None if image is None else (image, frame)
        if self.images:
            if not 0 <= frame < len(self.images):
                return None
            image = cv2.imread(str(self.images[frame]), cv2.IMREAD_COLOR)
            return None if image is None else (self._sized(image), frame)
        kept = self._still_near(frame)
        image = None if kept is None else cv2.imread(str(still_path(self.run_dir, kept)), cv2.IMREAD_COLOR)
        return None if kept is None or image is None else (self._sized(image), kept)  # None: deleted as read

    def close(self) -> None:
        """Release the video, if one is open."""
        with self._lock:
            if self._capture is not None:
                self._capture.release()
                self._capture = None

    def _sized(self, image: np.ndarray) -> np.ndarray:
        if (image.shape[1], image.shape[0]) == self.size:
            return image
        return cv2.resize(image, self.size, interpolation=cv2.INTER_LINEAR)

    def _decoded(self, frame: int) -> np.ndarray | None:
        if self.video is None or not self.video.is_file():
            return None
        with self._lock:
            capture = self._capture
            if capture is None:
                capture = self._capture = cv2.VideoCapture(str(self.video))
                self._position = 0
            ahead = frame - self._position
            if not 0 <= ahead <= SKIP_AHEAD_FRAMES:
                capture.set(cv2.CAP_PROP_POS_FRAMES, frame)
                ahead = 0
            for _ in range(ahead):
                capture.grab()
            ok, image = capture.read()
            self._position = frame + 1
        return image if ok else None

    def _still_near(self, frame: int) -> int | None:
        """The kept still nearest `frame`; the folder is listed again when a frame past the last
        one listed is asked for (a live run keeps new ones), or every STILLS_RELIST_S."""
        with self._lock:
            stale = time.monotonic() - self._stills_listed_s > STILLS_RELIST_S
            if not self._stills or frame > self._stills[-1] or stale:
                self._stills = kept_frames(self.run_dir)
                self._stills_listed_s = time.monotonic()
            stills = self._stills
        if not stills:
            return None
        k = bisect_left(stills, frame)
        return min(stills[max(0, k - 1) : k + 1], key=lambda kept: abs(kept - frame))


def run_picture(run_dir: Path, frame: int = 0) -> np.ndarray | None:
    """The picture of frame `frame` of a run (its video's frame, its image, or the still
    nearest it), at the source's size; None where the run has none to read (a camera whose
    stills were not kept, a video moved away, a manifest that cannot be read)."""
    try:
        manifest = read_manifest(Path(run_dir))
    except Traffic3dError:
        return None
    if manifest.source is None:
        return None
    size = (manifest.source.width_px, manifest.source.height_px)
    pictures = RunPictures(Path(run_dir), manifest.config.get("source") or {}, size)
    try:
        found = pictures.picture(frame)
    finally:
        pictures.close()
    return None if found is None else found[0]
