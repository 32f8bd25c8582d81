"""Cameras built from a pose: where it stands, where it looks, its focal length.

The synthetic world and the geometry tests use these; a real camera comes from a file.
"""

import numpy as np

from traffic3d.core.geometry.camera import Camera


def look_at_camera(
    centre_m: np.ndarray,
    yaw_rad: float,
    pitch_down_rad: float,
    focal_px: float,
    width_px: int,
    height_px: int,
    distortion: np.ndarray | None = None,
    roll_rad: float = 0.0,
    aspect: float = 1.0,
) -> Camera:
    """A camera at `centre_m` looking along compass direction `yaw_rad` (counter-clockwise from
    +x), tilted down by `pitch_down_rad`, rolled by `roll_rad`; fy = aspect * fx."""
    forward = np.array(
        [
            np.cos(yaw_rad) * np.cos(pitch_down_rad),
            np.sin(yaw_rad) * np.cos(pitch_down_rad),
            -np.sin(pitch_down_rad),
        ]
    )
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R = np.vstack([right, down, forward])
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ R
    K = np.array([[focal_px, 0, (width_px - 1) / 2], [0, focal_px * aspect, (height_px - 1) / 2], [0, 0, 1]])
    centre = np.asarray(centre_m, np.float64)
    return Camera(K, R, -R @ centre, np.zeros(5) if distortion is None else distortion, width_px, height_px)
