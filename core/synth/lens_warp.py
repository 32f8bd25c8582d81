"""A lens applied to a real frame: the image a camera would have given of the same scene through
a lens that bends by k1 (OpenCV's first radial coefficient), for testing lens fits on real
scenes with a known answer.

k1 is in the lens fit's reference normalisation (`core/calibration/lens_distortion.py`): radii
over the image diagonal, about the image centre. Negative is barrel: MEVA's cameras (KRTD) bend
like -0.1 to -0.6 in it.
"""

import cv2
import numpy as np

from traffic3d.core.geometry.camera import undistort_normalised


def _frame(width_px: int, height_px: int) -> tuple[float, np.ndarray]:
    return float(np.hypot(width_px, height_px)), np.array([width_px / 2, height_px / 2])


def through_lens(image: np.ndarray, k1_reference: float) -> np.ndarray:
    """The image as the lens shows it: each of its pixels takes the colour of the point it
    images in the lens-free frame (borders black)."""
    h, w = image.shape[:2]
    f, centre = _frame(w, h)
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    seen = np.column_stack([u.ravel(), v.ravel()])
    ideal = undistort_normalised((seen - centre) / f, np.array([k1_reference, 0, 0, 0, 0.0])) * f + centre
    map_x = ideal[:, 0].reshape(h, w).astype(np.float32)
    map_y = ideal[:, 1].reshape(h, w).astype(np.float32)
    return cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)


def through_lens_points(
    points_px: np.ndarray, k1_reference: float, width_px: int, height_px: int
) -> np.ndarray:
    """Where the lens puts points (N, 2) of the lens-free frame."""
    f, centre = _frame(width_px, height_px)
    x = (np.asarray(points_px, np.float64).reshape(-1, 2) - centre) / f
    return x * (1 + k1_reference * (x * x).sum(axis=1, keepdims=True)) * f + centre


def without_lens_points(
    points_px: np.ndarray, k1_reference: float, width_px: int, height_px: int
) -> np.ndarray:
    """Where points (N, 2) the lens shows lie in the lens-free frame (`through_lens_points` undone)."""
    f, centre = _frame(width_px, height_px)
    x = (np.asarray(points_px, np.float64).reshape(-1, 2) - centre) / f
    return undistort_normalised(x, np.array([k1_reference, 0, 0, 0, 0.0])) * f + centre
