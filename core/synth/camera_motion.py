"""Camera motions applied to real frames: what a fixed camera's image becomes when the camera is
zoomed, turned or panned (about the image centre), with known figures, and when the light
fades, for testing the view guard (`core/sources/view_guard.py`) on real scenes."""

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class CameraPose:
    """The camera's change from its first view: zoom (1 = none), turn counter-clockwise as seen,
    and the image shift in pixels (a pan and tilt of a small angle)."""

    zoom: float = 1.0
    rotation_deg: float = 0.0
    shift_px: tuple[float, float] = (0.0, 0.0)


FIXED = CameraPose()


def moved_view(image: np.ndarray, pose: CameraPose) -> np.ndarray:
    """The image as the camera in `pose` would see the scene (the border filled by reflection)."""
    if pose == FIXED:
        return image
    h, w = image.shape[:2]
    M = cv2.getRotationMatrix2D((w / 2, h / 2), pose.rotation_deg, pose.zoom)
    M[:, 2] += np.asarray(pose.shift_px, np.float64)
    return cv2.warpAffine(image, M, (w, h), borderMode=cv2.BORDER_REFLECT)


def ramped(target: CameraPose, t_s: float, start_s: float, ramp_s: float, hold_s: float) -> CameraPose:
    """The pose at `t_s` of a move to `target` that begins at `start_s`, takes `ramp_s` (0: a cut
    to a preset), holds for `hold_s` and comes back as it went."""
    back_s = start_s + ramp_s + hold_s
    if t_s < start_s or t_s >= back_s + ramp_s:
        return FIXED
    share = 1.0 if ramp_s <= 0 else min(1.0, (t_s - start_s) / ramp_s, (back_s + ramp_s - t_s) / ramp_s)
    return CameraPose(
        1.0 + (target.zoom - 1.0) * share,
        target.rotation_deg * share,
        (target.shift_px[0] * share, target.shift_px[1] * share),
    )


def dimmed(image: np.ndarray, light: float) -> np.ndarray:
    """The image under `light` times the light (1: as it is), its contrast falling with it, as
    at dusk or in fog: the camera has not moved."""
    if light >= 1.0:
        return image
    return cv2.convertScaleAbs(image, alpha=light, beta=8.0 * (1.0 - light))
