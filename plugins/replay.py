"""`replay`: detections read back from a file instead of computed: another run's
`detections.arrow`, or a MOTChallenge `det.txt` (frame, id, x, y, w, h, score, ...; frames from 1;
a row of -1 after the frame marks a frame without detections).

Lets a tracker or later stage be compared on exactly the same detections, or public detections
be tracked. Reads the whole file at start; a malformed line is an error naming it.
"""

from collections import defaultdict
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.formats.mot_detections import read_mot
from traffic3d.core.hooks import hookimpl
from traffic3d.core.runtime.config_paths import ConfigFile
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.schemas import Detection


class ReplayConfig(BaseModel):
    """Detections replayed from a file: a run's detections log or a MOTChallenge det.txt."""

    model_config = ConfigDict(extra="forbid")
    path: ConfigFile = Field(description="a detections.arrow log or a MOTChallenge det.txt")
    format: Literal["auto", "arrow", "mot"] = Field("auto", description="auto: by the file's suffix")
    class_name: str = Field("car", description="class of MOTChallenge detections")
    score_min: float = Field(0.0, ge=0, description="drop detections scoring less")


class Replay:
    """Detections from a file, frame by frame."""

    name = "replay"
    config_model = ReplayConfig

    def __init__(self, config: ReplayConfig):
        kind = config.format
        if kind == "auto":
            kind = "arrow" if config.path.suffix == ".arrow" else "mot"
        records = (
            read_records(config.path, Detection)
            if kind == "arrow"
            else read_mot(config.path, config.class_name, config.score_min)
        )
        self.by_frame: dict[int, list[Detection]] = defaultdict(list)
        for d in records:
            if d.score >= config.score_min:
                self.by_frame[d.frame].append(d)

    @hookimpl
    def traffic3d_detect(self, frame, image):
        return list(self.by_frame.get(frame.frame, ()))


traffic3d_plugin = Replay
