"""Distances between convex polygons on the road (footprint quadrangles), vectorised.

The distance between two convex quadrangles is 0 when they overlap, else the smallest distance
from a corner of one to the other, which is the smallest corner-to-edge distance (DESIGN.md §3).
"""

import numpy as np


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point (N, 2) to each segment a_k b_k (K, 2): (N, K)."""
    ab = b - a
    ap = points[:, None, :] - a[None, :, :]
    length2 = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    t = np.clip(np.sum(ap * ab[None], axis=2) / length2[None], 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2)


def inside_convex(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Whether each point (N, 2) lies inside (or on) a convex polygon (K, 2) of either winding."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    rel = points[:, None, :] - polygon[None]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    return np.all(cross >= -1e-12, axis=1) | np.all(cross <= 1e-12, axis=1)


def polygon_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Distance between two convex polygons; 0 when they touch or overlap."""
    if inside_convex(p, q).any() or inside_convex(q, p).any() or _edges_cross(p, q):
        return 0.0
    pq = point_segment_distance(p, q, np.roll(q, -1, axis=0)).min()
    qp = point_segment_distance(q, p, np.roll(p, -1, axis=0)).min()
    return float(min(pq, qp))


def _edges_cross(p: np.ndarray, q: np.ndarray) -> bool:
    a, b = p, np.roll(p, -1, axis=0)
    c, d = q, np.roll(q, -1, axis=0)

    def orient(o, x, y):
        return (x[..., 0] - o[..., 0]) * (y[..., 1] - o[..., 1]) - (x[..., 1] - o[..., 1]) * (
            y[..., 0] - o[..., 0]
        )

    A, B, C, D = a[:, None], b[:, None], c[None], d[None]
    d1, d2 = orient(C, D, A), orient(C, D, B)
    d3, d4 = orient(A, B, C), orient(A, B, D)
    return bool(np.any((d1 * d2 < 0) & (d3 * d4 < 0)))


def box_footprint(centre: np.ndarray, heading_rad: float, length_m: float, width_m: float) -> np.ndarray:
    """The (4, 2) corners of a rectangle on the road, counter-clockwise."""
    a = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    b = np.array([-a[1], a[0]])
    hl, hw = length_m / 2, width_m / 2
    return np.array(
        [
            centre - hl * a - hw * b,
            centre + hl * a - hw * b,
            centre + hl * a + hw * b,
            centre - hl * a + hw * b,
        ]
    )
