"""`replay`: detections read back from a file instead of computed: another run's
`detections.arrow`, or a MOTChallenge `det.txt` (frame, id, x, y, w, h, score, ...; frames from 1;
a row of -1 after the frame marks a frame without detections).

Lets a tracker or later stage be compared on exactly the same detections, or public detections
be tracked. Reads the whole file at start; a malformed line is an error naming it.
"""

import math
from collections import defaultdict
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from traffic3d.core.errors import FormatError
from traffic3d.core.formats.frame_numbers import frame_number
from traffic3d.core.formats.text_file import read_text
from traffic3d.core.hooks import hookimpl
from traffic3d.core.runtime.config_paths import ConfigFile
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.schemas import Detection


class ReplayConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    path: ConfigFile = Field(description="a detections.arrow log or a MOTChallenge det.txt")
    format: Literal["auto", "arrow", "mot"] = Field("auto", description="auto: by the file's suffix")
    class_name: str = Field("car", description="class of MOTChallenge detections")
    score_min: float = Field(0.0, ge=0, description="drop detections scoring less")


# one validator call for a file's records (the same validation as building each Detection)
_DETECTIONS = TypeAdapter(list[Detection])


def read_mot(path, class_name: str, score_min: float = 0.0) -> list[Detection]:
    """MOTChallenge det.txt: frame (from 1), id, left, top, width, height, score[, x, y, z];
    the detections scoring at least `score_min`."""
    rows, numbers = [], []
    for number, line in enumerate(read_text(path, "detections").splitlines(), 1):
        if not line.strip():
            continue
        parts = line.replace(",", " ").split()
        try:
            frame, _, x, y, w, h, score = (float(v) for v in parts[:7])
        except ValueError:
            raise FormatError(
                f"{path} line {number}: expected frame,id,x,y,w,h,score numbers: {line.strip()[:60]!r}"
            ) from None
        if (x, y, w, h, score) == (-1, -1, -1, -1, -1):
            continue  # a frame without detections, written as a row of -1 (RoadTrack does this)
        if not all(math.isfinite(v) for v in (x, y, w, h, score)) or w <= 0 or h <= 0:
            raise FormatError(
                f"{path} line {number}: the box and score must be finite and the box non-empty: "
                f"{line.strip()[:60]!r}"
            )
        frame = frame_number(frame, f"{path} line {number}", lowest=1)
        score = min(max(score, 0.0), 1.0)
        if score < score_min:
            continue
        rows.append(
            {
                "frame": int(frame) - 1,
                "box_px": (x, y, x + w, y + h),
                "score": score,
                "class_name": class_name,
            }
        )
        numbers.append(number)
    try:
        return _DETECTIONS.validate_python(rows)
    except ValidationError as e:
        error = e.errors()[0]
        raise FormatError(f"{path} line {numbers[int(error['loc'][0])]}: {error['msg']}") from None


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
