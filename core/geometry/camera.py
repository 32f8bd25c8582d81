"""The pinhole camera with OpenCV distortion: projection, back-projection onto a plane,
horizon, vanishing points, the image-to-ground Jacobian, and 90-degree image rotations.

    x_cam = R X + t,  (x', y') = (x_cam / z_cam, y_cam / z_cam),
    (x'', y'') = distort(x', y'; k1, k2, p1, p2, k3),
    u = fx x'' + s y'' + cx,  v = fy y'' + cy.

Back-projection undistorts the pixel (iteratively, to 1e-12), casts the ray d = R^T (x', y', 1)
from the centre C = -R^T t, and intersects it with z = h. A pixel whose ray does not reach the
plane in front of the camera is flagged invalid with a reason; no NaN leaves this module.
"""

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum

import cv2
import numpy as np

from traffic3d.core.errors import CalibrationError


class Invalid(IntEnum):
    """Why a pixel has no ground point (0 means it has one)."""

    OK = 0
    ABOVE_HORIZON = 1  # the ray is parallel to the plane or rises away from it
    BEHIND_CAMERA = 2  # the plane is reached only behind the camera
    NOT_UNDISTORTABLE = 3  # outside the domain where the lens model can be inverted


REASONS = {
    Invalid.ABOVE_HORIZON: "at or above the horizon",
    Invalid.BEHIND_CAMERA: "behind the camera",
    Invalid.NOT_UNDISTORTABLE: "outside the lens model's invertible area",
}

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)


def undistort_normalised(distorted: np.ndarray, distortion: np.ndarray) -> np.ndarray:
    """OpenCV's iterative undistortion, run to convergence (OpenCV 4 names it ...Iter)."""
    src = distorted.reshape(-1, 1, 2)
    iterate = getattr(cv2, "undistortPointsIter", None)
    if iterate is not None:
        out = iterate(src, np.eye(3), distortion, None, None, _UNDISTORT_CRITERIA)
    else:
        out = cv2.undistortPoints(src, np.eye(3), distortion, R=None, P=None, criteria=_UNDISTORT_CRITERIA)
    return out.reshape(-1, 2)


def _as_points(points: np.ndarray, dim: int) -> np.ndarray:
    array = np.asarray(points, dtype=np.float64)
    return array.reshape(-1, dim)


@dataclass(frozen=True)
class Camera:
    """K (3x3, upper triangular), R (3x3 world->camera), t (3,), distortion (k1 k2 p1 p2 k3)."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(5))
    width_px: int | None = None
    height_px: int | None = None

    def __post_init__(self) -> None:
        K = np.asarray(self.K, np.float64).reshape(3, 3)
        R = np.asarray(self.R, np.float64).reshape(3, 3)
        t = np.asarray(self.t, np.float64).reshape(3)
        d = np.zeros(5)
        given = np.asarray(self.distortion, np.float64).ravel()
        if given.size > 5:
            raise CalibrationError(f"distortion has {given.size} values; at most 5 (k1 k2 p1 p2 k3)")
        d[: given.size] = given
        for name, value in (("K", K), ("R", R), ("t", t), ("distortion", d)):
            if not np.all(np.isfinite(value)):
                raise CalibrationError(f"camera {name} holds a non-finite value")
        if K[2, 2] == 0 or K[0, 0] <= 0 or K[1, 1] <= 0 or K[1, 0] or K[2, 0] or K[2, 1]:
            raise CalibrationError("K must be upper triangular with positive focal lengths")
        if (
            np.abs(R).max() > 1 + 1e-6
            or not np.allclose(R @ R.T, np.eye(3), atol=1e-6)
            or np.linalg.det(R) < 0
        ):
            raise CalibrationError("R is not a rotation (orthonormal with determinant +1)")
        object.__setattr__(self, "K", K / K[2, 2])
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "distortion", d)

    # -- basic quantities -------------------------------------------------------------------

    @property
    def centre_m(self) -> np.ndarray:
        """The camera centre C = -R^T t in world coordinates."""
        return -self.R.T @ self.t

    @property
    def has_distortion(self) -> bool:
        """Whether the camera has a lens distortion to undo."""
        return bool(np.any(self.distortion))

    # -- normalised coordinates <-> pixels --------------------------------------------------

    def distort(self, normalised: np.ndarray) -> np.ndarray:
        """Ideal normalised coordinates (x', y') to distorted ones (x'', y'')."""
        x, y = _as_points(normalised, 2).T
        k1, k2, p1, p2, k3 = self.distortion
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.column_stack([xd, yd])

    def to_pixels(self, normalised: np.ndarray, distorted: bool = True) -> np.ndarray:
        """Normalised coordinates to pixels (through the lens model unless `distorted=False`)."""
        xy = self.distort(normalised) if distorted else _as_points(normalised, 2)
        homogeneous = np.column_stack([xy, np.ones(len(xy))]) @ self.K.T
        return homogeneous[:, :2]

    def normalised(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels to ideal normalised coordinates, and a mask of those the lens model inverts."""
        uv = _as_points(pixels, 2)
        homogeneous = np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(self.K).T
        distorted = homogeneous[:, :2]
        if not self.has_distortion:
            return distorted, np.ones(len(uv), bool)
        ideal = undistort_normalised(distorted, self.distortion)
        # the iteration can settle on a wrong root far from the image centre: check by redistorting
        error = np.linalg.norm(self.distort(ideal) - distorted, axis=1) * max(self.K[0, 0], self.K[1, 1])
        return ideal, np.isfinite(ideal).all(axis=1) & (error < 1e-6)

    def undistort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Pixels to ideal pixels (the same K, no lens distortion)."""
        ideal, _ = self.normalised(pixels)
        return self.to_pixels(ideal, distorted=False)

    def distort_pixels(self, ideal_px: np.ndarray) -> np.ndarray:
        """Ideal pixels to the pixels the lens puts them at (`undistort_pixels` undone)."""
        uv = _as_points(ideal_px, 2)
        homogeneous = np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(self.K).T
        return self.to_pixels(homogeneous[:, :2])

    # -- world <-> image --------------------------------------------------------------------

    def project(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) to pixels (N, 2), and a mask of those in front of the camera.
        Pixels of points behind the camera are set to 0, never NaN."""
        X = _as_points(points_m, 3)
        cam = X @ self.R.T + self.t
        in_front = cam[:, 2] > 1e-9
        z = np.where(in_front, cam[:, 2], 1.0)
        pixels = self.to_pixels(cam[:, :2] / z[:, None])
        pixels[~in_front] = 0.0
        return pixels, in_front

    def rays(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World directions of the rays through pixels (N, 3), and the undistortable mask."""
        ideal, ok = self.normalised(pixels)
        ideal = np.where(ok[:, None], ideal, 0.0)
        return np.column_stack([ideal, np.ones(len(ideal))]) @ self.R, ok

    def back_project(self, pixels: np.ndarray, height_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) to points on the plane z = height_m (N, 3), and an `Invalid` code each.
        Invalid points are set to the camera centre's foot, never NaN."""
        directions, ok = self.rays(pixels)
        centre = self.centre_m
        dz = directions[:, 2]
        towards = (height_m - centre[2]) * dz > 0  # the ray heads for the plane
        safe = np.where(np.abs(dz) > 1e-12, dz, 1.0)
        lam = (height_m - centre[2]) / safe
        codes = np.full(len(directions), Invalid.OK, np.int8)
        codes[~towards & (np.abs(dz) <= 1e-12)] = Invalid.ABOVE_HORIZON
        codes[~towards & (np.abs(dz) > 1e-12)] = (
            Invalid.ABOVE_HORIZON if centre[2] > height_m else Invalid.BEHIND_CAMERA
        )
        codes[~ok] = Invalid.NOT_UNDISTORTABLE
        good = codes == Invalid.OK
        points = np.tile([centre[0], centre[1], height_m], (len(directions), 1))
        points[good] = centre + lam[good, None] * directions[good]
        return points, codes

    def ground_jacobian(
        self, pixels: np.ndarray, height_m: float = 0.0, step_px: float = 0.5
    ) -> tuple[np.ndarray, np.ndarray]:
        """d(x, y)/d(u, v) on the plane z = height_m at each pixel (N, 2, 2), by central
        differences, and an `Invalid` code each (the worst over the stencil)."""
        uv = _as_points(pixels, 2)
        offsets = np.array([[step_px, 0], [-step_px, 0], [0, step_px], [0, -step_px]])
        stencil = (uv[:, None, :] + offsets[None]).reshape(-1, 2)
        points, codes = self.back_project(stencil, height_m)
        points = points[:, :2].reshape(-1, 4, 2)
        jac = np.empty((len(uv), 2, 2))
        jac[:, :, 0] = (points[:, 0] - points[:, 1]) / (2 * step_px)
        jac[:, :, 1] = (points[:, 2] - points[:, 3]) / (2 * step_px)
        worst = codes.reshape(-1, 4).max(axis=1)
        jac[worst != Invalid.OK] = 0.0
        return jac, worst

    # -- lines and points at infinity -------------------------------------------------------

    def vanishing_point(self, direction: np.ndarray) -> np.ndarray:
        """The homogeneous ideal-pixel image (3,) of a world direction; last entry 0 at infinity."""
        v = self.K @ self.R @ np.asarray(direction, np.float64)
        norm = np.linalg.norm(v)
        return v / norm if norm else v

    def horizon(self, normal: Sequence[float] | np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
        """The ideal-pixel horizon line (a, b, c), a u + b v + c = 0, of planes with this normal;
        (a, b) is unit length and the ground side (below the horizon) has a u + b v + c > 0."""
        line = np.linalg.inv(self.K).T @ self.R @ np.asarray(normal, np.float64)
        line = line / np.linalg.norm(line[:2])
        # a point straight below the camera is on the ground side
        below = self.K @ self.R @ np.array([0.0, 0.0, -1.0])
        if below[2] > 0 and line @ (below / below[2]) < 0:
            line = -line
        return line

    # -- the world frame ----------------------------------------------------------------------

    def with_road_at(self, height_m: float) -> "Camera":
        """The same camera in its world moved down by `height_m`, so that the plane z = height_m
        (where a site-wide frame has the road) becomes z = 0, the road of every projection; x
        and y are unchanged."""
        return Camera(
            self.K, self.R, self.t + height_m * self.R[:, 2], self.distortion, self.width_px, self.height_px
        )

    # -- image rotation ---------------------------------------------------------------------

    def rotated(self, quarter_turns: int) -> "Camera":
        """The camera of the same image rotated clockwise by 90 degrees `quarter_turns` times.

        A pixel (u, v) of the original image becomes (H - 1 - v, u) after one clockwise turn.
        The world and the camera centre do not change; K and R do, and the tangential
        distortion coefficients turn with the image. Needs zero skew and a known image size.
        """
        camera = self
        for _ in range(quarter_turns % 4):
            camera = camera._rotated_once()
        return camera

    def image_size(self, needed_for: str) -> tuple[int, int]:
        """(width, height) in pixels, which `needed_for` cannot do without."""
        if self.width_px is None or self.height_px is None:
            raise CalibrationError(f"{needed_for} needs the camera's image size")
        return self.width_px, self.height_px

    def _rotated_once(self) -> "Camera":
        width_px, height_px = self.image_size("rotating a camera")
        if abs(self.K[0, 1]) > 1e-12:
            raise CalibrationError("rotating a camera with a skewed K is not supported")
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        K = np.array([[fy, 0, height_px - 1 - cy], [0, fx, cx], [0, 0, 1]])
        turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # x_new = -y, y_new = x
        k1, k2, p1, p2, k3 = self.distortion
        return Camera(K, turn @ self.R, turn @ self.t, np.array([k1, k2, p2, -p1, k3]), height_px, width_px)


def reason_text(code: int) -> str:
    """The words for an invalid-projection code (why a point has no road position)."""
    return REASONS[Invalid(code)]
