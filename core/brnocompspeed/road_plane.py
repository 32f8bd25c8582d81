"""BrnoCompSpeed's camera convention, and its exact conversion to and from our `Camera`.

The dataset gives a camera as vp1 (along the road), vp2 (across it), the principal point pp and
a `scale`. With f = sqrt(-(vp1 - pp).(vp2 - pp)), put the camera centre at C = (ppx, ppy, 0) and
pixel (x, y) at (x, y, f). The road normal n is the unit vector along (vp1 - pp, f) x
(vp2 - pp, f) with n_z > 0, the road is the plane n.X + 10 = 0, and metres are `scale` times
distances on that plane. The camera therefore stands |n.C + 10| plane units above the road,
which is `scale * |n.C + 10|` metres: our camera from the same vanishing points and principal
point with that height maps every pixel to the same metres.
"""

import numpy as np

from traffic3d.core.brnocompspeed.files import BrnoCalibration
from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.calibration import camera_from_vanishing_points
from traffic3d.core.geometry.camera import Camera

PLANE_OFFSET = 10.0  # the constant of the dataset's plane n.X + 10 = 0


def _focal_and_normal(calibration: BrnoCalibration) -> tuple[float, np.ndarray]:
    vp1, vp2, pp = (np.asarray(v, np.float64) for v in (calibration.vp1, calibration.vp2, calibration.pp))
    dot = float((vp1 - pp) @ (vp2 - pp))
    if dot >= 0:
        raise CalibrationError(
            f"BrnoCompSpeed calibration: (vp1 - pp).(vp2 - pp) = {dot:.1f} must be negative"
        )
    f = np.sqrt(-dot)
    n = np.cross(np.append(vp1 - pp, f), np.append(vp2 - pp, f))
    n /= np.linalg.norm(n)
    return f, (n if n[2] > 0 else -n)


def road_points_m(calibration: BrnoCalibration, pixels: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) to points (N, 3) on the dataset's road plane, in metres, exactly as its
        evaluation computes them. As there, no side of the camera is checked: where n.C + 10 > 0 the
    plane lies behind the camera and every point is the mirror image through C of the true one,
    which leaves every distance as it is; a ray parallel to the plane gives a non-finite point."""
    f, n = _focal_and_normal(calibration)
    centre = np.array([calibration.pp[0], calibration.pp[1], 0.0])
    uv = np.asarray(pixels, np.float64).reshape(-1, 2)
    rays = np.column_stack([uv - centre[:2], np.full(len(uv), f)])
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = -(PLANE_OFFSET + n @ centre) / (rays @ n)
    return (centre + lam[:, None] * rays) * calibration.scale


def camera_height_m(calibration: BrnoCalibration) -> float:
    """The camera's height above the road, in metres, of a BrnoCompSpeed calibration (its road plane's
    distance times its scale)."""
    _, n = _focal_and_normal(calibration)
    centre = np.array([calibration.pp[0], calibration.pp[1], 0.0])
    return calibration.scale * abs(PLANE_OFFSET + n @ centre)


def camera_from_brno(calibration: BrnoCalibration, width_px: int, height_px: int) -> Camera:
    """Our camera for a BrnoCompSpeed calibration: the same metres for every road pixel."""
    return camera_from_vanishing_points(
        np.array(calibration.vp1),
        np.array(calibration.vp2),
        width_px,
        height_px,
        principal_point_px=np.array(calibration.pp),
        camera_height_m=camera_height_m(calibration),
    )


def brno_from_camera(camera: Camera) -> BrnoCalibration:
    """The dataset's form of one of our cameras (square pixels, no skew, no lens distortion)."""
    K = camera.K
    if camera.has_distortion or abs(K[0, 0] - K[1, 1]) > 1e-9 * K[0, 0] or abs(K[0, 1]) > 1e-12:
        raise CalibrationError(
            "a BrnoCompSpeed calibration needs square pixels, no skew and no lens distortion"
        )
    vp1 = camera.vanishing_point(np.array([1.0, 0.0, 0.0]))
    vp2 = camera.vanishing_point(np.array([0.0, 1.0, 0.0]))
    if abs(vp1[2]) < 1e-12 or abs(vp2[2]) < 1e-12:
        raise CalibrationError("a BrnoCompSpeed calibration needs both road vanishing points finite")
    unit = BrnoCalibration(
        vp1=tuple(vp1[:2] / vp1[2]), vp2=tuple(vp2[:2] / vp2[2]), pp=tuple(K[:2, 2]), scale=1.0
    )
    return unit.model_copy(update={"scale": camera.centre_m[2] / camera_height_m(unit)})
