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
from traffic3d.core.tracking.lifecycle import BoxTrackerBase, TrackedBox


class DeepSortConfig(BaseModel):
    """Deep SORT's settings: the appearance match, the IoU stage, and the tracks' life."""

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

    config: DeepSortConfig  # the stream's start resets the tracks (BoxTrackerBase)

    @hookimpl
    def traffic3d_track(self, frame, detections):
        if self.held(frame):
            return self.records(frame.frame)  # the camera is away: tracks wait, as they were
        c = self.config
        self.predict()
        boxes = np.array([d.box_px for d in detections]).reshape(-1, 4)
        measurements = xyxy_to_xyah(boxes)
        features = None
        if detections and all(d.appearance is not None for d in detections):
            features = np.array([d.appearance for d in detections], np.float64)
            features /= np.maximum(np.linalg.norm(features, axis=1, keepdims=True), 1e-12)

        matches: list[tuple[int, int]] = []
        unmatched = np.arange(len(detections))
        age, confirmed = self.age, self.confirmed
        matched = np.zeros(len(self.tracks), bool)
        # 1. the matching cascade over confirmed tracks, most recently seen first; the costs do
        # not change while matching (filters are updated after it), so they are computed once
        cost = self._cascade_cost(measurements, features)
        limit = c.max_cosine_distance if features is not None else CHI2_95_4DOF
        for level_age in np.unique(age[confirmed & (age <= c.max_age)]):
            if not len(unmatched):
                break
            level = np.flatnonzero(confirmed & (age == level_age))
            pairs, _, _ = assign(cost[np.ix_(level, unmatched)], limit)
            matches += [(int(level[a]), int(unmatched[b])) for a, b in pairs]
            matched[[level[a] for a, _ in pairs]] = True
            unmatched = np.delete(unmatched, [b for _, b in pairs])
        # 2. IoU matching for tentative tracks and those missed for just one frame
        candidates = np.flatnonzero(~matched & (~confirmed | (age == 1)))
        if len(candidates) and len(unmatched):
            cost = 1.0 - iou_matrix(self.bank.boxes(candidates), boxes[unmatched])
            pairs, _, _ = assign(cost, 1.0 - c.iou_min)
            matches += [(int(candidates[a]), int(unmatched[b])) for a, b in pairs]
            unmatched = np.delete(unmatched, [b for _, b in pairs])
        self.update(matches, detections, boxes, c.n_init)
        for j in unmatched:
            self.spawn(detections[j], c.gallery_size)
        self.prune(c.max_age)
        return self.records(frame.frame)

    def _cascade_cost(self, measurements: np.ndarray, features: np.ndarray | None) -> np.ndarray:
        """Every track against every detection: the appearance distance (or, without appearance,
        the Mahalanobis distance), infeasible outside the Mahalanobis gate."""
        gate = self.bank.mahalanobis_sq(np.arange(len(self.tracks)), measurements)
        cost = gate if features is None else cosine_distances(self.tracks, features)
        return np.where(gate > CHI2_95_4DOF, INFEASIBLE, cost)


traffic3d_plugin = DeepSort
