"""Test detector: bright connected regions of the image become car detections (stateless)."""

import cv2
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import hookimpl
from traffic3d.schemas import Detection


class BrightBlobsConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    threshold: int = Field(200, ge=0, le=255, description="grey level that counts as bright")
    min_area_px: int = Field(4, ge=1)


class BrightBlobs:
    name = "bright_blobs"
    config_model = BrightBlobsConfig

    def __init__(self, config: BrightBlobsConfig):
        self.config = config

    @hookimpl
    def traffic3d_detect(self, frame, image):
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        mask = (grey >= self.config.threshold).astype("uint8")
        n, _, stats, _ = cv2.connectedComponentsWithStats(mask)
        detections = []
        for x, y, w, h, area in stats[1:n]:
            if area >= self.config.min_area_px:
                box = (float(x), float(y), float(x + w), float(y + h))
                detections.append(Detection(frame=frame.frame, box_px=box, score=1.0, class_name="car"))
        return detections


traffic3d_plugin = BrightBlobs
