"""The four-point mode of `traffic3d calibrate`: image points whose road coordinates are known
(the corners of a rectangle of known size, say), written as a homography file or, where they
fix one, a camera.

    image: {width_px: 1920, height_px: 1080}
    road_points:                       # four or more, no three in a line
      - {image_px: [812, 604], road_m: [0, 0]}
      - {image_px: [1130, 610], road_m: [3.5, 0]}
      - ...
    write: homography                  # or camera
    principal_point_px: [959.5, 539.5] # camera only; default the image centre

The homography is the least-squares fit through every point (exact through four), each point's
residual reported in metres. A camera comes from the homography H = K [r1 r2 t] (Zhang 2000):
with square pixels and the principal point known, r1 . r2 = 0 and |r1| = |r2| each give the
focal length, combined by least squares; R is then made orthonormal. Road coordinates must be
counter-clockwise seen from above (x then y as on a map), so that z points up.
"""

from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from traffic3d.core.calibration.lines_file import ImageSize, Point
from traffic3d.core.errors import CalibrationError, ConfigError, validation_line
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.formats.homography_yaml import HomographyFile, Obtained, write_homography_file
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.homography import Homography


class RoadPoint(BaseModel):
    """An image point and where it lies on the road, in metres."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    image_px: Point
    road_m: tuple[float, float]


class PointsFile(BaseModel):
    """A four-point calibration file: at least four road points, and whether to write a homography or a
    camera."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    image: ImageSize
    road_points: list[RoadPoint] = Field(min_length=4)
    write: Literal["homography", "camera"] = "homography"
    principal_point_px: Point | None = None
    source: dict[str, Any] = Field(default_factory=dict)
    notes: str = ""


def is_points_file(raw: object) -> bool:
    """Whether a parsed calibration file is a points file (it has `road_points`) rather than a lines file."""
    return isinstance(raw, dict) and "road_points" in raw


def parse_points(raw: object, path: Path) -> PointsFile:
    """A points file from its parsed YAML; what is wrong is named with `path` and the key, in one line."""
    try:
        return PointsFile.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(f"points file {path}: {validation_line(exc)}") from None


def _arrays(points: PointsFile) -> tuple[np.ndarray, np.ndarray]:
    image = np.array([p.image_px for p in points.road_points], np.float64)
    road = np.array([p.road_m for p in points.road_points], np.float64)
    for name, pts in (("image", image), ("road", road)):
        centred = pts - pts.mean(axis=0)
        singular = np.linalg.svd(centred, compute_uv=False)
        if singular[-1] < 1e-6 * max(singular[0], 1e-12):
            raise CalibrationError(f"the {name} points lie on one line: they fix no homography")
    return image, road


def homography_from_points(points: PointsFile) -> tuple[Homography, list[dict]]:
    """The image-to-road homography through the points and each point's residual in metres."""
    image, road = _arrays(points)
    matrix, _ = cv2.findHomography(image, road, 0)
    if matrix is None:
        raise CalibrationError("the road points fix no homography (three of them in a line?)")
    homography = Homography(matrix, 1.0, points.image.width_px, points.image.height_px)
    mapped, ok = homography.to_road(image)
    residuals = [
        {
            "image_px": list(p.image_px),
            "road_m": list(p.road_m),
            "residual_m": None if not ok[k] else round(float(np.linalg.norm(mapped[k] - road[k])), 4),
        }
        for k, p in enumerate(points.road_points)
    ]
    return homography, residuals


def camera_from_homography(
    image_to_road: np.ndarray, principal_point_px: np.ndarray, width_px: int, height_px: int
) -> Camera:
    """The camera whose road plane maps to the image as the inverse of `image_to_road`."""
    G = np.linalg.inv(np.asarray(image_to_road, np.float64))  # road (x, y, 1) -> image
    shift = np.array([[1, 0, -principal_point_px[0]], [0, 1, -principal_point_px[1]], [0, 0, 1]])
    G = shift @ G
    g1, g2 = G[:, 0], G[:, 1]
    # in w = 1 / f^2: r1 . r2 = 0 and |r1|^2 = |r2|^2
    a = np.array([g1[0] * g2[0] + g1[1] * g2[1], (g1[0] ** 2 + g1[1] ** 2) - (g2[0] ** 2 + g2[1] ** 2)])
    b = np.array([g1[2] * g2[2], g1[2] ** 2 - g2[2] ** 2])
    w = -(a @ b) / (a @ a) if a @ a > 0 else -1.0
    if not w > 0:
        raise CalibrationError(
            "the road points fix no focal length (the camera looks straight down at the road, or "
            "the points are inconsistent): write a homography instead"
        )
    f = 1.0 / np.sqrt(w)
    K = np.array([[f, 0, principal_point_px[0]], [0, f, principal_point_px[1]], [0, 0, 1.0]])
    columns = np.linalg.inv(np.diag([f, f, 1.0])) @ G
    scale = 2.0 / (np.linalg.norm(columns[:, 0]) + np.linalg.norm(columns[:, 1]))
    columns *= scale
    if columns[2, 2] < 0:  # the road's origin must be in front of the camera
        columns = -columns
    r1, r2, t = columns[:, 0], columns[:, 1], columns[:, 2]
    u, _, vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = u @ vt
    camera = Camera(K, R, t, np.zeros(5), width_px, height_px)
    if camera.centre_m[2] <= 0:
        raise CalibrationError(
            "the road coordinates are mirrored: give x and y counter-clockwise seen from above (as on a map)"
        )
    return camera


def calibrate_points(points: PointsFile) -> tuple[Homography | Camera, dict]:
    """The homography of the road points (or, with `write: camera`, the camera it factors into, principal
    point at the centre unless given) and a report with each point's residual."""
    homography, residuals = homography_from_points(points)
    report: dict = {"points": residuals, "write": points.write}
    if points.write == "homography":
        return homography, report
    w, h = points.image.width_px, points.image.height_px
    p = np.array(points.principal_point_px or ((w - 1) / 2, (h - 1) / 2), np.float64)
    camera = camera_from_homography(homography.matrix, p, w, h)
    image, road = _arrays(points)
    ground, codes = camera.back_project(image)
    report["focal_px"] = float(camera.K[0, 0])
    report["camera_height_m"] = float(camera.centre_m[2])
    report["camera_residuals_m"] = [
        None if c else round(float(np.linalg.norm(g[:2] - r)), 4)
        for g, r, c in zip(ground, road, codes, strict=True)
    ]
    return camera, report


def write_points_result(out: Path, result: Homography | Camera, points: PointsFile, source: str) -> None:
    """What the four-point mode gives, written to `out`: the camera, or the homography file."""
    if isinstance(result, Camera):
        write_camera_yaml(out, result, "four_points", source=source, notes=points.notes or None)
        return
    content = HomographyFile(
        image_to_road=result.matrix.tolist(),
        units_per_m=1.0,
        image={"width_px": points.image.width_px, "height_px": points.image.height_px},
        obtained=Obtained(method="four_points", source=source, notes=points.notes or None),
    )
    write_homography_file(out, content)
