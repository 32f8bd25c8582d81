"""MOTChallenge detection files (`det.txt`): one detection a line, `frame, id, left, top, width,
height, score[, x, y, z]`, frames counting from 1; a row of -1 after the frame marks a frame
without detections (RoadTrack writes them). Read by the `replay` detector and the benchmarks
that take public detections.
"""

import io
import math
import warnings

import numpy as np
from pydantic import TypeAdapter, ValidationError

from traffic3d.core.errors import FormatError
from traffic3d.core.formats.frame_numbers import MAX_FRAME, frame_number
from traffic3d.core.formats.text_file import read_text
from traffic3d.schemas import Detection

# one validator call for a file's records (the same validation as building each Detection)
_DETECTIONS = TypeAdapter(list[Detection])


def read_mot(path, class_name: str, score_min: float = 0.0) -> list[Detection]:
    """MOTChallenge det.txt: frame (from 1), id, left, top, width, height, score[, x, y, z];
    the detections scoring at least `score_min`.

    A well-formed comma-separated file is parsed by NumPy and checked as columns; any other
    (whitespace-separated, or damaged) goes line by line, which names the first bad line."""
    text = read_text(path, "detections")
    table = _columns(text)
    if table is not None:
        try:
            return _detections(table, class_name, score_min)
        except ValidationError:
            pass  # the line-by-line reading names the line
    rows, numbers = _lines(path, text)
    try:
        return _detections(rows, class_name, score_min)
    except ValidationError as e:
        error = e.errors()[0]
        kept = np.flatnonzero(_kept(rows, score_min))
        raise FormatError(f"{path} line {numbers[kept[int(error['loc'][0])]]}: {error['msg']}") from None


def _columns(text: str) -> np.ndarray | None:
    """(frame, x, y, w, h, score) rows of a comma-separated file all of whose rows are valid, or
    None (then `_lines` finds what is wrong)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty file is not an error here
            table = np.loadtxt(io.StringIO(text), delimiter=",", usecols=range(7), ndmin=2)
    except ValueError:
        return None
    rows = table[:, [0, 2, 3, 4, 5, 6]]
    rows = rows[~_no_detection(rows)]
    frames = rows[:, 0]
    fine = (
        np.isfinite(rows).all()
        and (rows[:, 3] > 0).all()
        and (rows[:, 4] > 0).all()
        and (frames == np.round(frames)).all()
        and ((frames >= 1) & (frames <= MAX_FRAME)).all()
    )
    return rows if fine else None


def _lines(path, text: str) -> tuple[np.ndarray, list[int]]:
    """(frame, x, y, w, h, score) rows and their line numbers, read line by line; a FormatError
    names the first bad line."""
    rows, numbers = [], []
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
        rows.append((frame_number(frame, f"{path} line {number}", lowest=1), x, y, w, h, score))
        numbers.append(number)
    return np.array(rows, np.float64).reshape(-1, 6), numbers


def _no_detection(rows: np.ndarray) -> np.ndarray:
    """The rows of -1 that mark a frame without detections (RoadTrack writes them)."""
    return (rows[:, 1:] == -1).all(axis=1)


def _kept(rows: np.ndarray, score_min: float) -> np.ndarray:
    """Which rows score at least `score_min`, their scores clipped to 0..1."""
    return np.clip(rows[:, 5], 0.0, 1.0) >= score_min


def _detections(rows: np.ndarray, class_name: str, score_min: float) -> list[Detection]:
    """Valid (frame from 1, x, y, w, h, score) rows as Detections (frames from 0, scores clipped
    to 0..1), those scoring under `score_min` left out; one validator call for them all."""
    rows = rows[_kept(rows, score_min)]
    scores = np.clip(rows[:, 5], 0.0, 1.0).tolist()
    return _DETECTIONS.validate_python(
        [
            {"frame": int(f) - 1, "box_px": (x, y, x + w, y + h), "score": score, "class_name": class_name}
            for (f, x, y, w, h, _), score in zip(rows.tolist(), scores, strict=True)
        ]
    )
