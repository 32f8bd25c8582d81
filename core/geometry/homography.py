"""A plane-to-plane homography from the image to the road, with a scale to metres.

    (X, Y, W) = H (u, v, 1),   road point = (X / W, Y / W) / units_per_m.

This is the form in which many cameras are held when no full calibration exists (RoadTrack's
bird's-eye views, supervision's four-point transforms): it knows the road plane and nothing above
it, so it lifts points on the road (a box's bottom centre) but no 3D box.

The image's side of the horizon is the side where W has the sign it has at the bottom centre of
the image (the road in front of a surveillance camera); a point with W of the other sign or
too close to 0 maps beyond the horizon and is flagged invalid, never a NaN or an infinity.
"""

from dataclasses import dataclass, field

import numpy as np

from traffic3d.core.errors import CalibrationError

# |W| under this fraction of its value at the image's bottom centre is at the horizon
HORIZON_W_FRACTION = 1e-6


@dataclass(frozen=True)
class Homography:
    """Image (u, v) pixels to road (x, y) metres through a 3x3 matrix and a scale."""

    matrix: np.ndarray  # 3x3, image -> road units
    units_per_m: float
    width_px: int
    height_px: int
    # W at the image's bottom centre: the sign of the road's side of the horizon
    _reference_w: float = field(init=False, repr=False, compare=False, default=1.0)

    def __post_init__(self) -> None:
        matrix = np.asarray(self.matrix, dtype=np.float64)
        if matrix.shape != (3, 3) or not np.isfinite(matrix).all():
            raise CalibrationError(f"a homography is a finite 3x3 matrix, not {matrix.tolist()}")
        largest = np.abs(matrix).max()
        if largest == 0 or abs(np.linalg.det(matrix / largest)) < 1e-12:
            raise CalibrationError("the homography is singular: it maps the image onto a line")
        if not (self.units_per_m > 0 and np.isfinite(self.units_per_m)):
            raise CalibrationError(f"units_per_m must be a positive number, not {self.units_per_m}")
        object.__setattr__(self, "matrix", matrix)
        reference = matrix[2] @ (self.width_px / 2, float(self.height_px), 1.0)
        if reference == 0:
            raise CalibrationError("the image's bottom centre maps to the horizon: not a road view")
        object.__setattr__(self, "_reference_w", float(reference))

    def _mapped(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X, Y, W) of each pixel (N x 3), the mask of those on the road's side of the horizon,
        and W with 1 in place of the others'."""
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        mapped = np.column_stack([pixels, np.ones(len(pixels))]) @ self.matrix.T
        w = mapped[:, 2]
        ok = w / self._reference_w > HORIZON_W_FRACTION
        return mapped, ok, np.where(ok, w, 1.0)

    def to_road(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Road points (N x 2, metres) and a mask of the pixels that have one (on the road's
        side of the horizon); the rows of the others are 0."""
        mapped, ok, safe_w = self._mapped(pixels)
        return self._points(mapped, ok, safe_w), ok

    def to_road_with_jacobian(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`to_road`'s points, d(road m) / d(image px) at each pixel (N x 2 x 2), and the mask,
        from one mapping of the pixels."""
        mapped, ok, safe_w = self._mapped(pixels)
        return self._points(mapped, ok, safe_w), self._jacobians(mapped, ok, safe_w), ok

    def _points(self, mapped: np.ndarray, ok: np.ndarray, safe_w: np.ndarray) -> np.ndarray:
        points = mapped[:, :2] / safe_w[:, None] / self.units_per_m
        points[~ok] = 0.0
        return points

    def _jacobians(self, mapped: np.ndarray, ok: np.ndarray, safe_w: np.ndarray) -> np.ndarray:
        h = self.matrix
        # d(X/W)/du = (H00 W - X H20) / W^2, and likewise for v and for Y
        numerator = h[None, :2, :2] * safe_w[:, None, None] - mapped[:, :2, None] * h[None, 2:3, :2]
        jac = numerator / (safe_w**2)[:, None, None] / self.units_per_m
        jac[~ok] = 0.0
        return jac

    def to_image(self, points_m: np.ndarray) -> np.ndarray:
        """Road points (metres) back to image pixels (for overlays)."""
        points = np.asarray(points_m, dtype=np.float64).reshape(-1, 2) * self.units_per_m
        mapped = np.column_stack([points, np.ones(len(points))]) @ np.linalg.inv(self.matrix).T
        return mapped[:, :2] / mapped[:, 2:3]
