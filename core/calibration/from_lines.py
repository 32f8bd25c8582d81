"""A camera from a lines file: vanishing points, principal point, focal length and scale.

The `along` segments give the road's vanishing point u by least squares (Lee & Nevatia), the
`across` segments the perpendicular one v; u and v give K and R (Dubská et al.). Where the
across lines are nearly parallel in the image (a long lens looking down the road) v is too far
to locate; then known distances fix the focal length and the horizon's angle by least squares
(`focal_from: distances`; the across segments' angles enter as residuals, and `level: true`
holds the horizon level), or one `across_distance` fixes the focal length with the across
lines giving the horizon's direction. `vertical` segments give a third vanishing point and, with u and v,
the principal point (the orthocentre of the three; else the image centre, as reported). The
scale is one fact (`scale`) or any number of known distances combined by least squares, each
reported with its residual. `straight` polylines give the lens's radial distortion first
(`lens_distortion.py`); everything else is then solved on undistorted pixels.
"""

from collections.abc import Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from traffic3d.core.calibration.known_distances import (
    Distance,
    at_height,
    best_focal_on_grid,
    fit_height,
    fit_parameters,
    relative_residuals,
    residuals,
)
from traffic3d.core.calibration.lens_distortion import RadialDistortion, fit_radial_distortion
from traffic3d.core.calibration.lines_file import Check, LinesFile, Segment
from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.calibration import camera_from_vanishing_points
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.vanishing import VanishingPoint, segment_residuals_deg, vanishing_point

FOCAL_RANGE_IMAGE_WIDTHS = (0.2, 50.0)  # focal lengths searched, in image widths
SEGMENT_ERROR_DEG = 0.5  # a labelled segment's typical angular error: its residuals' unit


def calibrate(lines: LinesFile) -> tuple[Camera, dict]:
    """The camera the labelled lines give, and the report of residuals; CalibrationError when
    they give none (parallel vanishing points, degenerate segments)."""
    try:
        camera, report = _with_distortion(lines) if lines.straight else _calibrate(lines)
    except np.linalg.LinAlgError as exc:
        raise CalibrationError(f"the labelled lines are degenerate ({exc})") from None
    values = [camera.K, camera.R, camera.t, camera.distortion]
    if not all(np.all(np.isfinite(v)) for v in values):
        raise CalibrationError("the labelled lines give no finite camera (degenerate segments?)")
    return camera, report


def across_on_horizon(u: np.ndarray, direction: np.ndarray, p: np.ndarray, focal: float) -> np.ndarray:
    """The across vanishing point of focal length `focal`: on the horizon through u along
    `direction`, where (v - p).(u - p) = -f^2."""
    d = direction / np.linalg.norm(direction)
    a = u - p
    denominator = d @ a
    if abs(denominator) < 1e-12:
        raise CalibrationError("the horizon's direction runs at right angles to the road's vanishing point")
    s = (-focal * focal - a @ a) / denominator
    return u + s * d


def orthocentre(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The principal point from three orthogonal vanishing points: their triangle's orthocentre,
    which lies inside it only when the triangle is acute (else the points are not orthogonal
    directions of any camera)."""
    sides = [b - a, c - b, a - c]
    if any(s @ t >= 0 for s, t in zip(sides, sides[1:] + sides[:1], strict=True)):
        raise CalibrationError(
            "the three vanishing points do not form an acute triangle, so they give no principal "
            "point: check the vertical segments or give principal_point_px"
        )
    A = np.array([b - c, a - c])
    return np.linalg.solve(A, np.array([(b - c) @ a, (a - c) @ b]))


def _principal_point(
    lines: LinesFile, u: VanishingPoint, v: VanishingPoint | None, z: VanishingPoint | None
) -> tuple[np.ndarray, str]:
    w, h = lines.image.width_px, lines.image.height_px
    if lines.principal_point_px is not None:
        return np.array(lines.principal_point_px, np.float64), "given"
    if z is not None and v is not None and u.finite and v.finite and z.finite:
        return orthocentre(u.pixel, v.pixel, z.pixel), "the three vanishing points"
    return np.array([(w - 1) / 2, (h - 1) / 2]), "the image centre (assumed)"


def _distances(checks: list[Check]) -> list[Distance]:
    return [Distance(c.name, c.points_px[0], c.points_px[1], c.distance_m) for c in checks]


def _scale_distances(lines: LinesFile) -> list[Distance]:
    scale = lines.scale
    if scale is not None and scale.distance_m is not None and scale.points_px is not None:
        a, b = scale.points_px
        return [Distance("scale", a, b, scale.distance_m)]
    return _distances(lines.distances)


def _scaled(unit: Camera, lines: LinesFile) -> Camera:
    if lines.scale is not None and lines.scale.camera_height_m is not None:
        return at_height(unit, lines.scale.camera_height_m)
    return fit_height(unit, _scale_distances(lines))


def _horizon_direction(lines: LinesFile) -> np.ndarray:
    if lines.level:
        return np.array([1.0, 0.0])
    segs = np.array(lines.across, np.float64)
    return np.sum([(s[2:] - s[:2]) * np.sign((s[2] - s[0]) or 1) for s in segs], axis=0)


def _undistorted(lines: LinesFile, distortion: RadialDistortion) -> LinesFile:
    """The lines file with every pixel moved to where a lens without distortion puts it."""

    def points(values) -> list:
        return [tuple(p) for p in distortion.undistort(np.array(values, np.float64).reshape(-1, 2))]

    def segments(values) -> list:
        return [(*a, *b) for a, b in zip(*[iter(points(values))] * 2, strict=True)] if values else []

    def moved(block):
        return (
            None if block is None else block.model_copy(update={"points_px": tuple(points(block.points_px))})
        )

    scale = lines.scale
    if scale is not None and scale.points_px is not None:
        scale = moved(scale)
    return lines.model_copy(
        update={
            "along": segments(lines.along),
            "across": segments(lines.across),
            "vertical": segments(lines.vertical),
            "scale": scale,
            "distances": [moved(d) for d in lines.distances],
            "checks": [moved(c) for c in lines.checks],
            "across_distance": moved(lines.across_distance),
            "straight": [],
        }
    )


def _with_distortion(lines: LinesFile) -> tuple[Camera, dict]:
    """Radial distortion from the straight polylines first, then the camera from the
    undistorted lines, given the distortion for its focal length."""
    w, h = lines.image.width_px, lines.image.height_px
    centre = lines.principal_point_px or ((w - 1) / 2, (h - 1) / 2)
    distortion = fit_radial_distortion([np.array(p) for p in lines.straight], np.array(centre), w, h)
    camera, report = _calibrate(_undistorted(lines, distortion))
    k1 = distortion.k1_for_focal(camera.K[0, 0])
    camera = Camera(
        camera.K, camera.R, camera.t, np.array([k1, 0, 0, 0, 0.0]), camera.width_px, camera.height_px
    )
    report["distortion"] = {
        "k1": k1,
        "straight_lines_rms_px": {
            "as_seen": round(distortion.rms_before_px, 3),
            "undistorted": round(distortion.rms_after_px, 3),
        },
    }
    return camera, report


def _fit_to_distances(lines: LinesFile, u: VanishingPoint, p: np.ndarray) -> Camera:
    """Focal length, horizon angle (unless level) and height fitted to the known distances, with
    the across segments' angles to their vanishing point as residuals too (in units of
    SEGMENT_ERROR_DEG)."""
    w = lines.image.width_px
    across = np.array(lines.across, np.float64).reshape(-1, 4)

    def across_residuals(camera: Camera) -> np.ndarray:
        v = camera.vanishing_point(np.array([0.0, 1.0, 0.0]))
        return segment_residuals_deg(across, v) / SEGMENT_ERROR_DEG

    camera, _ = fit_focal_on_horizon(
        u.pixel,
        _horizon_direction(lines) if lines.across else np.array([1.0, 0.0]),
        p,
        (lines.image.width_px, lines.image.height_px),
        _distances(lines.distances),
        (FOCAL_RANGE_IMAGE_WIDTHS[0] * w, FOCAL_RANGE_IMAGE_WIDTHS[1] * w),
        fit_angle=not lines.level,
        extra=across_residuals if len(across) else None,
    )
    return camera


def fit_focal_on_horizon(
    u: np.ndarray,
    horizon: np.ndarray,
    p: np.ndarray,
    size_px: tuple[int, int],
    distances: Sequence[Distance],
    focal_range_px: tuple[float, float],
    fit_angle: bool,
    search_deg: float = 0.0,
    extra: Callable[[Camera], np.ndarray] | None = None,
) -> tuple[Camera, np.ndarray]:
    """The camera whose horizon runs through the road's vanishing point u along `horizon` (with
    `fit_angle`, at the angle that fits best, starting there) and whose focal length and height
    best fit the known distances (`known_distances.py`; `extra` adds residuals), and the
    standard errors of (log focal length[, horizon angle]) for distances DISTANCE_ERROR off.
    The start is the best focal length on a grid, at the given angle, or, with `search_deg`, at
    each whole degree within that of it (a camera whose roll nothing else shows)."""
    theta0 = float(np.arctan2(horizon[1], horizon[0]))
    if abs(theta0) > np.pi / 2:
        theta0 -= np.sign(theta0) * np.pi

    def at(focal: float, theta: float) -> Camera:
        v = across_on_horizon(u, np.array([np.cos(theta), np.sin(theta)]), p, focal)
        return camera_from_vanishing_points(u, v, *size_px, p, camera_height_m=1.0)

    def unit_for(x: np.ndarray) -> Camera:
        return at(float(np.exp(x[0])), float(x[1]) if fit_angle else theta0)

    starts: list[tuple[float, np.ndarray]] = []
    failure: CalibrationError | None = None
    for theta in (theta0 + np.radians(np.arange(-search_deg, search_deg + 0.5, 1.0))).tolist():

        def on_horizon(focal: float, theta: float = theta) -> Camera:
            return at(focal, theta)

        try:
            focal = best_focal_on_grid(on_horizon, distances, focal_range_px)
        except CalibrationError as exc:
            failure = exc
            continue
        r = relative_residuals(on_horizon(focal), distances)
        starts.append((float(r @ r), np.array([np.log(focal), theta])))
    if not starts:
        raise failure or CalibrationError("no focal length puts every known distance on the road")
    x0, x_scale = min(starts, key=lambda start: start[0])[1], np.array([0.05, 0.01])
    if not fit_angle:
        x0, x_scale = x0[:1], x_scale[:1]
    fitted: dict = {}
    camera = fit_parameters(unit_for, distances, x0, x_scale, extra, fitted)
    return camera, fitted["x_std"]


def _calibrate(lines: LinesFile) -> tuple[Camera, dict]:
    w, h = lines.image.width_px, lines.image.height_px
    u = vanishing_point(np.array(lines.along))
    v = vanishing_point(np.array(lines.across)) if len(lines.across) >= 2 else None
    z = vanishing_point(np.array(lines.vertical)) if lines.vertical else None
    p, p_from = _principal_point(lines, u, v, z)

    def unit(v_px: np.ndarray) -> Camera:
        return camera_from_vanishing_points(u.pixel, v_px, w, h, p, camera_height_m=1.0)

    def unit_for_focal(focal: float) -> Camera:
        return unit(across_on_horizon(u.pixel, _horizon_direction(lines), p, focal))

    if lines.focal_from == "distances":
        camera = _fit_to_distances(lines, u, p)
        focal_from = f"{len(lines.distances)} known distances (least squares)"
    elif lines.across_distance is not None:
        target = lines.across_distance

        def error(focal: float) -> float:
            cam = _scaled(unit_for_focal(focal), lines)
            pts, codes = cam.back_project(np.array(target.points_px))
            return float(np.linalg.norm(pts[0] - pts[1])) - target.distance_m if not codes.any() else 1e9

        grid = np.geomspace(FOCAL_RANGE_IMAGE_WIDTHS[0] * w, FOCAL_RANGE_IMAGE_WIDTHS[1] * w, 200)
        values = [error(f) for f in grid]
        brackets = [
            i
            for i in range(len(grid) - 1)
            if np.sign(values[i]) != np.sign(values[i + 1]) and abs(values[i]) < 1e8
        ]
        if not brackets:
            raise CalibrationError("no focal length puts the known across distance at its length")
        focal = brentq(error, grid[brackets[0]], grid[brackets[0] + 1], xtol=1e-9)
        camera = _scaled(unit_for_focal(focal), lines)
        focal_from = "across distance"
    else:
        if v is None:
            raise CalibrationError(
                "the focal length needs two across lines, an across distance or known distances"
            )
        camera = _scaled(unit(v.pixel), lines)
        focal_from = "the two vanishing points"
    report = {
        "focal_px": float(camera.K[0, 0]),
        "camera_height_m": float(camera.centre_m[2]),
        "principal_point_px": p.tolist(),
        "principal_point_from": p_from,
        "focal_from": focal_from,
        "horizon": "level (assumed)" if lines.level else "from the across lines",
        "vanishing_points_px": {
            "along": u.pixel.tolist(),
            "across_least_squares": v.pixel.tolist() if v is not None and v.finite else None,
            "vertical": z.pixel.tolist() if z is not None and z.finite else None,
        },
        "residuals_deg": {
            "along": u.residuals_deg.round(3).tolist(),
            "across": v.residuals_deg.round(3).tolist() if v is not None else [],
            "vertical": z.residuals_deg.round(3).tolist() if z is not None else [],
        },
        "road_angle_deg": {
            "along": _road_angles(camera, lines.along, 0),
            "across": _road_angles(camera, lines.across, 1),
        },
        "distances": residuals(camera, _distances(lines.distances)),
        "checks": [_check(camera, c) for c in lines.checks],
    }
    return camera, report


def _road_angles(camera: Camera, segments: list[Segment], axis: int) -> list[float | None]:
    """The angle each segment makes on the road with the world axis it should follow (None for
    one beyond the horizon)."""
    out: list[float | None] = []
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
