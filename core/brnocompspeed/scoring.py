"""BrnoCompSpeed's evaluation, written from the dataset README's description of the official
`eval.py` (Sochor et al.): track filtering, crossings of the outer measurement lines, speeds in
"median" or "full" mode, matching to the LiDAR-measured vehicles at line 0, and the statistics.

A track is a vehicle's road-contact image point per frame. `to_road_m` maps pixels to metres on
the road (any planar metric frame; non-finite where a pixel has no road point), so the same
scorer serves the published calibrations and any of our cameras.
"""

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from traffic3d.core.brnocompspeed.files import GroundTruth, SystemCar

BORDER_PX = 10.0  # points this close to the image border are dropped
MIN_POINTS = 6  # points a track needs after filtering, and between the outer lines
CROSSING_POINTS = 6  # points nearest a line used to locate its crossing
SPEED_STEP = 5  # median mode: pairs of points this many list entries apart
MATCH_WINDOW_S = 0.2  # a track matches a vehicle crossing line 0 within this time
MODES = ("median", "full")

ToRoad = Callable[[np.ndarray], np.ndarray]


def _side(points: np.ndarray, line: Sequence[float]) -> np.ndarray:
    a, b, c = line
    return a * points[:, 0] + b * points[:, 1] + c


def lanes_of(points: np.ndarray, dividers: Sequence[Sequence[float]]) -> np.ndarray:
    """The lane of each point (lane i lies between divider i and i + 1), -1 outside all lanes.
    The files' dividers do not share one orientation, so each is signed with the image origin
    on its negative side first."""
    sides = np.stack([_side(points, line) * (-1 if line[2] > 0 else 1) for line in dividers], axis=1)
    inside = sides[:, :-1] * sides[:, 1:] < 0
    return np.where(inside.any(axis=1), np.argmax(inside, axis=1), -1)


@dataclass(frozen=True)
class Crossing:
    """When (a fractional frame) and where (an image point) a track crosses a measurement line."""

    frame: float
    point_px: np.ndarray


def crossing(points: np.ndarray, frames: np.ndarray, line: Sequence[float]) -> Crossing | None:
    """Where and when a track crosses a line: the points nearest it, fitted by y = k x + q, cut
    with the line; frame numbers regressed on the distance along the fit (of each point's foot on
    it) from where it meets y = 0, read off at the cut. None when a fit fails or gives a non-finite value."""
    nearest = np.argsort(np.abs(_side(points, line)), kind="stable")[:CROSSING_POINTS]
    p, f = points[nearest], frames[nearest].astype(np.float64)
    a, b, c = line
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", np.exceptions.RankWarning)  # as badly conditioned as eval.py's
        try:
            k, q = np.polyfit(p[:, 0], p[:, 1], 1)
            x = -(b * q + c) / (a + b * k)
            cut = np.array([x, k * x + q])
            start = np.array([-q / k, 0.0])
            direction = np.array([1.0, k]) / np.hypot(1.0, k)
            along = np.abs((p - start) @ direction)  # each point's foot on the fit
            slope, offset = np.polyfit(along, f, 1)
            frame = slope * np.linalg.norm(cut - start) + offset
        except (np.linalg.LinAlgError, ValueError):
            return None
    if not (np.all(np.isfinite(cut)) and np.isfinite(frame)):
        return None
    return Crossing(float(frame), cut)


@dataclass(frozen=True)
class TrackResult:
    """One kept track: its crossing of line 0 and speed, or `failed` (a false positive)."""

    car_id: int
    failed: bool
    time_s: float = float("nan")
    lane: int = -1
    speed_kmh: float = float("nan")


def _in_image(points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    w, h = size
    x, y = points[:, 0], points[:, 1]
    return (x > BORDER_PX) & (x < w - BORDER_PX) & (y > BORDER_PX) & (y < h - BORDER_PX)


def score_track(
    car: SystemCar, gt: GroundTruth, to_road_m: ToRoad, size: tuple[int, int], mode: str, last_time_s: float
) -> TrackResult | None:
    """A track's result, or None when the filter drops it (it is then neither scored nor a false
    positive)."""
    frames = np.asarray(car.frames, np.int64)
    points = np.column_stack([car.posX, car.posY]).astype(np.float64)
    if len(frames) == 0 or frames[0] / gt.fps > last_time_s:
        return None
    keep = _in_image(points, size)
    points, frames = points[keep], frames[keep]
    if len(points) < MIN_POINTS:
        return None
    lanes = lanes_of(points, gt.laneDivLines)
    if np.any(lanes < 0) or np.isin(lanes, gt.invalidLanes).any():
        return None
    first, last = gt.measurementLines[0], gt.measurementLines[-1]
    between = _side(points, first) * _side(points, last) < 0
    if between.sum() < MIN_POINTS:
        return None
    at_line0 = crossing(points, frames, first)
    at_last = crossing(points, frames, last)
    if at_line0 is None or at_last is None:
        return TrackResult(car.id, failed=True)
    lane = int(lanes_of(at_line0.point_px[None], gt.laneDivLines)[0])
    if lane < 0 or lanes_of(at_last.point_px[None], gt.laneDivLines)[0] < 0:
        return TrackResult(car.id, failed=True)
    speed = _speed_kmh(points, frames, gt.fps, to_road_m, mode, at_line0, at_last)
    if not np.isfinite(speed):
        return TrackResult(car.id, failed=True)
    return TrackResult(car.id, False, at_line0.frame / gt.fps, lane, speed)


def _speed_kmh(
    points: np.ndarray, frames: np.ndarray, fps: float, to_road_m: ToRoad, mode: str, a: Crossing, b: Crossing
) -> float:
    with np.errstate(all="ignore"):
        if mode == "full":
            road = to_road_m(np.vstack([a.point_px, b.point_px]))
            metres = np.linalg.norm(road[0] - road[1])
            return float(3.6 * metres / (abs(a.frame - b.frame) / fps))
        if len(points) <= SPEED_STEP:
            return float("nan")
        road = to_road_m(points)
        metres = np.linalg.norm(road[SPEED_STEP:] - road[:-SPEED_STEP], axis=1)
        seconds = (frames[SPEED_STEP:] - frames[:-SPEED_STEP]) / fps
        return float(3.6 * np.median(metres / seconds))


@dataclass
class VideoScore:
    """One video's matched speeds and counts."""

    errors_kmh: np.ndarray  # measured - true, per matched valid vehicle
    true_kmh: np.ndarray
    valid: int
    kept_tracks: int
    false_positives: int
    matches: dict[int, int | None] = field(default_factory=dict)  # gt car -> track id
    measured_kmh: dict[int, float] = field(default_factory=dict)  # gt car -> measured speed

    @property
    def recall(self) -> float:
        """The share of the valid measured cars that were matched (NaN with none valid)."""
        return len(self.errors_kmh) / self.valid if self.valid else float("nan")

    @property
    def precision(self) -> float:
        """The share of the system's kept tracks that matched a measured car (NaN with none kept)."""
        return 1.0 - self.false_positives / self.kept_tracks if self.kept_tracks else float("nan")


def score_video(
    gt: GroundTruth, cars: Sequence[SystemCar], to_road_m: ToRoad, size: tuple[int, int], mode: str = "median"
) -> VideoScore:
    """Match a system's cars to the video's LiDAR-measured cars and measure each matched car's speed error, as
    the dataset's evaluation does: speeds between the measurement lines through `to_road_m`, by the median of
    the line pairs (`mode="median"`) or the first and last line."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    times = [c.videoTime for car in gt.cars for c in car.intersections]
    line0_times = [car.intersections[-1].videoTime for car in gt.cars]
    results = [
        r for car in cars if (r := score_track(car, gt, to_road_m, size, mode, max(times))) is not None
    ]
    good = [r for r in results if not r.failed]
    matched_tracks: set[int] = set()
    matches: dict[int, int | None] = {}
    measured: dict[int, float] = {}
    errors, truths = [], []
    for car, line0_s in zip(gt.cars, line0_times, strict=True):
        candidates = [r for r in good if r.lane == car.laneIndex[0]]
        best = min(candidates, key=lambda r: abs(r.time_s - line0_s), default=None)
        if best is None or abs(best.time_s - line0_s) >= MATCH_WINDOW_S:
            matches[car.carId] = None
            continue
        matches[car.carId] = best.car_id
        measured[car.carId] = best.speed_kmh
        matched_tracks.add(best.car_id)
        if car.valid:
            errors.append(best.speed_kmh - car.speed)
            truths.append(car.speed)
    span = (min(line0_times), max(line0_times))
    unmatched = sum(1 for r in good if r.car_id not in matched_tracks and span[0] <= r.time_s <= span[1])
    return VideoScore(
        errors_kmh=np.array(errors),
        true_kmh=np.array(truths),
        valid=sum(car.valid for car in gt.cars),
        kept_tracks=len(results),
        false_positives=unmatched + sum(r.failed for r in results),
        matches=matches,
        measured_kmh=measured,
    )


def statistics(scores: Sequence[VideoScore]) -> dict:
    """Pooled error statistics over videos; recall and precision as means over videos."""
    errors = np.abs(np.concatenate([s.errors_kmh for s in scores]))
    truths = np.concatenate([s.true_kmh for s in scores])
    relative = 100 * errors / truths if len(errors) else errors

    def summary(values: np.ndarray) -> list[float] | None:
        if not len(values):
            return None
        return [
            float(np.mean(values)),
            float(np.median(values)),
            float(np.percentile(values, 95)),
            float(values.max()),
        ]

    return {
        "n": len(errors),
        "abs_kmh": summary(errors),
        "rel_percent": summary(relative),
        "recall": float(np.mean([s.recall for s in scores])),
        "precision": float(np.mean([s.precision for s in scores])),
        "false_positives": int(sum(s.false_positives for s in scores)),
        "kept_tracks": int(sum(s.kept_tracks for s in scores)),
    }
