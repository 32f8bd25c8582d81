"""Distances between convex polygons on the road (footprint quadrangles), vectorised.

The distance between two convex quadrangles is 0 when they overlap, else the smallest distance
from a corner of one to the other, which is the smallest corner-to-edge distance (DESIGN.md §3).
"""

import numpy as np


def _next(polygons: np.ndarray) -> np.ndarray:
    """Each corner's successor around its polygon (T, K, 2)."""
    return np.concatenate([polygons[:, 1:], polygons[:, :1]], axis=1)


def _segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point (T, N, 2) to each segment a_k b_k (T, K, 2): (T, N, K)."""
    ab = b - a
    ap = points[:, :, None, :] - a[:, None, :, :]
    length2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)[:, None, :]
    t = np.clip(np.sum(ap * ab[:, None], axis=-1) / length2, 0.0, 1.0)
    closest = a[:, None] + t[..., None] * ab[:, None]
    return np.linalg.norm(points[:, :, None, :] - closest, axis=-1)


def _inside(points: np.ndarray, polygons: np.ndarray) -> np.ndarray:
    """Whether any point (T, N, 2) lies inside (or on) its convex polygon (T, K, 2), of either
    winding: (T,)."""
    edges = _next(polygons) - polygons
    rel = points[:, :, None, :] - polygons[:, None]
    cross = edges[:, None, :, 0] * rel[..., 1] - edges[:, None, :, 1] * rel[..., 0]
    inside = np.all(cross >= -1e-12, axis=2) | np.all(cross <= 1e-12, axis=2)
    return inside.any(axis=1)


def _edges_cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Whether any edge of p (T, N, 2) properly crosses an edge of q (T, K, 2): (T,)."""
    A, B = p[:, :, None], _next(p)[:, :, None]
    C, D = q[:, None], _next(q)[:, None]

    def orient(o, x, y):
        return (x[..., 0] - o[..., 0]) * (y[..., 1] - o[..., 1]) - (x[..., 1] - o[..., 1]) * (
            y[..., 0] - o[..., 0]
        )

    d1, d2 = orient(C, D, A), orient(C, D, B)
    d3, d4 = orient(A, B, C), orient(A, B, D)
    return np.any((d1 * d2 < 0) & (d3 * d4 < 0), axis=(1, 2))


def polygon_distances(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distances between convex polygons p[t] (T, N, 2) and q[t] (T, K, 2), all at once: (T,),
    0 where they touch or overlap (a pair at T moments of a prediction, say)."""
    touching = _inside(p, q) | _inside(q, p) | _edges_cross(p, q)
    pq = _segment_distances(p, q, _next(q)).min(axis=(1, 2))
    qp = _segment_distances(q, p, _next(p)).min(axis=(1, 2))
    return np.where(touching, 0.0, np.minimum(pq, qp))


def polygon_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Distance between two convex polygons (N, 2) and (K, 2); 0 when they touch or overlap."""
    return float(polygon_distances(p[None], q[None])[0])


def contact_normal(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The unit normal from convex polygon p (N, 2) toward q (K, 2) of the side where they meet
    or would: of the edge normals of both, the axis along which they are furthest apart (the
    separating axis; for overlapping ones, the one of least overlap)."""
    edges = np.concatenate([_next(p[None])[0] - p, _next(q[None])[0] - q])
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.maximum(np.linalg.norm(normals, axis=1), 1e-12)[:, None]
    on_p, on_q = p @ normals.T, q @ normals.T  # (N, axes), (K, axes)
    ahead = on_q.min(0) - on_p.max(0)  # q beyond p along the axis
    behind = on_p.min(0) - on_q.max(0)  # q before p
    separation = np.maximum(ahead, behind)
    best = int(np.argmax(separation))
    return normals[best] if ahead[best] >= behind[best] else -normals[best]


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
