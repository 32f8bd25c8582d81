"""`replay`: detections read back from a file instead of computed: another run's
`detections.arrow`, or a MOTChallenge `det.txt` (frame, id, x, y, w, h, score, ...; frames from 1;
a row of -1 after the frame marks a frame without detections).

Lets a tracker or later stage be compared on exactly the same detections, or public detections
be tracked. Reads the whole file at start; a malformed line is an error naming it.
"""

import io
import math
import warnings
from collections import defaultdict
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.errors import FormatError
from traffic3d.core.formats.frame_numbers import MAX_FRAME, frame_number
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


def read_mot(path, class_name: str) -> list[Detection]:
    """MOTChallenge det.txt: frame (from 1), id, left, top, width, height, score[, x, y, z].

    A well-formed comma-separated file is parsed by numpy at once; anything else (spaces, a bad
    line) goes line by line, and a bad line is an error naming it."""
    text = read_text(path, "detections")
    fast = _read_mot_columns(text, class_name)
    return fast if fast is not None else _read_mot_lines(path, text, class_name)


def _read_mot_columns(text: str, class_name: str) -> list[Detection] | None:
    """The whole file by numpy, or None when any line is not plainly valid (the line-by-line
    reader then says which)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty file: the line reader handles it
            rows = np.loadtxt(io.StringIO(text), delimiter=",", usecols=range(7), ndmin=2)
    except ValueError:
        return None
    if rows.size == 0:
        return None
    rows = rows[~np.all(rows[:, 2:7] == -1, axis=1)]  # frames without detections
    frame, x, y, w, h, score = rows[:, 0], rows[:, 2], rows[:, 3], rows[:, 4], rows[:, 5], rows[:, 6]
    ok = (
        np.isfinite(rows[:, [0, 2, 3, 4, 5, 6]]).all()
        and (w > 0).all()
        and (h > 0).all()
        and (frame == np.round(frame)).all()
        and ((frame >= 1) & (frame <= MAX_FRAME)).all()
    )
    if not ok:
        return None
    boxes = np.column_stack([x, y, x + w, y + h]).tolist()
    scores = np.clip(score, 0.0, 1.0).tolist()
    frames = (frame.astype(np.int64) - 1).tolist()
    return [
        Detection(frame=f, box_px=tuple(b), score=sc, class_name=class_name)
        for f, b, sc in zip(frames, boxes, scores, strict=True)
    ]


def _read_mot_lines(path, text: str, class_name: str) -> list[Detection]:
    out = []
    for number, line in enumerate(text.splitlines(), 1):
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
        out.append(
            Detection(
                frame=int(frame) - 1,
                box_px=(x, y, x + w, y + h),
                score=min(max(score, 0.0), 1.0),
                class_name=class_name,
            )
        )
    return out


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
            else read_mot(config.path, config.class_name)
        )
        self.by_frame: dict[int, list[Detection]] = defaultdict(list)
        for d in records:
            if d.score >= config.score_min:
                self.by_frame[d.frame].append(d)

    @hookimpl
    def traffic3d_detect(self, frame, image):
        return list(self.by_frame.get(frame.frame, ()))


traffic3d_plugin = Replay
