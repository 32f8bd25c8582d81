"""`deepsort`: Deep SORT (Wojke et al. 2017), the paper's tracker.

A constant-velocity Kalman filter on (cx, cy, aspect, height); detections are matched to
confirmed tracks by a cascade that gives recently seen tracks priority (time since update 1, 2,
... max_age), on the cosine distance of appearance vectors against each track's gallery, gated
by the Mahalanobis distance of the box (chi-square 95 %) and a largest appearance distance;
then tentative tracks and tracks missed for one frame are matched on IoU. A track is confirmed
after `n_init` hits and deleted after `max_age` frames unseen. Appearance vectors come from the
detector (`Detection.appearance`: the region features of Mask R-CNN, or the colour histogram of
the masked region that `bgsub` computes); detections without one are matched on motion
alone, the cascade using the Mahalanobis distance.
"""

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import hookimpl
from traffic3d.core.tracking.assignment import INFEASIBLE, assign
from traffic3d.core.tracking.boxes import iou_matrix, xyxy_to_xyah
from traffic3d.core.tracking.kalman import CHI2_95_4DOF
from traffic3d.core.tracking.lifecycle import (
    BoxTrackerBase,
    TrackedBox,
    mahalanobis_tracks,
    predict_tracks,
    prune,
    track_records,
    update_tracks,
)


class DeepSortConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    max_cosine_distance: float = Field(0.2, gt=0, le=2, description="largest appearance distance of a match")
    gallery_size: int = Field(30, ge=1, description="appearance vectors kept per track")
    iou_min: float = Field(0.3, gt=0, lt=1, description="smallest IoU in the second, IoU matching stage")
    n_init: int = Field(3, ge=1, description="hits before a track is confirmed")
    max_age: int = Field(30, ge=1, description="frames a confirmed track survives unseen")


def cosine_distances(tracks: list[TrackedBox], features: np.ndarray) -> np.ndarray:
    """Smallest cosine distance of each detection feature to each track's gallery (tracks x dets)."""
    out = np.full((len(tracks), len(features)), INFEASIBLE)
    for i, t in enumerate(tracks):
        if t.gallery:
            gallery = np.stack(t.gallery)
            out[i] = 1.0 - (gallery @ features.T).max(axis=0)
    return out


class DeepSort(BoxTrackerBase):
    """Deep SORT: Kalman motion, appearance cascade by track age, IoU for new tracks."""

    name = "deepsort"
    config_model = DeepSortConfig

    def __init__(self, config: DeepSortConfig):
        self.config = config

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.start(stream.fps)

    @hookimpl
    def traffic3d_track(self, frame, detections):
        c = self.config
        predict_tracks(self.tracks)
        matches: list[tuple[TrackedBox, object]] = []
        boxes = np.array([d.box_px for d in detections]).reshape(-1, 4)
        measurements = xyxy_to_xyah(boxes)
        with_appearance = all(d.appearance is not None for d in detections) and len(detections) > 0
        features = None
        if with_appearance:
            features = np.array([d.appearance for d in detections], np.float64)
            features /= np.maximum(np.linalg.norm(features, axis=1, keepdims=True), 1e-12)

        unmatched = list(range(len(detections)))
        confirmed = [i for i, t in enumerate(self.tracks) if t.confirmed]
        matched_tracks: set[int] = set()
        # 1. the matching cascade over confirmed tracks, most recently seen first
        for age in range(1, c.max_age + 1):
            level = [
                i for i in confirmed if self.tracks[i].time_since_update == age and i not in matched_tracks
            ]
            if not level or not unmatched:
                continue
            cost = self._cascade_cost(
                [self.tracks[i] for i in level],
                measurements[unmatched],
                None if features is None else features[unmatched],
            )
            limit = c.max_cosine_distance if features is not None else CHI2_95_4DOF
            pairs, _, _ = assign(cost, limit)
            for a, b in pairs:
                matches.append((self.tracks[level[a]], detections[unmatched[b]]))
                matched_tracks.add(level[a])
            taken = {unmatched[b] for _, b in pairs}
            unmatched = [j for j in unmatched if j not in taken]
        # 2. IoU matching for tentative tracks and those missed for just one frame
        candidates = [
            i
            for i, t in enumerate(self.tracks)
            if i not in matched_tracks and (not t.confirmed or t.time_since_update == 1)
        ]
        if candidates and unmatched:
            predicted = np.array([self.tracks[i].box for i in candidates])
            pairs, _, _ = assign(1.0 - iou_matrix(predicted, boxes[unmatched]), 1.0 - c.iou_min)
            for a, b in pairs:
                matches.append((self.tracks[candidates[a]], detections[unmatched[b]]))
            taken = {unmatched[b] for _, b in pairs}
            unmatched = [j for j in unmatched if j not in taken]
        update_tracks(matches, c.n_init)
        for j in unmatched:
            self.spawn(detections[j], c.gallery_size)
        self.tracks = prune(self.tracks, c.max_age)
        return track_records(self.tracks, frame.frame, self.fps)

    def _cascade_cost(
        self, tracks: list[TrackedBox], measurements: np.ndarray, features: np.ndarray | None
    ) -> np.ndarray:
        gate = mahalanobis_tracks(tracks, measurements)
        if features is None:
            return np.where(gate > CHI2_95_4DOF, INFEASIBLE, gate)
        cost = cosine_distances(tracks, features)
        return np.where(gate > CHI2_95_4DOF, INFEASIBLE, cost)


traffic3d_plugin = DeepSort
