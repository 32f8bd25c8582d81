"""Test detector: bright blobs, but the first worker to reach frame `crash_at` dies there
(a marker file makes the retry succeed), and it can be slowed to make a live source fall behind."""

import os
import time
from pathlib import Path

import cv2
from pydantic import BaseModel, ConfigDict

from traffic3d.core.hooks import hookimpl
from traffic3d.schemas import Detection


class CrashingConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    crash_at: int = -1
    marker: str = ""
    delay_s: float = 0.0


class CrashingBlobs:
    name = "crashing_blobs"
    config_model = CrashingConfig

    def __init__(self, config: CrashingConfig):
        self.config = config

    @hookimpl
    def traffic3d_detect(self, frame, image):
        c = self.config
        if frame.frame == c.crash_at and c.marker and not Path(c.marker).exists():
            Path(c.marker).write_text("crashed once")
            os._exit(3)
        if c.delay_s:
            time.sleep(c.delay_s)
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        n, _, stats, _ = cv2.connectedComponentsWithStats((grey >= 200).astype("uint8"))
        return [
            Detection(
                frame=frame.frame,
                box_px=(float(x), float(y), float(x + w), float(y + h)),
                score=1.0,
                class_name="car",
            )
            for x, y, w, h, a in stats[1:n]
            if a >= 4
        ]


traffic3d_plugin = CrashingBlobs
