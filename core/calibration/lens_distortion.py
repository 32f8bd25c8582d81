"""Radial lens distortion from lines that should be straight (the plumb-line method, after
Brown 1971 and Devernay & Faugeras 2001).

Each labelled polyline follows a straight edge of the world (a kerb, a lane line, a building
edge) that the lens bends. The first radial coefficient k1 of OpenCV's model is the one that
makes every polyline straightest once undistorted: the least sum of squared distances of its
points from their own total-least-squares line. The focal length is not known yet, so k1 is
found in a provisional normalisation (radius over `REFERENCE_FOCAL` = the image diagonal) and
converted once the focal length is: k1 = k1_ref (f / f_ref)^2, the same pixel-space warp.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.camera import undistort_normalised

K1_RANGE = (-1.0, 1.0)  # in the reference normalisation: from strong barrel to strong pincushion


@dataclass(frozen=True)
class RadialDistortion:
    """A one-coefficient radial lens, held as the bend of the pixels (k1 at a reference focal length, radii
    over the image diagonal) so that it stays the same lens while the focal length is fitted; with the
    straight lines' rms distance from a line before and after it is undone."""

    k1_reference: float
    reference_focal_px: float
    principal_point_px: np.ndarray
    rms_before_px: float
    rms_after_px: float

    def undistort(self, pixels: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) to where a lens without distortion would have put them."""
        return undistort_radial(np.asarray(pixels, np.float64).reshape(-1, 2), self.k1_reference, self._K())

    def k1_for_focal(self, focal_px: float) -> float:
        """OpenCV's k1 (in coordinates normalised by the focal length) of this lens at `focal_px`."""
        return self.k1_reference * (focal_px / self.reference_focal_px) ** 2

    def _K(self) -> np.ndarray:
        f, (cx, cy) = self.reference_focal_px, self.principal_point_px
        return np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])


def undistort_radial(pixels: np.ndarray, k1: float, K: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) undistorted by the first radial coefficient k1 of OpenCV's model, in the
    normalisation of K (its focal length and principal point)."""
    if k1 == 0 or not len(pixels):
        return pixels.copy()
    f, centre = K[0, 0], K[:2, 2]
    ideal = undistort_normalised((pixels - centre) / f, np.array([k1, 0, 0, 0, 0.0]))
    return ideal * f + centre


def off_a_line_rms_px(points: np.ndarray) -> float:
    """How far points (N, 2) lie from their own total-least-squares line, rms in pixels."""
    centred = points - points.mean(axis=0)
    return float(np.linalg.svd(centred, compute_uv=False)[-1] / np.sqrt(len(points)))


def _bend_px2(polylines: list[np.ndarray], k1: float, K: np.ndarray) -> tuple[float, int]:
    total, count = 0.0, 0
    for line in polylines:
        points = undistort_radial(line, k1, K)
        centred = points - points.mean(axis=0)
        smallest = np.linalg.svd(centred, compute_uv=False)[-1]
        total += float(smallest**2)
        count += len(points)
    return total, count


def fit_radial_distortion(
    polylines: list[np.ndarray], principal_point_px: np.ndarray, width_px: int, height_px: int
) -> RadialDistortion:
    """k1 from polylines (each (N >= 3, 2)) that image straight world lines."""
    lines = [np.asarray(p, np.float64).reshape(-1, 2) for p in polylines]
    if not lines or any(len(p) < 3 for p in lines):
        raise CalibrationError("each straight line needs at least 3 points to show its bending")
    f_ref = float(np.hypot(width_px, height_px))
    p = np.asarray(principal_point_px, np.float64)
    K = np.array([[f_ref, 0, p[0]], [0, f_ref, p[1]], [0, 0, 1.0]])

    def cost(k1: float) -> float:
        return _bend_px2(lines, k1, K)[0]

    grid = np.linspace(*K1_RANGE, 81)
    best = grid[int(np.argmin([cost(k) for k in grid]))]
    step = grid[1] - grid[0]
    found = minimize_scalar(
        cost,
        bounds=(max(K1_RANGE[0], best - step), min(K1_RANGE[1], best + step)),
        method="bounded",
        options={"xatol": 1e-9},
    )
    before, n = _bend_px2(lines, 0.0, K)
    after, _ = _bend_px2(lines, float(found.x), K)
    return RadialDistortion(float(found.x), f_ref, p, float(np.sqrt(before / n)), float(np.sqrt(after / n)))
