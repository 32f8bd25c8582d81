"""People's heights through a camera, and the road plane that makes them people's heights.

A person standing on the road is a vertical segment from the road to the top of the head. Their
image box gives its two ends: the bottom centre where the feet meet the road, the top centre the
top of the head. Through a camera, the feet's pixel is cast onto the road plane, and the height
is where the vertical line up from there passes closest to the ray of the head's pixel. Through a
right camera and its right road plane, standing adults come out at their stature; a wrong plane
makes them all taller (the road placed too far below the camera) or shorter, by the ratio of the
camera's true height to the one it is given.

`road_height_m` finds the plane that makes the median person `stature_m` tall: a check of the
plane a site-wide camera model puts the road on (MEVA's KRTD models are in one east-north-up
frame for the whole site, whose z = 0 is "roughly the ground"). Adults' statures (NCD-RisC,
*eLife* 2016: about 1.76 m for men and 1.63 m for women in the United States and northern Europe)
average about 1.70 m with shoes; one person varies by about 4 % about that. Where the people are
not adults standing (children at a school, people sitting, people half hidden behind cars), the
figure measures them, not the plane.

Boxes are kept as standing people when they are whole (not cut by the image border), at least
`MIN_HEIGHT_PX` tall (a head's top is a pixel or two of a small box) and `MIN_ASPECT` times as
tall as they are wide (a person sitting, bending or pushing a trolley is wider).
"""

import numpy as np
from scipy.optimize import brentq

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.camera import Camera, Invalid

STATURE_M = 1.70  # adults, with shoes (see above)
MIN_HEIGHT_PX = 25.0
MIN_ASPECT = 1.5
BORDER_PX = 2.0


def standing(boxes_px: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """A mask of the boxes (N, 4: x1, y1, x2, y2) that may be people standing (see above)."""
    b = np.asarray(boxes_px, np.float64).reshape(-1, 4)
    tall = b[:, 3] - b[:, 1]
    wide = np.maximum(b[:, 2] - b[:, 0], 1e-9)
    whole = (
        (b[:, 0] > BORDER_PX)
        & (b[:, 1] > BORDER_PX)
        & (b[:, 2] < width_px - 1 - BORDER_PX)
        & (b[:, 3] < height_px - 1 - BORDER_PX)
    )
    return whole & (tall >= MIN_HEIGHT_PX) & (tall >= MIN_ASPECT * wide)


def statures_m(camera: Camera, boxes_px: np.ndarray, road_height_m: float = 0.0) -> np.ndarray:
    """The height of each box's person (N,) through `camera`, standing on the plane z =
    `road_height_m`; the boxes whose feet do not meet that plane in front of the camera, or whose
    head's ray is vertical, are left out (so the result may be shorter than the boxes)."""
    feet_px, heads_px = _axis_ends(camera, np.asarray(boxes_px, np.float64).reshape(-1, 4))
    feet, codes = camera.back_project(feet_px, road_height_m)
    d, undistorted = camera.rays(heads_px)
    # the point of the vertical line feet + h z closest to the ray C + s d: the normal
    # equations s (d.d) - h dz = -w.d and h = wz + s dz, with w = C - feet
    w = camera.centre_m - feet
    across = np.einsum("ij,ij->i", d, d) - d[:, 2] ** 2
    ok = (codes == Invalid.OK) & undistorted & (across > 1e-12)
    s = (d[ok, 2] * w[ok, 2] - np.einsum("ij,ij->i", w[ok], d[ok])) / across[ok]
    return w[ok, 2] + s * d[ok, 2]


def _axis_ends(camera: Camera, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The feet's and the head's pixels of each box: a person's axis is the image of a vertical
    line, which leans towards the vertical vanishing point away from the image centre; the box
    bounds it, so the axis passes through the box's centre, and its ends lie level with the
    box's bottom and top edges (worked in ideal pixels, where the axis is straight)."""
    n = len(b)
    middle_x = (b[:, 0] + b[:, 2]) / 2
    points = np.column_stack([middle_x, (b[:, 1] + b[:, 3]) / 2, middle_x, b[:, 1], middle_x, b[:, 3]])
    centre, top, bottom = camera.undistort_pixels(points.reshape(-1, 2)).reshape(n, 3, 2).transpose(1, 0, 2)
    vertical = camera.vanishing_point(np.array([0.0, 0.0, 1.0]))
    # the axis's direction at the box centre: towards the vertical vanishing point (or along it)
    direction = vertical[:2] - centre * vertical[2]
    direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)
    direction *= np.sign(direction[:, 1:2] + 1e-12)  # pointing down the image

    def level_with(edge: np.ndarray) -> np.ndarray:
        along = (edge[:, 1] - centre[:, 1]) / np.where(np.abs(direction[:, 1]) > 1e-9, direction[:, 1], 1.0)
        return camera.distort_pixels(centre + along[:, None] * direction)

    return level_with(bottom), level_with(top)


def road_height_m(camera: Camera, boxes_px: np.ndarray, stature_m: float = STATURE_M) -> float:
    """The height of the plane on which the median of the boxes' people is `stature_m` tall:
    between the camera's own height less 0.1 m and 100 m below z = 0. CalibrationError where no
    plane there does it (too few boxes, or people that stay short whatever the plane)."""

    def off(height: float) -> float:
        found = statures_m(camera, boxes_px, height)
        return float(np.median(found)) - stature_m if len(found) else np.nan

    top, bottom = float(camera.centre_m[2]) - 0.1, -100.0
    low, high = off(bottom), off(top)
    if not (np.isfinite(low) and np.isfinite(high)) or low * high > 0:
        raise CalibrationError(
            f"no road plane between z = {bottom:g} and {top:.1f} m makes the median of "
            f"{len(np.asarray(boxes_px).reshape(-1, 4))} people {stature_m:g} m tall"
        )
    return float(brentq(off, bottom, top, xtol=1e-4))
