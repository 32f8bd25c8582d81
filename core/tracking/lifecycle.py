"""Tracked boxes and their lifecycle (tentative, confirmed, lost, deleted), shared by the `iou`
and `deepsort` trackers: the per-track book-keeping, the filters of all tracks in one
`BoxFilterBank`, and the Track records they report. The filter runs in frame steps; image
velocities are reported in pixels per second."""

from collections import deque

import numpy as np
from pydantic import TypeAdapter

from traffic3d.core.tracking.boxes import xyxy_to_xyah
from traffic3d.core.tracking.kalman import BoxFilterBank
from traffic3d.schemas import Detection, Track, TrackState

# one validator call for a frame's records (the same validation as building each Track)
_TRACKS = TypeAdapter(list[Track])


class TrackedBox:
    """One track's book-keeping; its filter is the bank row of the same position."""

    __slots__ = ("class_name", "confirmed", "contour", "gallery", "hits", "time_since_update", "track_id")

    def __init__(self, track_id: int, detection: Detection, gallery_size: int):
        self.track_id = track_id
        self.hits = 1
        self.time_since_update = 0
        self.confirmed = False
        self.class_name = detection.class_name
        self.contour = detection.contour_px
        self.gallery: deque[np.ndarray] = deque(maxlen=gallery_size)
        self._remember(detection)

    def _remember(self, detection: Detection) -> None:
        if detection.appearance is not None:
            v = np.asarray(detection.appearance, np.float64)
            norm = np.linalg.norm(v)
            if norm > 0:
                self.gallery.append(v / norm)

    def updated(self, detection: Detection, n_init: int) -> None:
        """Book-keeping of a match; the filter itself is updated in the bank."""
        self.hits += 1
        self.time_since_update = 0
        self.class_name = detection.class_name
        self.contour = detection.contour_px
        self.confirmed |= self.hits >= n_init
        self._remember(detection)

    @property
    def state(self) -> TrackState:
        if not self.confirmed:
            return TrackState.TENTATIVE
        return TrackState.LOST if self.time_since_update > 0 else TrackState.CONFIRMED


class BoxTrackerBase:
    """What both box trackers keep between frames: the frame rate, the live tracks and their
    filters (same order), the next id."""

    def start(self, fps: float) -> None:
        self.fps = fps
        self.tracks: list[TrackedBox] = []
        self.bank = BoxFilterBank(1.0)
        self.next_id = 1

    def spawn(self, detection: Detection, gallery_size: int) -> None:
        self.tracks.append(TrackedBox(self.next_id, detection, gallery_size))
        self.bank.add(xyxy_to_xyah(np.array(detection.box_px))[0])
        self.next_id += 1

    def predict(self) -> None:
        """One prediction step for every track."""
        self.bank.predict()
        for t in self.tracks:
            t.time_since_update += 1

    def update(self, matches: list[tuple[int, Detection]], n_init: int) -> None:
        """Update each matched track (by position) with its detection."""
        if not matches:
            return
        rows = [i for i, _ in matches]
        self.bank.update(rows, xyxy_to_xyah(np.array([d.box_px for _, d in matches])))
        for i, d in matches:
            self.tracks[i].updated(d, n_init)

    def prune(self, max_age: int) -> None:
        """Drop tentative tracks that missed a frame and confirmed ones unseen for max_age frames."""
        keep = [
            (t.confirmed and t.time_since_update <= max_age) or (not t.confirmed and t.time_since_update == 0)
            for t in self.tracks
        ]
        if all(keep):
            return
        self.tracks = [t for t, k in zip(self.tracks, keep, strict=True) if k]
        self.bank.keep(np.array(keep, bool))

    def records(self, frame: int) -> list[Track]:
        """Every track's record for this frame, boxes and velocities computed for all at once."""
        if not self.tracks:
            return []
        rate = self.bank.rate
        boxes = self.bank.boxes()
        boxes[:, 2:] = np.maximum(boxes[:, 2:], boxes[:, :2] + 1e-3)
        velocities = np.column_stack([rate[:, 0] * self.fps, (rate[:, 1] + rate[:, 3] / 2) * self.fps])
        return _TRACKS.validate_python(
            [
                {
                    "frame": frame,
                    "track_id": t.track_id,
                    "box_px": box,
                    "state": t.state,
                    "class_name": t.class_name,
                    "velocity_pxps": v,
                    "contour_px": t.contour if t.time_since_update == 0 else None,
                }
                for t, box, v in zip(self.tracks, boxes.tolist(), velocities.tolist(), strict=True)
            ]
        )
