"""`calibrate --show`: the road grid from the camera's foot, the horizon and the labelled
segments with their residuals, drawn over a frame; for the four-point mode, the homography's
road grid, its horizon and each point with its residual."""

from collections.abc import Callable
from functools import partial

import cv2
import numpy as np

from traffic3d.core.calibration.lines_file import LinesFile
from traffic3d.core.calibration.road_points import PointsFile
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.homography import Homography

COLOURS = {
    "along": (255, 80, 0),
    "across": (60, 60, 255),
    "vertical": (0, 200, 0),
    "trajectories": (0, 200, 255),
}


def lines_marks(lines: LinesFile) -> tuple[dict[str, list], list]:
    """A lines file's segments by set, and its scale and distance points, for `draw_overlay`."""
    points = [p for d in lines.distances for p in d.points_px]
    if lines.scale is not None and lines.scale.points_px:
        points += list(lines.scale.points_px)
    return {"along": lines.along, "across": lines.across, "vertical": lines.vertical}, points


def draw_overlay(
    camera: Camera,
    image: np.ndarray,
    segments: dict[str, list],
    points: list,
    report: dict | None = None,
    range_m: float = 60.0,
) -> np.ndarray:
    """The road grid over the visible road, from its nearest point to `range_m` beyond it (the
    near road, however far the view reaches), its lines counted from the camera's foot: one-metre
    lines, every fifth brighter and labelled with its distance from the foot (five-metre lines
    for a range past 100 m); the horizon; the segments by set ("along", "across", "vertical",
    "trajectories"), each with its angular residual against its vanishing point where `report`
    has one; and the points of the scale and known distances."""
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
        _draw_grid(out, partial(_on_road, camera), foot, lo, hi, step, scale, (w, h))
    _draw_horizon(out, camera.horizon(), scale)
    residuals = (report or {}).get("residuals_deg", {})
    for name, segs in segments.items():
        colour = COLOURS.get(name, (255, 255, 255))
        for k, (x1, y1, x2, y2) in enumerate(segs):
            a, b = (round(x1 * scale), round(y1 * scale)), (round(x2 * scale), round(y2 * scale))
            cv2.line(out, a, b, colour, 2, cv2.LINE_AA)
            values = residuals.get(name) or []
            if k < len(values):
                _label(out, f"{values[k]:.2f} deg", ((a[0] + b[0]) // 2 + 4, (a[1] + b[1]) // 2 - 4), colour)
    for u, v in points:
        cv2.circle(out, (round(u * scale), round(v * scale)), 5, (0, 255, 0), 2)
    return out


def draw_homography_overlay(
    homography: Homography, image: np.ndarray, points: list[dict], range_m: float = 60.0
) -> np.ndarray:
    """`calibrate --show` for the four-point mode: the road grid of the points' own frame (lines
    of constant road x and y, every metre, every fifth labelled with its coordinate) over the
    road seen within `range_m` of the points (without points: of the nearest road in view),
    the horizon where it crosses the image, and each point with its residual in metres
    (`points`: the report's, with `image_px`, `road_m` and `residual_m`)."""
    out = image.copy()
    h, w = out.shape[:2]
    scale = max(1, round(960 / w))
    out = cv2.resize(out, (w * scale, h * scale), interpolation=cv2.INTER_CUBIC)
    probe = np.stack(np.meshgrid(np.linspace(0, w - 1, 48), np.linspace(0, h - 1, 48)), -1).reshape(-1, 2)
    road, ok = homography.to_road(probe)
    if points:
        centre = np.mean([p["road_m"] for p in points], axis=0)
    elif ok.any():
        centre = road[ok][np.argmax(probe[ok][:, 1])]  # the road at the image's bottom
    else:
        centre = np.zeros(2)
    seen = road[ok & (np.linalg.norm(road - centre, axis=1) <= range_m)]
    step = 1.0 if range_m <= 100 else 5.0
    if len(seen):
        lo, hi = seen.min(axis=0), seen.max(axis=0)
        _draw_grid(out, partial(_through, homography), np.zeros(2), lo, hi, step, scale, (w, h))
    _draw_horizon(out, homography.matrix[2], scale)  # where W = 0
    for point in points:
        u, v = point["image_px"]
        at = (round(u * scale), round(v * scale))
        cv2.circle(out, at, 5, (0, 255, 0), 2)
        residual = point.get("residual_m")
        _label(out, "-" if residual is None else f"{residual:.2f} m", (at[0] + 7, at[1] - 7), (0, 255, 0))
    return out


def _on_road(camera: Camera, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Road points (N, 2) through the camera: pixels and whether each is in front of it."""
    return camera.project(np.column_stack([xy, np.zeros(len(xy))]))


def _through(homography: Homography, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Road points (N, 2) through the homography (each on the road's side of its horizon)."""
    pixels = homography.to_image(xy)
    _, ok = homography.to_road(pixels)
    return pixels, ok


def _draw_grid(
    out,
    to_image: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    origin,
    lo,
    hi,
    step: float,
    scale: int,
    size: tuple[int, int],
) -> None:
    """Road lines of constant x and of constant y, from `lo` to `hi`, every `step` metres
    counted from `origin` (the camera's foot, or the road frame's 0); every fifth labelled with
    its coordinate from there."""
    w, h = size
    for axis in (0, 1):
        first = origin[axis] + np.floor((lo[axis] - origin[axis]) / step) * step
        for k in np.arange(first, hi[axis] + step / 2, step):
            t = np.linspace(lo[1 - axis], hi[1 - axis], 400)
            pts = np.zeros((400, 2))
            pts[:, axis], pts[:, 1 - axis] = k, t
            pix, ok = to_image(pts)
            keep = ok & (pix[:, 0] > -w) & (pix[:, 0] < 2 * w) & (pix[:, 1] > -h) & (pix[:, 1] < 2 * h)
            if keep.sum() < 2:
                continue
            offset = round((k - origin[axis]) / step)
            major = offset % 5 == 0
            colour = (0, 220, 255) if major else (0, 140, 160)
            line = np.round(pix[keep] * scale).astype(np.int32)
            cv2.polylines(out, [line], False, colour, 1, cv2.LINE_AA)
            inside = line[
                (line[:, 0] >= 0) & (line[:, 0] < w * scale) & (line[:, 1] >= 0) & (line[:, 1] < h * scale)
            ]
            if major and len(inside):
                label = f"{'xy'[axis]} {offset * step:+.0f} m"
                at_u, at_v = inside[len(inside) // 2]
                _label(out, label, (int(at_u), int(at_v)), colour)


def _draw_horizon(out, line: np.ndarray, scale: int) -> None:
    """The horizon line a u + b v + c = 0 (where the road plane vanishes), when it crosses the
    image."""
    a, b, c = (float(v) for v in line)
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


def draw_solved(
    parsed: LinesFile | PointsFile,
    result: Camera | Homography,
    report: dict,
    image: np.ndarray,
    range_m: float = 60.0,
) -> np.ndarray:
    """`calibrate --show` of what a lines or points file gave: the camera's grid with the file's
    segments and points, or the four points' homography grid with each point's residual."""
    if isinstance(parsed, PointsFile):
        if isinstance(result, Camera):
            return draw_overlay(result, image, {}, [p.image_px for p in parsed.road_points], None, range_m)
        assert isinstance(result, Homography)
        return draw_homography_overlay(result, image, report["points"], range_m)
    assert isinstance(result, Camera)
    segments, marks = lines_marks(parsed)
    return draw_overlay(result, image, segments, marks, report, range_m)
