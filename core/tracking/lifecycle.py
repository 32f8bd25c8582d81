"""Tracked boxes and their lifecycle (tentative, confirmed, lost, deleted), shared by the `iou`
and `deepsort` trackers: the per-track book-keeping, the filters of all tracks in one
`BoxFilterBank`, and the Track records they report. The filter runs in frame steps; image
velocities are reported in pixels per second."""

from collections import deque

import numpy as np
from pydantic import BaseModel, TypeAdapter

from traffic3d.core.hooks import StreamInfo, hookimpl
from traffic3d.core.sources.view_guard import ViewEpoch
from traffic3d.core.tracking.boxes import xyxy_to_xyah
from traffic3d.core.tracking.kalman import BoxFilterBank
from traffic3d.schemas import Detection, Track, TrackState

# one validator call for a frame's records (the same validation as building each Track)
_TRACKS = TypeAdapter(list[Track])


class TrackedBox:
    """One track's identity and latest detection; its lifecycle counters and its filter are the
    tracker's array rows and bank row of the same position."""

    __slots__ = ("class_name", "contour", "gallery", "track_id")

    def __init__(self, track_id: int, detection: Detection, gallery_size: int):
        self.track_id = track_id
        self.gallery: deque[np.ndarray] = deque(maxlen=gallery_size)
        self.matched(detection)

    def matched(self, detection: Detection) -> None:
        """Remember what a matched detection says beyond its box."""
        self.class_name = detection.class_name
        self.contour = detection.contour_px
        if detection.appearance is not None:
            v = np.asarray(detection.appearance, np.float64)
            norm = np.linalg.norm(v)
            if norm > 0:
                self.gallery.append(v / norm)


class BoxTrackerBase:
    """What both box trackers keep between frames: the frame rate, the live tracks, their
    lifecycle counters (`hits`, `age`: frames since the last match, `confirmed`) and their filters,
    all in the same order, and the next id. A tracker built on it is its settings, given to
    `__init__`, and its `traffic3d_track`; the stream's start resets the state here."""

    def __init__(self, config: BaseModel):
        self.config = config
        self.view = ViewEpoch()  # the camera's view the tracks are in (the view guard)

    @hookimpl
    def traffic3d_stream_start(self, stream: StreamInfo) -> None:
        self.view = ViewEpoch()
        self.start(stream.fps)

    def start(self, fps: float) -> None:
        """Start a stream at `fps` with no tracks."""
        self.fps = fps
        self.tracks: list[TrackedBox] = []
        self.hits = np.zeros(0, np.int64)
        self.age = np.zeros(0, np.int64)
        self.confirmed = np.zeros(0, bool)
        self.bank = BoxFilterBank(1.0)
        self.next_id = 1

    def held(self, frame) -> bool:
        """Whether the camera has left its view (the source's view guard): then the tracks are
        held as they are, neither predicted nor aged, and reported as they were (the projector
        withholds their road positions; the event rules hold what they knew), so that a vehicle
        still where it was when the camera comes back (a PTZ camera zoomed onto it and back)
        keeps its track. A new view the guard adopts starts with no track."""
        if self.view.moved_on(frame):
            next_id = self.next_id
            self.start(self.fps)
            self.next_id = next_id  # ids are never given twice in a stream
        return bool(frame.camera_moved)

    def spawn(self, detection: Detection, gallery_size: int) -> None:
        """Start a tentative track on an unmatched detection."""
        self.tracks.append(TrackedBox(self.next_id, detection, gallery_size))
        self.hits = np.append(self.hits, 1)
        self.age = np.append(self.age, 0)
        self.confirmed = np.append(self.confirmed, False)
        self.bank.add(xyxy_to_xyah(np.array(detection.box_px))[0])
        self.next_id += 1

    def predict(self) -> None:
        """One prediction step for every track."""
        self.bank.predict()
        self.age += 1

    def update(
        self, matches: list[tuple[int, int]], detections: list[Detection], boxes: np.ndarray, n_init: int
    ) -> None:
        """Update each matched track with its detection: `matches` holds (track position,
        detection index) pairs, `boxes` the frame's detection boxes (x1, y1, x2, y2) as an array."""
        if not matches:
            return
        rows, columns = np.array(matches, np.intp).T
        self.bank.update(rows, xyxy_to_xyah(boxes[columns]))
        self.hits[rows] += 1
        self.age[rows] = 0
        self.confirmed[rows] |= self.hits[rows] >= n_init
        for i, j in matches:
            self.tracks[i].matched(detections[j])

    def prune(self, max_age: int) -> None:
        """Drop tentative tracks that missed a frame and confirmed ones unseen for max_age frames."""
        keep = np.where(self.confirmed, self.age <= max_age, self.age == 0)
        if keep.all():
            return
        self.tracks = [t for t, k in zip(self.tracks, keep.tolist(), strict=True) if k]
        self.hits, self.age, self.confirmed = self.hits[keep], self.age[keep], self.confirmed[keep]
        self.bank.keep(keep)

    def states(self) -> list[TrackState]:
        """Each track's lifecycle state: tentative until confirmed, then confirmed or lost."""
        lost = self.age > 0
        return [
            TrackState.LOST if is_lost else TrackState.CONFIRMED if ok else TrackState.TENTATIVE
            for ok, is_lost in zip((self.confirmed).tolist(), (self.confirmed & lost).tolist(), strict=True)
        ]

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
                    "state": state,
                    "class_name": t.class_name,
                    "velocity_pxps": v,
                    "contour_px": t.contour if fresh else None,
                }
                for t, state, fresh, box, v in zip(
                    self.tracks,
                    self.states(),
                    (self.age == 0).tolist(),
                    boxes.tolist(),
                    velocities.tolist(),
                    strict=True,
                )
            ]
        )
