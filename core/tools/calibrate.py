"""`traffic3d calibrate LINES.yaml -o CAMERA.yaml`: a camera from hand-labelled line segments.

LINES.yaml holds two sets of image segments, `along` the road and `across` it (any horizontal
lines at right angles to the road: lane markings, stop lines, the front edges of vehicles
driving straight), one scale fact, and optional checks:

    image: {width_px: 320, height_px: 240}
    principal_point_px: [159.5, 119.5]        # optional, default the image centre
    along:  [[x1, y1, x2, y2], ...]
    across: [[x1, y1, x2, y2], ...]
    scale: {distance_m: 12.19, points_px: [[u1, v1], [u2, v2]], note: "why this distance"}
    #  or  {camera_height_m: 8.0, note: ...}
    checks: [{name: lane width, distance_m: 3.66, points_px: [[u1, v1], [u2, v2]]}]

Each set gives a vanishing point by least squares (Lee & Nevatia); the two give K and R
(Dubská et al.); the scale fact gives t. Where the across lines are nearly parallel in the image
(a long lens looking down the road) their vanishing point is too far to locate; then
`across_distance` (a known width, e.g. a lane) fixes the focal length instead, the across lines
giving only the horizon's direction. It prints each segment's residual angle, the angle each
segment makes on the road with its axis once back-projected (a horizontal line keeps its
direction whatever its height), and the checks. `--frame IMG --show OUT.png` draws a one-metre
road grid and the segments over a frame.
"""

from pathlib import Path
from typing import Annotated, Any

import cv2
import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from scipy.optimize import brentq

from traffic3d.core.errors import CalibrationError, ConfigError, SourceError, validation_line
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.formats.text_file import read_text
from traffic3d.core.geometry.calibration import KnownDistance, camera_from_vanishing_points
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.vanishing import vanishing_point

Pixel = Annotated[
    float, Field(ge=-1e6, le=1e6, description="a pixel coordinate (beyond a million is damage)")
]
Segment = tuple[Pixel, Pixel, Pixel, Pixel]
Point = tuple[Pixel, Pixel]
Metres = Annotated[float, Field(gt=0, le=1e5)]


class ImageSize(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    width_px: int = Field(gt=0, le=100_000)
    height_px: int = Field(gt=0, le=100_000)


class Scale(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    distance_m: Metres | None = None
    points_px: tuple[Point, Point] | None = None
    camera_height_m: Metres | None = None
    note: str = ""

    @model_validator(mode="after")
    def _one_fact(self) -> "Scale":
        distance = self.distance_m is not None and self.points_px is not None
        if distance == (self.camera_height_m is not None):
            raise ValueError("give either distance_m with points_px, or camera_height_m")
        return self


class Check(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    name: str
    distance_m: Metres
    points_px: tuple[Point, Point]


class KnownAcross(BaseModel):
    """A known distance across the road: fixes the focal length when the across lines are too
    close to parallel in the image for their vanishing point to be found."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    distance_m: Metres
    points_px: tuple[Point, Point]
    note: str = ""


class LinesFile(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    image: ImageSize
    principal_point_px: Point | None = None
    along: list[Segment] = Field(min_length=2)
    across: list[Segment] = Field(min_length=2)
    scale: Scale
    across_distance: KnownAcross | None = None
    checks: list[Check] = Field(default_factory=list)
    source: dict[str, Any] = Field(default_factory=dict, description="where the lines were labelled")
    notes: str = ""


def read_lines(path: Path) -> LinesFile:
    text = read_text(path, "lines", ConfigError)
    try:
        return LinesFile.model_validate(yaml.safe_load(text))
    except yaml.YAMLError as exc:
        raise ConfigError(f"lines file {path}: malformed YAML: {str(exc).splitlines()[0]}") from None
    except ValidationError as exc:
        raise ConfigError(f"lines file {path}: {validation_line(exc)}") from None


def _across_on_horizon(u: np.ndarray, direction: np.ndarray, p: np.ndarray, focal: float) -> np.ndarray:
    """The across vanishing point of focal length `focal`: on the horizon through u along the
    across lines' direction, where (v - p).(u - p) = -f^2."""
    d = direction / np.linalg.norm(direction)
    a = u - p
    denominator = d @ a
    if abs(denominator) < 1e-12:
        raise CalibrationError(
            "the across lines run at right angles to the along vanishing point's direction"
        )
    s = (-focal * focal - a @ a) / denominator
    return u + s * d


def calibrate(lines: LinesFile) -> tuple[Camera, dict]:
    """The camera the labelled lines give, and the report of residuals; CalibrationError when
    they give none (parallel vanishing points, degenerate segments)."""
    try:
        camera, report = _calibrate(lines)
    except np.linalg.LinAlgError as exc:
        raise CalibrationError(f"the labelled lines are degenerate ({exc})") from None
    values = [camera.K, camera.R, camera.t, camera.distortion]
    if not all(np.all(np.isfinite(v)) for v in values):
        raise CalibrationError("the labelled lines give no finite camera (degenerate segments?)")
    return camera, report


def _calibrate(lines: LinesFile) -> tuple[Camera, dict]:
    u = vanishing_point(np.array(lines.along))
    v = vanishing_point(np.array(lines.across))
    scale = lines.scale
    known = (
        None
        if scale.distance_m is None
        else KnownDistance(scale.points_px[0], scale.points_px[1], scale.distance_m)
    )
    w, h = lines.image.width_px, lines.image.height_px
    p = (
        np.array(lines.principal_point_px)
        if lines.principal_point_px is not None
        else np.array([(w - 1) / 2, (h - 1) / 2])
    )

    def build(v_px: np.ndarray) -> Camera:
        return camera_from_vanishing_points(u.pixel, v_px, w, h, p, scale.camera_height_m, known)

    if lines.across_distance is None:
        camera = build(v.pixel)
    else:
        # the across lines give only the horizon's direction; the focal length is the one that
        # puts the known across distance at its length
        segs = np.array(lines.across)
        direction = np.sum([(s[2:] - s[:2]) * np.sign((s[2] - s[0]) or 1) for s in segs], axis=0)
        target = lines.across_distance

        def error(focal: float) -> float:
            cam = build(_across_on_horizon(u.pixel, direction, p, focal))
            pts, codes = cam.back_project(np.array(target.points_px))
            return float(np.linalg.norm(pts[0] - pts[1])) - target.distance_m if not codes.any() else 1e9

        grid = np.geomspace(0.2 * w, 50 * w, 200)
        values = [error(f) for f in grid]
        brackets = [
            i
            for i in range(len(grid) - 1)
            if np.sign(values[i]) != np.sign(values[i + 1]) and abs(values[i]) < 1e8
        ]
        if not brackets:
            raise CalibrationError("no focal length puts the known across distance at its length")
        focal = brentq(error, grid[brackets[0]], grid[brackets[0] + 1], xtol=1e-9)
        camera = build(_across_on_horizon(u.pixel, direction, p, focal))
    report = {
        "focal_px": float(camera.K[0, 0]),
        "camera_height_m": float(camera.centre_m[2]),
        "vanishing_points_px": {
            "along": u.pixel.tolist(),
            "across_least_squares": v.pixel.tolist() if v.finite else None,
        },
        "focal_from": "across distance" if lines.across_distance else "the two vanishing points",
        "residuals_deg": {
            "along": u.residuals_deg.round(3).tolist(),
            "across": v.residuals_deg.round(3).tolist(),
        },
        "road_angle_deg": {
            "along": _road_angles(camera, lines.along, 0),
            "across": _road_angles(camera, lines.across, 1),
        },
        "checks": [_check(camera, c) for c in lines.checks],
    }
    return camera, report


def _road_angles(camera: Camera, segments: list[Segment], axis: int) -> list[float]:
    """The angle each segment makes on the road with the world axis it should follow."""
    out = []
    for x1, y1, x2, y2 in segments:
        points, codes = camera.back_project(np.array([[x1, y1], [x2, y2]]))
        if codes.any():
            out.append(None)
            continue
        d = points[1, :2] - points[0, :2]
        angle = np.degrees(np.arctan2(d[1 - axis], d[axis]))
        out.append(round(float((angle + 90) % 180 - 90), 3))
    return out


def _check(camera: Camera, check: Check) -> dict:
    points, codes = camera.back_project(np.array(check.points_px))
    measured = None if codes.any() else float(np.linalg.norm(points[0] - points[1]))
    return {
        "name": check.name,
        "expected_m": check.distance_m,
        "measured_m": None if measured is None else round(measured, 3),
    }


def draw_overlay(
    camera: Camera, image: np.ndarray, lines: LinesFile, report: dict | None = None, range_m: float = 60.0
) -> np.ndarray:
    """The road grid over the visible road, from its nearest point to `range_m` beyond it (the
    near road, however far the view reaches), its lines counted from the camera's foot: one-metre
    lines, every fifth brighter and labelled with its distance from the foot (five-metre lines
    for a range past 100 m); the horizon; the segments, each with its angular residual against
    its vanishing point (from `report`); and the scale points."""
    out = image.copy()
    h, w = out.shape[:2]
    scale = max(1, round(960 / w))
    out = cv2.resize(out, (w * scale, h * scale), interpolation=cv2.INTER_CUBIC)
    foot = camera.centre_m[:2]
    probe = np.stack(np.meshgrid(np.linspace(0, w - 1, 48), np.linspace(0, h - 1, 48)), -1).reshape(-1, 2)
    ground, codes = camera.back_project(probe)
    ground = ground[codes == 0][:, :2]
    distance = np.linalg.norm(ground - foot, axis=1)
    seen = ground[distance <= distance.min() + range_m] if len(ground) else ground
    step = 1.0 if range_m <= 100 else 5.0
    if len(seen):
        lo, hi = seen.min(axis=0), seen.max(axis=0)
        _draw_grid(out, camera, foot, lo, hi, step, scale, (w, h))
    _draw_horizon(out, camera, scale)
    residuals = (report or {}).get("residuals_deg", {})
    for name, segs, colour in (("along", lines.along, (255, 80, 0)), ("across", lines.across, (60, 60, 255))):
        for k, (x1, y1, x2, y2) in enumerate(segs):
            a, b = (round(x1 * scale), round(y1 * scale)), (round(x2 * scale), round(y2 * scale))
            cv2.line(out, a, b, colour, 2, cv2.LINE_AA)
            values = residuals.get(name) or []
            if k < len(values):
                _label(out, f"{values[k]:.2f} deg", ((a[0] + b[0]) // 2 + 4, (a[1] + b[1]) // 2 - 4), colour)
    if lines.scale.points_px:
        for u, v in lines.scale.points_px:
            cv2.circle(out, (round(u * scale), round(v * scale)), 5, (0, 255, 0), 2)
    return out


def _draw_grid(out, camera: Camera, foot, lo, hi, step: float, scale: int, size: tuple[int, int]) -> None:
    """Road lines of constant x and of constant y, from `lo` to `hi`, every `step` metres
    counted from the camera's foot; every fifth labelled with its distance from the foot."""
    w, h = size
    for axis in (0, 1):
        first = foot[axis] + np.floor((lo[axis] - foot[axis]) / step) * step
        for k in np.arange(first, hi[axis] + step / 2, step):
            t = np.linspace(lo[1 - axis], hi[1 - axis], 400)
            pts = np.zeros((400, 3))
            pts[:, axis], pts[:, 1 - axis] = k, t
            pix, ok = camera.project(pts)
            keep = ok & (pix[:, 0] > -w) & (pix[:, 0] < 2 * w) & (pix[:, 1] > -h) & (pix[:, 1] < 2 * h)
            if keep.sum() < 2:
                continue
            offset = round((k - foot[axis]) / step)
            major = offset % 5 == 0
            colour = (0, 220, 255) if major else (0, 140, 160)
            line = np.round(pix[keep] * scale).astype(np.int32)
            cv2.polylines(out, [line], False, colour, 1, cv2.LINE_AA)
            inside = line[
                (line[:, 0] >= 0) & (line[:, 0] < w * scale) & (line[:, 1] >= 0) & (line[:, 1] < h * scale)
            ]
            if major and len(inside):
                label = f"{'xy'[axis]} {offset * step:+.0f} m"
                _label(out, label, tuple(int(v) for v in inside[len(inside) // 2]), colour)


def _draw_horizon(out, camera: Camera, scale: int) -> None:
    """The horizon line (where the road plane vanishes), when it crosses the image."""
    a, b, c = camera.horizon()
    h, w = out.shape[0] / scale, out.shape[1] / scale
    if abs(b) < 1e-12:
        return
    left, right = -c / b, -(a * (w - 1) + c) / b
    if max(left, right) < 0 or min(left, right) > h - 1:
        return
    cv2.line(
        out,
        (0, round(left * scale)),
        (round((w - 1) * scale), round(right * scale)),
        (200, 0, 200),
        1,
        cv2.LINE_AA,
    )
    _label(out, "horizon", (6, round(left * scale) - 4), (200, 0, 200))


def _label(out, text: str, at: tuple[int, int], colour) -> None:
    cv2.putText(out, text, at, cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, at, cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)


def read_frame(path: Path, index: int) -> np.ndarray:
    if not path.is_file():
        raise SourceError(f"frame source {path} does not exist")
    image = cv2.imread(str(path)) if path.suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp") else None
    if image is None:
        capture = cv2.VideoCapture(str(path))
        capture.set(cv2.CAP_PROP_POS_FRAMES, index)
        ok, image = capture.read()
        capture.release()
        if not ok:
            raise SourceError(f"{path}: frame {index} cannot be decoded")
    return image


def run_calibrate(
    lines_path: Path,
    out: Path,
    frame: Path | None,
    frame_index: int,
    show: Path | None,
    show_range_m: float = 60.0,
) -> dict:
    lines = read_lines(lines_path)
    camera, report = calibrate(lines)
    notes = lines.scale.note + (f"; {lines.notes}" if lines.notes else "")
    write_camera_yaml(out, camera, "vanishing_points", source=str(lines_path), notes=notes)
    if show is not None:
        if frame is None:
            raise ConfigError("--show needs --frame (an image, or a video with --frame-index)")
        cv2.imwrite(
            str(show), draw_overlay(camera, read_frame(frame, frame_index), lines, report, show_range_m)
        )
    return report
