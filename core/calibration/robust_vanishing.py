"""A vanishing point from many noisy segments, most but not all of which meet there: RANSAC over
pairs of segments, then least squares on the inliers (`core/geometry/vanishing.py`), with its
spread by bootstrap.

Each pair of segments proposes their intersection; a segment agrees when the line from its
midpoint to the proposal is within `inlier_deg` of it, and the proposal does not lie between
its ends; the proposal with the greatest agreeing weight (segment length) wins. The draw is
seeded, so a calibration is repeatable.

A visible segment of a 3D line never contains that line's vanishing point: the point is the
image of the line's point at infinity, which the segment only approaches. Lines that cross at
a finite point (vehicles of several directions through a car park's gate or a junction, all
driving over one spot) meet as well as parallel ones do, but their segments run through the
meeting point, so this test keeps them from passing for a direction.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.vanishing import VanishingPoint, segment_residuals_deg, vanishing_point

RANSAC_DRAWS = 600
BOOTSTRAP_DRAWS = 60
INSIDE_MARGIN = 0.05  # a point this far (of the segment's length) inside an end is within the segment


@dataclass(frozen=True)
class RobustVanishingPoint:
    """A vanishing point fitted robustly to segments: the point, which segments agree with it, and its
    bootstrap spread in pixels."""

    point: VanishingPoint
    inliers: np.ndarray  # bool per segment
    spread_px: float  # bootstrap standard deviation of the point's position (inf when at infinity)

    @property
    def count(self) -> int:
        """How many segments agree with the point."""
        return int(self.inliers.sum())


def robust_vanishing_point(
    segments: np.ndarray,
    inlier_deg: float = 1.0,
    min_inliers: int = 2,
    seed: int = 0,
    accept: Callable[[np.ndarray], bool] | None = None,
) -> RobustVanishingPoint:
    """The point most of the segments meet at; `accept(point)` (homogeneous, unit norm) may
    rule proposals out (a vertical point that gives no real focal length, say)."""
    segs = np.asarray(segments, np.float64).reshape(-1, 4)
    if len(segs) < max(2, min_inliers):
        raise CalibrationError(
            f"a vanishing point needs at least {max(2, min_inliers)} segments, got {len(segs)}"
        )
    rng = np.random.default_rng(seed)
    lengths = np.linalg.norm(segs[:, 2:] - segs[:, :2], axis=1)
    h1 = np.column_stack([segs[:, :2], np.ones(len(segs))])
    h2 = np.column_stack([segs[:, 2:], np.ones(len(segs))])
    lines = np.cross(h1, h2)
    best_score, best = -1.0, None
    pairs = rng.choice(len(segs), size=(RANSAC_DRAWS, 2), p=lengths / lengths.sum())
    for i, j in pairs:
        if i == j:
            continue
        proposal = np.cross(lines[i], lines[j])
        norm = np.linalg.norm(proposal)
        if norm < 1e-12 or (accept is not None and not accept(proposal / norm)):
            continue
        agree = _agree(segs, proposal / norm, inlier_deg)
        score = float(lengths[agree].sum())
        if score > best_score:
            best_score, best = score, agree
    if best is None or best.sum() < min_inliers:
        found = 0 if best is None else int(best.sum())
        raise CalibrationError(
            f"only {found} of {len(segs)} segments meet at one vanishing point (at least {min_inliers} needed)"
        )
    point = vanishing_point(segs[best])
    inliers = _agree(segs, point.point, inlier_deg)
    if inliers.sum() >= min_inliers:
        point = vanishing_point(segs[inliers])
    else:
        inliers = best
    return RobustVanishingPoint(point, inliers, _spread_px(segs[inliers], rng))


def _agree(segs: np.ndarray, point: np.ndarray, inlier_deg: float) -> np.ndarray:
    """Each segment that points at `point` (homogeneous) within `inlier_deg` and does not hold it."""
    return (segment_residuals_deg(segs, point) < inlier_deg) & ~_within(segs, point)


def _within(segs: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Whether `point` (homogeneous) lies between each segment's ends, along the segment."""
    if abs(point[2]) < 1e-12:
        return np.zeros(len(segs), bool)  # at infinity: beyond every segment
    direction = segs[:, 2:] - segs[:, :2]
    along = np.sum((point[:2] / point[2] - segs[:, :2]) * direction, axis=1) / np.maximum(
        np.sum(direction * direction, axis=1), 1e-300
    )
    return (along > INSIDE_MARGIN) & (along < 1 - INSIDE_MARGIN)


def _spread_px(segs: np.ndarray, rng: np.random.Generator) -> float:
    """The bootstrap standard deviation of the least-squares point (pixels, inf past infinity)."""
    if len(segs) < 3:
        return float("inf")
    draws = []
    for _ in range(BOOTSTRAP_DRAWS):
        sample = segs[rng.integers(0, len(segs), len(segs))]
        try:
            point = vanishing_point(sample)
        except CalibrationError:
            continue
        if not point.finite:
            return float("inf")
        draws.append(point.pixel)
    if len(draws) < 2:
        return float("inf")
    return float(np.sqrt(np.trace(np.cov(np.array(draws).T))))
