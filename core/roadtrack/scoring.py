"""RoadTrack's scoring protocol for stopped vehicles, as its data README describes it.

A method reports, per frame, the boxes of the vehicles it calls stopped, each under one of its
own track identities. Boxes match at IoU >= 0.5.
* A ground-truth vehicle is a true positive when at least 20 % of its annotated frames hold a
  matching reported box (of any identity); otherwise a miss. Its latency is the number of its
  annotated frames before the first matched one.
* A reported identity is a false positive when fewer than 90 % of the frames it is reported in
  hold a matching ground-truth box.

Each miss and false positive is also listed (`SequenceScore.errors`) with what it came short
by: its frames, how many of them matched and how many were needed, and the counterpart it
overlapped most (the reported identity for a miss, the ground-truth vehicle for a false
positive) with that one's frames, so that a benchmark's errors can be read without rerunning it.

Besides the protocol, `track_recall` gives the recall of a tracker's tracks against the
ground-truth vehicles at event-IoU thresholds, as Table I of Yu et al. does: a vehicle's event
IoU with a track is the mean box IoU over the vehicle's annotated frames (a frame without the
track counts 0), and vehicles and tracks are paired one to one by the Hungarian method.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

Box = tuple[float, float, float, float]
Boxes = dict[int, dict[int, Box]]  # identity -> frame -> box

IOU_MIN = 0.5
TP_FRAME_FRACTION = 0.2
FP_FRAME_FRACTION = 0.9
TRACK_RECALL_THRESHOLDS = (0.0, 0.1, 0.2, 0.3)


def box_iou(a: Box, b: Box) -> float:
    """The intersection over union of two boxes (x1, y1, x2, y2)."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    if w <= 0 or h <= 0:
        return 0.0
    inter = w * h
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def _matches_any(box: Box, others: list[Box]) -> bool:
    return any(box_iou(box, o) >= IOU_MIN for o in others)


def _by_frame(boxes: Boxes) -> dict[int, list[Box]]:
    out: dict[int, list[Box]] = {}
    for per_frame in boxes.values():
        for frame, box in per_frame.items():
            out.setdefault(frame, []).append(box)
    return out


@dataclass
class SequenceScore:
    """One sequence's score: true positives, misses, false positives, each true positive's latency in frames,
    and each error's description."""

    tp: int = 0
    misses: int = 0
    fp: int = 0
    latencies_frames: list[int] = field(default_factory=list)
    errors: list[dict] = field(default_factory=list)  # one per miss and false positive (`_error`)

    def add(self, other: "SequenceScore") -> None:
        """Add another sequence's counts, latencies and errors to these."""
        self.tp += other.tp
        self.misses += other.misses
        self.fp += other.fp
        self.latencies_frames += other.latencies_frames
        self.errors += other.errors

    def summary(self) -> dict:
        """Precision, recall, F1 and mean latency of the counts."""
        precision = self.tp / (self.tp + self.fp) if self.tp + self.fp else 0.0
        recall = self.tp / (self.tp + self.misses) if self.tp + self.misses else 0.0
        f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        latency = float(np.mean(self.latencies_frames)) if self.latencies_frames else None
        return {
            "tp": self.tp,
            "misses": self.misses,
            "fp": self.fp,
            "precision": round(precision, 4),
            "recall": round(recall, 4),
            "f1": round(f1, 4),
            "latency_frames": None if latency is None else round(latency, 2),
        }


def score_sequence(truth: Boxes, reported: Boxes) -> SequenceScore:
    """The protocol on one sequence: `truth` the ground-truth vehicles, `reported` the method's
    stopped identities, both as identity -> frame -> box."""
    result = SequenceScore()
    reported_at = _by_frame(reported)
    truth_at = _by_frame(truth)
    for vehicle, frames in truth.items():
        ordered = sorted(frames)
        hits = [i for i, f in enumerate(ordered) if _matches_any(frames[f], reported_at.get(f, []))]
        if ordered and len(hits) >= TP_FRAME_FRACTION * len(ordered):
            result.tp += 1
            result.latencies_frames.append(hits[0])
        else:
            result.misses += 1
            result.errors.append(_error("miss", vehicle, frames, len(hits), TP_FRAME_FRACTION, reported))
    for identity, frames in reported.items():
        if not frames:
            continue
        good = sum(_matches_any(box, truth_at.get(f, [])) for f, box in frames.items())
        if good < FP_FRAME_FRACTION * len(frames):
            result.fp += 1
            result.errors.append(_error("false_positive", identity, frames, good, FP_FRAME_FRACTION, truth))
    return result


def _error(
    kind: str, identity: int, frames: dict[int, Box], matched: int, fraction: float, others: Boxes
) -> dict:
    """One miss or false positive: its frames, how many matched and were needed, and the
    identity of `others` whose boxes matched it in the most frames (none if no frame did)."""
    overlaps = {
        other: sum(f in theirs and box_iou(box, theirs[f]) >= IOU_MIN for f, box in frames.items())
        for other, theirs in others.items()
    }
    best = max(overlaps, key=lambda k: overlaps[k], default=None)
    nearest = None
    if best is not None and overlaps[best]:
        theirs = others[best]
        nearest = {"identity": best, "frames": [min(theirs), max(theirs)], "matched_frames": overlaps[best]}
    return {
        "kind": kind,
        "identity": identity,
        "frames": [min(frames), max(frames)],
        "count": len(frames),
        "matched": matched,
        "needed": math.ceil(fraction * len(frames) - 1e-9),
        "nearest": nearest,
    }


def event_iou_matrix(truth: Boxes, tracks: Boxes) -> np.ndarray:
    """Event IoU of every (truth vehicle, track): mean box IoU over the vehicle's frames."""
    out = np.zeros((len(truth), len(tracks)))
    for i, frames in enumerate(truth.values()):
        for j, track in enumerate(tracks.values()):
            total = sum(box_iou(box, track[f]) for f, box in frames.items() if f in track)
            out[i, j] = total / len(frames) if frames else 0.0
    return out


def matched_event_ious(truth: Boxes, tracks: Boxes) -> list[float]:
    """Each truth vehicle's event IoU with the track the Hungarian pairing gives it (0: none)."""
    if not truth:
        return []
    ious = event_iou_matrix(truth, tracks)
    best = [0.0] * len(truth)
    if tracks:
        rows, cols = linear_sum_assignment(ious, maximize=True)
        for r, c in zip(rows, cols, strict=True):
            best[r] = float(ious[r, c])
    return best


def recall_at(ious: list[float], thresholds: tuple[float, ...] = TRACK_RECALL_THRESHOLDS) -> dict[str, float]:
    """The fraction of vehicles whose event IoU is above each threshold."""
    n = len(ious)
    return {f"{t:g}": round(sum(v > t for v in ious) / n, 4) if n else 0.0 for t in thresholds}
