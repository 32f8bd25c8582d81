"""Vanishing points from labelled line segments, by least squares (after Lee & Nevatia 2011).

Each segment (x1, y1, x2, y2) gives the homogeneous line l = p1 x p2. Coordinates are first
centred and scaled (Hartley's conditioning), each line is normalised and weighted by its
segment's length, and the vanishing point is the right singular vector of the smallest singular
value of the stacked lines. Each segment's residual is the angle between it and the line from
its midpoint to the vanishing point.
"""

from dataclasses import dataclass

import numpy as np

from traffic3d.core.errors import CalibrationError


@dataclass(frozen=True)
class VanishingPoint:
    """A vanishing point (homogeneous, possibly at infinity) and each segment's angle from the line through
    it."""

    point: np.ndarray  # homogeneous (3,), unit norm; last entry ~0 for a point at infinity
    residuals_deg: np.ndarray  # one per segment

    @property
    def finite(self) -> bool:
        """Whether the point is finite (not at infinity)."""
        return abs(self.point[2]) > 1e-12

    @property
    def pixel(self) -> np.ndarray:
        """The point in pixels; one at infinity (parallel segments) has none, and says so."""
        if not self.finite:
            raise CalibrationError(
                "the vanishing point is at infinity (the segments are parallel in the image)"
            )
        return self.point[:2] / self.point[2]


def vanishing_point(segments: np.ndarray) -> VanishingPoint:
    """The least-squares vanishing point of image segments (rows x1, y1, x2, y2): the point nearest every
    segment's line, the lines weighted by their lengths, in normalised coordinates."""
    segs = np.asarray(segments, np.float64).reshape(-1, 4)
    if len(segs) < 2:
        raise CalibrationError(f"a vanishing point needs at least 2 segments, got {len(segs)}")
    p1, p2 = segs[:, :2], segs[:, 2:]
    lengths = np.linalg.norm(p2 - p1, axis=1)
    if np.any(lengths < 1e-9):
        raise CalibrationError(f"segment {int(np.argmin(lengths))} has zero length")
    points = np.vstack([p1, p2])
    centre = points.mean(axis=0)
    scale = np.sqrt(2) / np.mean(np.linalg.norm(points - centre, axis=1))
    T = np.array([[scale, 0, -scale * centre[0]], [0, scale, -scale * centre[1]], [0, 0, 1]])
    h1 = np.column_stack([p1, np.ones(len(segs))]) @ T.T
    h2 = np.column_stack([p2, np.ones(len(segs))]) @ T.T
    lines = np.cross(h1, h2)
    lines /= np.linalg.norm(lines[:, :2], axis=1, keepdims=True)
    weighted = lines * (lengths / lengths.mean())[:, None]
    _, _, vt = np.linalg.svd(weighted)
    conditioned = vt[-1]
    point = np.linalg.solve(T, conditioned)
    point /= np.linalg.norm(point)
    return VanishingPoint(point, segment_residuals_deg(segs, point))


def segment_residuals_deg(segments: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The angle between each segment and the line from its midpoint to the vanishing point."""
    segs = np.asarray(segments, np.float64).reshape(-1, 4)
    direction = segs[:, 2:] - segs[:, :2]
    middle = (segs[:, :2] + segs[:, 2:]) / 2
    towards = point[:2][None, :] - point[2] * middle  # works for points at infinity too
    cos = np.abs(np.sum(direction * towards, axis=1)) / (
        np.linalg.norm(direction, axis=1) * np.maximum(np.linalg.norm(towards, axis=1), 1e-300)
    )
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))
