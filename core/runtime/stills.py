"""Frames of a live source kept as JPEG stills, so that its run's page has pictures.

A video file's run is drawn from the video, read again by frame number. A camera or a stream
cannot be read again, so without this its page drew boxes on grey. `Stills` keeps, in the run
directory's `stills/` folder, one frame every `every_s` (shrunk to at most `width_px` wide), each
named by its frame number:

- the stills of the last `held_s` are kept, and older ones deleted as new ones come, so that the
  folder holds minutes, not the day, of a camera;
- an event's still (the frame nearest its middle, the frame its thumbnail on the page shows) is
  kept for good. The rules decide an event seconds after it began, so `held_s` must cover that
  wait: an event decided later than that keeps the oldest still there is.

Each still is written to a temporary name and renamed, so the page never reads half a JPEG.
The page (`core/serve/run_view.py`) draws a frame from the still nearest it, with that still's
own frame's boxes.
"""

import os
from collections import deque
from pathlib import Path

import cv2
import numpy as np

from traffic3d.schemas import Event, FrameMeta

FOLDER = "stills"
JPEG_QUALITY = 80


def still_path(run_dir: Path, frame: int) -> Path:
    """Where a run keeps the still of `frame`."""
    return run_dir / FOLDER / f"{frame}.jpg"


def kept_frames(run_dir: Path) -> list[int]:
    """The frames a run has stills of, in order (none without the folder)."""
    folder = run_dir / FOLDER
    if not folder.is_dir():
        return []
    return sorted(int(p.stem) for p in folder.glob("*.jpg") if p.stem.isdigit())


class Stills:
    """The stills of one run (see the module docstring)."""

    def __init__(self, run_dir: Path, every_s: float, held_s: float, width_px: int):
        self.run_dir = run_dir
        self.every_s, self.held_s, self.width_px = every_s, held_s, width_px
        (run_dir / FOLDER).mkdir(exist_ok=True)
        self.held: deque[tuple[int, float]] = deque()  # (frame, time) of the stills on probation
        self.pinned: set[int] = set()  # the events' stills, kept for good
        self.next_s: float | None = None

    def see(self, meta: FrameMeta, image: np.ndarray | None) -> None:
        """A frame of the source: kept if a still is due, and the stills past `held_s` deleted."""
        if image is None or (self.next_s is not None and meta.timestamp_s < self.next_s):
            return
        self.next_s = meta.timestamp_s + self.every_s
        height, width = image.shape[:2]
        if width > self.width_px:
            size = (self.width_px, round(height * self.width_px / width))
            image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
        ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            return
        path = still_path(self.run_dir, meta.frame)
        temporary = path.with_suffix(".jpg.tmp")
        temporary.write_bytes(data.tobytes())
        os.replace(temporary, path)
        self.held.append((meta.frame, meta.timestamp_s))
        while self.held and self.held[0][1] < meta.timestamp_s - self.held_s:
            frame, _ = self.held.popleft()
            if frame not in self.pinned:
                still_path(self.run_dir, frame).unlink(missing_ok=True)

    def keep_for(self, events: list[Event]) -> None:
        """Keep for good the still nearest the middle of each event."""
        if not self.held:
            return
        for event in events:
            middle = (event.start_frame + event.end_frame) // 2
            self.pinned.add(min(self.held, key=lambda kept: abs(kept[0] - middle))[0])
