"""A camera from two vanishing points of orthogonal road directions (Dubská et al. 2014).

With the principal point p, square pixels and zero skew, the vanishing points u and v of two
orthogonal ground directions give the focal length f = sqrt(-(u - p).(v - p)) and the camera
frame's view of the world axes: d_u ~ (u - p, f), d_v ~ (v - p, f), d_w = d_u x d_v. The world
x axis runs along d_u (towards u), y along d_v, z up; the origin is the road point under the
camera. One scale fact fixes the translation: the camera height, or the known distance between
two image points on the road.
"""

from dataclasses import dataclass

import numpy as np

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.camera import Camera


@dataclass(frozen=True)
class KnownDistance:
    """Two image points on the road and the distance between them in metres."""

    a_px: tuple[float, float]
    b_px: tuple[float, float]
    distance_m: float


def rotation_from_vanishing_points(
    u: np.ndarray, v: np.ndarray, principal_point: np.ndarray
) -> tuple[float, np.ndarray]:
    """Focal length and world->camera rotation from two finite orthogonal vanishing points."""
    u, v, p = (np.asarray(x, np.float64) for x in (u, v, principal_point))
    dot = float((u - p) @ (v - p))
    if dot >= 0:
        raise CalibrationError(
            "the two vanishing points cannot be orthogonal directions for this principal point "
            f"((u - p).(v - p) = {dot:.1f} must be negative)"
        )
    f = np.sqrt(-dot)
    d_u = np.append(u - p, f)
    d_v = np.append(v - p, f)
    d_u /= np.linalg.norm(d_u)
    d_v /= np.linalg.norm(d_v)
    d_w = np.cross(d_u, d_v)
    # z must be up: in camera coordinates (y down the image) "up" has a negative y component
    if d_w[1] > 0:
        d_v, d_w = -d_v, -d_w
    R = np.column_stack([d_u, d_v, d_w])  # columns: the world axes seen from the camera
    return f, R


def camera_from_vanishing_points(
    u_px: np.ndarray,
    v_px: np.ndarray,
    width_px: int,
    height_px: int,
    principal_point_px: np.ndarray | None = None,
    camera_height_m: float | None = None,
    known_distance: KnownDistance | None = None,
) -> Camera:
    """K, R, t from two vanishing points, the principal point (default: the image centre) and
    exactly one scale fact."""
    if (camera_height_m is None) == (known_distance is None):
        raise CalibrationError("give exactly one scale fact: the camera height or a known distance")
    p = np.array(
        principal_point_px if principal_point_px is not None else ((width_px - 1) / 2, (height_px - 1) / 2)
    )
    f, R = rotation_from_vanishing_points(u_px, v_px, p)
    K = np.array([[f, 0, p[0]], [0, f, p[1]], [0, 0, 1]])
    unit = Camera(K, R, -R @ np.array([0.0, 0.0, 1.0]), np.zeros(5), width_px, height_px)
    if camera_height_m is not None:
        if camera_height_m <= 0:
            raise CalibrationError(f"camera height must be positive, got {camera_height_m}")
        height = camera_height_m
    elif known_distance is not None:
        points, codes = unit.back_project(np.array([known_distance.a_px, known_distance.b_px]))
        if np.any(codes):
            raise CalibrationError("a known-distance point is at or above the horizon of this calibration")
        at_unit = float(np.linalg.norm(points[0] - points[1]))
        if at_unit < 1e-12 or known_distance.distance_m <= 0:
            raise CalibrationError("the known distance's two points must differ and the distance be positive")
        height = known_distance.distance_m / at_unit
    return Camera(K, R, -R @ np.array([0.0, 0.0, height]), np.zeros(5), width_px, height_px)
