"""`iou`: a SORT-style tracker (Bewley et al. 2016): constant-velocity Kalman prediction of each
box, Hungarian assignment on IoU, no appearance. Swap it for `deepsort` in a config to compare."""

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import hookimpl
from traffic3d.core.tracking.assignment import assign
from traffic3d.core.tracking.boxes import iou_matrix
from traffic3d.core.tracking.lifecycle import BoxTrackerBase


class IouTrackerConfig(BaseModel):
    """The IoU tracker's settings."""

    model_config = ConfigDict(extra="forbid")
    iou_min: float = Field(0.3, gt=0, lt=1, description="smallest IoU that may continue a track")
    n_init: int = Field(3, ge=1, description="hits before a track is confirmed")
    max_age: int = Field(30, ge=1, description="frames a confirmed track survives unseen")


class IouTracker(BoxTrackerBase):
    """SORT-style tracker: Kalman prediction, IoU assignment, no appearance."""

    name = "iou"
    config_model = IouTrackerConfig

    config: IouTrackerConfig  # the stream's start resets the tracks (BoxTrackerBase)

    @hookimpl
    def traffic3d_track(self, frame, detections):
        if self.held(frame):
            return self.records(frame.frame)  # the camera is away: tracks wait, as they were
        self.predict()
        boxes = np.array([d.box_px for d in detections]).reshape(-1, 4)
        pairs, _, new = assign(1.0 - iou_matrix(self.bank.boxes(), boxes), 1.0 - self.config.iou_min)
        self.update(pairs, detections, boxes, self.config.n_init)
        for j in new:
            self.spawn(detections[j], 1)
        self.prune(self.config.max_age)
        return self.records(frame.frame)


traffic3d_plugin = IouTracker
