"""A tracked box: its Kalman filter, its lifecycle (tentative, confirmed, lost, deleted) and what
it reports, shared by the `iou` and `deepsort` trackers. The filter runs in frame steps; image
velocities are reported in pixels per second."""

from collections import deque

import numpy as np

from traffic3d.core.tracking.boxes import xyxy_to_xyah
from traffic3d.core.tracking.kalman import mahalanobis_sq_many, new_box_filter, predict_many, update_many
from traffic3d.schemas import Detection, Track, TrackState


class TrackedBox:
    def __init__(self, track_id: int, detection: Detection, gallery_size: int):
        self.track_id = track_id
        self.kf = new_box_filter(xyxy_to_xyah(np.array(detection.box_px))[0], 1.0)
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
        """Book-keeping of a match; the filter itself is updated with the others (`update_tracks`)."""
        self.hits += 1
        self.time_since_update = 0
        self.class_name = detection.class_name
        self.contour = detection.contour_px
        self.confirmed |= self.hits >= n_init
        self._remember(detection)

    @property
    def box(self) -> tuple[float, float, float, float]:
        cx, cy, a, h = self.kf.x[:4, 0].tolist()
        w = a * h
        return (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)


def track_records(tracks: list[TrackedBox], frame: int, fps: float) -> list[Track]:
    """Every track's record for this frame, boxes and velocities computed for all at once."""
    if not tracks:
        return []
    x = np.stack([t.kf.x[:, 0] for t in tracks])
    w = x[:, 2] * x[:, 3]
    boxes = np.column_stack(
        [x[:, 0] - w / 2, x[:, 1] - x[:, 3] / 2, x[:, 0] + w / 2, x[:, 1] + x[:, 3] / 2]
    ).tolist()
    velocities = np.column_stack([x[:, 4] * fps, (x[:, 5] + x[:, 7] / 2) * fps]).tolist()
    out = []
    for t, (x1, y1, x2, y2), (vx, vy) in zip(tracks, boxes, velocities, strict=True):
        if not t.confirmed:
            state = TrackState.TENTATIVE
        elif t.time_since_update > 0:
            state = TrackState.LOST
        else:
            state = TrackState.CONFIRMED
        out.append(
            Track(
                frame=frame,
                track_id=t.track_id,
                box_px=(x1, y1, max(x2, x1 + 1e-3), max(y2, y1 + 1e-3)),
                state=state,
                class_name=t.class_name,
                velocity_pxps=(vx, vy),
                contour_px=t.contour if t.time_since_update == 0 else None,
            )
        )
    return out


def predict_tracks(tracks: list[TrackedBox]) -> None:
    """One prediction step for every track, all filters at once."""
    predict_many([t.kf for t in tracks])
    for t in tracks:
        t.time_since_update += 1


def update_tracks(pairs: list[tuple[TrackedBox, Detection]], n_init: int) -> None:
    """Update each track with its matched detection, all filters at once."""
    if not pairs:
        return
    update_many([t.kf for t, _ in pairs], xyxy_to_xyah(np.array([d.box_px for _, d in pairs])))
    for t, d in pairs:
        t.updated(d, n_init)


def mahalanobis_tracks(tracks: list[TrackedBox], measurements: np.ndarray) -> np.ndarray:
    return mahalanobis_sq_many([t.kf for t in tracks], measurements)


def prune(tracks: list[TrackedBox], max_age: int) -> list[TrackedBox]:
    """Drop tentative tracks that missed a frame and confirmed ones unseen for max_age frames."""
    return [
        t
        for t in tracks
        if (t.confirmed and t.time_since_update <= max_age) or (not t.confirmed and t.time_since_update == 0)
    ]


class BoxTrackerBase:
    """What both box trackers keep between frames: the frame rate, the live tracks, the next id."""

    def start(self, fps: float) -> None:
        self.fps = fps
        self.tracks: list[TrackedBox] = []
        self.next_id = 1

    def spawn(self, detection: Detection, gallery_size: int) -> None:
        self.tracks.append(TrackedBox(self.next_id, detection, gallery_size))
        self.next_id += 1
