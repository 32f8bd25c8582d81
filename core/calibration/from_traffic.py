"""A camera from traffic alone (after Dubská et al. 2014, "Automatic camera calibration for
traffic understanding"): no labelled line, no known distance needed.

0. **The lens**: a wide lens's radial distortion, from the bend of the long trajectories
   (`lens_from_traffic.py`), where they show one beyond its uncertainty; every image point
   below is then undistorted first, and the camera carries the distortion.
1. **The road's vanishing point u** from vehicle motion: each straight trajectory (its
   road-contact image points, e.g. box bottom centres) is fitted by a line, and the lines meet
   at u (RANSAC, then least squares; `robust_vanishing.py`).
2. **The focal length and the horizon**, with the principal point at the image centre (or
   given): from a second direction of motion (crossing traffic meets at v, and
   (u - p).(v - p) = -f^2; like u, v is refined by the frame's straight lines that run to it,
   the crossing road's lane lines, stop lines and kerbs), else from the vertical edges of a
   frame (poles, posts, building and vehicle edges meet at the vertical vanishing point z:
   f^2 = -(u - p).(z - p), and the horizon is the line through u at right angles to p -> z).
3. **The scale**: from known distances if the user gives any, else from the lanes: the
   trajectories' lateral positions on the road cluster at the lane centres, whose spacing is a
   lane width. Known distances along the road and across it fix the focal length as well
   (fitted to them by least squares on the horizon step 2 gives, or on a level one), and three
   or more fix the horizon's angle too where step 2 gives nothing. `LANE_WIDTH_M` is 3.5 m,
   the usual lane of European motorways and main roads (EU TEN-T and most national standards
   give 3.5 to 3.75 m): the scale is as good as that figure, so give the local one when it is
   known.
   Where the tracks carry boxes, the vehicles' widths give the scale too
   (`vehicle_size.py`); when both do, they must agree within `SCALE_AGREEMENT` (1.5 times):
   lane widths of 3.0-3.75 m, the fleet's spread of widths (about 5 %) and a detector's box
   held wide by mirrors and shadow (up to about 20 %) part them by less, so a wider gap means
   the vanishing points are wrong (the road's directions are not parallel, or the vertical
   edges lean), and the calibration is refused rather than given.

It refuses, with a one-line reason, when the evidence is not enough: too few usable tracks,
one direction of motion and no frame with vertical edges, fewer than two lanes.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from traffic3d.core.calibration.focal_spread import focal_rel_spread
from traffic3d.core.calibration.from_lines import across_on_horizon, fit_focal_on_horizon
from traffic3d.core.calibration.known_distances import (
    DISTANCE_ERROR,
    Distance,
    at_height,
    fit_height,
    residuals,
)
from traffic3d.core.calibration.lens_distortion import RadialDistortion
from traffic3d.core.calibration.lens_from_traffic import lens_from_trajectories
from traffic3d.core.calibration.robust_vanishing import RobustVanishingPoint, robust_vanishing_point
from traffic3d.core.calibration.vehicle_size import CAR_WIDTH_M, scale_from_vehicles
from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.calibration import camera_from_vanishing_points
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.vanishing import segment_residuals_deg

MIN_TRACKS = 20  # usable trajectories needed
MIN_EXTENT = 0.04  # a trajectory must span this fraction of the image diagonal
MAX_BEND = 0.02  # rms distance off its line, as a fraction of its extent (straight driving)
MOTION_INLIER_DEG = 1.0  # a trajectory agrees with a vanishing point within this angle
SECOND_DIRECTION_MIN = 8  # trajectories a second direction of motion needs
SECOND_DIRECTION_MIN_DEG = 30.0  # and its angle on the image to the first
ROAD_LINE_SEARCH_DEG = 4.0  # frame lines this close to the motion's point may run along the road
ROAD_LINE_INLIER_DEG = 0.5
ROAD_LINE_MIN_LENGTH = 0.02  # of the image diagonal
ROAD_LINE_MIN_SEGMENTS = 5
VERTICAL_MAX_TILT_DEG = 30.0  # image segments this close to vertical may be vertical edges
VERTICAL_MIN_LENGTH = 0.015  # of the image diagonal
VERTICAL_MIN_SEGMENTS = 8
MAX_SPREAD = 0.2  # bootstrap spread of a vanishing point, as a fraction of its distance from p
LANE_WIDTH_M = 3.5
LANE_PEAK_SHARE = 0.12
LANE_VALLEY_SHARE = 0.5
SCALE_AGREEMENT = 1.5  # the lanes' and the vehicles' camera heights may differ by this factor
FOCAL_RANGE_IMAGE_WIDTHS = (0.3, 10.0)  # focal lengths a vertical vanishing point may give
ASSUMED_FOCAL_IMAGE_WIDTHS = 1.0  # the focal length taken when nothing fixes it (level: true)
HORIZON_FIT_DISTANCES = 3  # known distances that fix the focal length and the horizon's angle
MAX_DISTANCE_FOCAL_SPREAD = 0.25  # the most a focal length fitted to known distances may be unsure of


@dataclass(frozen=True)
class Trajectory:
    """One vehicle's road-contact image points, in frame order."""

    track_id: int
    frames: np.ndarray  # (N,)
    points_px: np.ndarray  # (N, 2)
    boxes_px: np.ndarray | None = None  # (N, 4) image boxes x1, y1, x2, y2, where known


def trajectory_of_boxes(track_id: int, rows: Sequence[tuple[int, float, float, float, float]]) -> Trajectory:
    """A track's trajectory from its (frame, x1, y1, x2, y2) rows: each box's bottom centre,
    where the vehicle meets the road, in frame order, with the boxes kept for their sizes."""
    array = np.array(sorted(rows), np.float64).reshape(-1, 5)
    boxes = array[:, 1:]
    bottoms = np.column_stack([(boxes[:, 0] + boxes[:, 2]) / 2, boxes[:, 3]])
    return Trajectory(track_id, array[:, 0].astype(np.int64), bottoms, boxes)


def motion_segment(trajectory: Trajectory, diagonal_px: float) -> np.ndarray | None:
    """The trajectory's fitted line as a segment (x1, y1, x2, y2) from its first to its last
    point, or None when it is too short or bends (a turn, a lane change, a tracking error)."""
    points = np.asarray(trajectory.points_px, np.float64)
    if len(points) < 5:
        return None
    centre = points.mean(axis=0)
    _, sv, vt = np.linalg.svd(points - centre, full_matrices=False)
    direction = vt[0]
    along = (points - centre) @ direction
    extent = float(along.max() - along.min())
    if extent < MIN_EXTENT * diagonal_px:
        return None
    if sv[1] / np.sqrt(len(points)) > MAX_BEND * extent:
        return None
    a, b = centre + along[0] * direction, centre + along[-1] * direction
    return np.concatenate([a, b])


def frame_segments(frame: np.ndarray) -> np.ndarray:
    """The line segments of a frame (OpenCV's LSD), (N, 4)."""
    grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    found = cv2.createLineSegmentDetector().detect(grey)[0]
    return np.zeros((0, 4)) if found is None else found.reshape(-1, 4).astype(np.float64)


def refined_by_road_lines(
    segs: np.ndarray, motion: RobustVanishingPoint, diagonal_px: float
) -> RobustVanishingPoint | None:
    """The road's vanishing point from the frame's own lines along the road (lane markings,
    kerbs, barriers), taken among those within ROAD_LINE_SEARCH_DEG of the motion's point:
    straight painted lines locate it better than trajectories, whose tracked point slides over
    the vehicle as its view changes."""
    near = road_line_candidates(segs, motion, diagonal_px)
    if len(near) < ROAD_LINE_MIN_SEGMENTS:
        return None
    try:
        found = robust_vanishing_point(near, ROAD_LINE_INLIER_DEG, ROAD_LINE_MIN_SEGMENTS, seed=3)
    except CalibrationError:
        return None
    return found if found.point.finite else None


def road_line_candidates(segs: np.ndarray, motion: RobustVanishingPoint, diagonal_px: float) -> np.ndarray:
    """The frame's segments long enough and within ROAD_LINE_SEARCH_DEG of the motion's point:
    those that may run along the road."""
    length = np.linalg.norm(segs[:, 2:] - segs[:, :2], axis=1)
    near = (segment_residuals_deg(segs, motion.point.point) < ROAD_LINE_SEARCH_DEG) & (
        length > ROAD_LINE_MIN_LENGTH * diagonal_px
    )
    return segs[near]


def vertical_segments(segs: np.ndarray, road: RobustVanishingPoint, diagonal: float) -> np.ndarray:
    """The near-vertical ones of a frame's segments, less those that point at the road's
    vanishing point (lane markings and kerbs seen end-on)."""
    d = segs[:, 2:] - segs[:, :2]
    length = np.hypot(d[:, 0], d[:, 1])
    tilt = np.degrees(np.arctan2(np.abs(d[:, 0]), np.abs(d[:, 1])))
    keep = (tilt < VERTICAL_MAX_TILT_DEG) & (length > VERTICAL_MIN_LENGTH * diagonal)
    keep &= segment_residuals_deg(segs, road.point.point) > ROAD_LINE_SEARCH_DEG
    return segs[keep]


def lane_spacing(unit: Camera, segments: np.ndarray) -> tuple[float, int]:
    """The spacing of the lane centres at the camera's height (road units) and the lanes seen:
    the trajectories' lateral road positions (world y) are smoothed into a density whose peaks
    are the lanes; the spacing is the one that makes every gap between peaks a whole number of
    lanes (an empty lane leaves a double gap); peaks below LANE_PEAK_SHARE of the highest are
    stray vehicles, not lanes."""
    ends, codes = unit.back_project(segments.reshape(-1, 2))
    ok = (codes.reshape(-1, 2) == 0).all(axis=1)
    lateral = ends[:, 1].reshape(-1, 2).mean(axis=1)[ok]
    if len(lateral) < MIN_TRACKS // 2:
        raise CalibrationError(f"only {len(lateral)} trajectories lie on the road below the horizon")
    lo, hi = np.percentile(lateral, [2, 98])
    peaks = _density_peaks(lateral, lo, hi, (hi - lo) / 25)
    if len(peaks) < 2:
        raise CalibrationError(
            "the trajectories show fewer than two lanes, so no lane width can fix the scale: "
            "give a known distance"
        )
    gaps = np.diff(peaks)
    lanes = np.maximum(np.round(gaps / np.median(gaps)), 1)
    return float(np.sum(gaps) / np.sum(lanes)), len(peaks)


def _density_peaks(values: np.ndarray, lo: float, hi: float, bandwidth: float) -> np.ndarray:
    """The peaks of the smoothed density of `values` that stand out: above LANE_PEAK_SHARE of
    the highest, and parted from their neighbour by a valley below LANE_VALLEY_SHARE of the
    lower of the two (else the two are one lane, spread out)."""
    grid = np.linspace(lo - 3 * bandwidth, hi + 3 * bandwidth, 600)
    density = np.exp(-0.5 * ((grid[:, None] - values[None, :]) / bandwidth) ** 2).sum(axis=1)
    interior = (density[1:-1] > density[:-2]) & (density[1:-1] >= density[2:])
    index = np.flatnonzero(interior) + 1
    index = index[density[index] > LANE_PEAK_SHARE * density.max()]
    kept: list[int] = []
    for i in index:
        if kept and density[kept[-1] : i + 1].min() > LANE_VALLEY_SHARE * min(density[kept[-1]], density[i]):
            if density[i] > density[kept[-1]]:
                kept[-1] = i
            continue
        kept.append(i)
    return grid[kept]


def calibrate_from_traffic(
    trajectories: Sequence[Trajectory],
    width_px: int,
    height_px: int,
    frame: np.ndarray | None = None,
    known_distances: Sequence[Distance] = (),
    lane_width_m: float = LANE_WIDTH_M,
    principal_point_px: tuple[float, float] | None = None,
    level: bool = False,
    fleet_width_m: float = CAR_WIDTH_M,
    fit_lens: bool = True,
) -> tuple[Camera, dict]:
    """The camera the traffic gives, and a report of the evidence and its uncertainty.

    With `fit_lens`, the lens's radial distortion is fitted first to the bend of the long
    trajectories (`lens_from_trajectories`), where they show one beyond its uncertainty; every
    image point (trajectories, boxes, the frame's segments, the known distances' ends) is then
    undistorted before the steps below, and the camera carries the distortion.

    The scale comes from the known distances if any are given; else from the spacing of the
    lanes (`lane_width_m`), a design standard; else, where the lanes do not show (one lane, a
    junction), from the widths of the vehicles driving along the road, where the trajectories
    carry their boxes (`vehicle_size.py`, against `fleet_width_m`). The report says which, and
    gives each figure that could be had, so that the two can be compared.

    `level` takes the horizon as level (the camera has no roll) and, when neither a second
    direction of motion nor vertical edges fix the focal length, assumes one: with the horizon
    fixed, road lengths along the direction of travel do not depend on the focal length (so
    speeds do not), but lengths across it do, so the scale must then come from a known
    distance. Known distances both along and across the road fix the focal length as well: it
    is then fitted to them by least squares with the height (`known_distances.py`), as the hand
    calibration does."""
    diagonal = float(np.hypot(width_px, height_px))
    p = np.array(principal_point_px or ((width_px - 1) / 2, (height_px - 1) / 2), np.float64)
    lens: RadialDistortion | None = None
    lens_report: dict = {"fitted": "no: not asked"}
    if fit_lens:
        lens, lens_report = lens_from_trajectories(
            [t.points_px for t in trajectories], width_px, height_px, p
        )
    lines = frame_segments(frame) if frame is not None else np.zeros((0, 4))
    if lens is not None:
        trajectories = [_undistorted(t, lens) for t in trajectories]
        known_distances = [_undistorted_distance(d, lens) for d in known_distances]
        lines = lens.undistort(lines.reshape(-1, 2)).reshape(-1, 4)
    used = _straight_trajectories(trajectories, diagonal)
    segs = np.array([s for _, s in used])
    road, motion_u, refined = _road_vanishing_point(segs, lines, p, diagonal)
    u = road.point.pixel
    report: dict = {
        "trajectories": len(trajectories),
        "usable_trajectories": len(segs),
        "principal_point_px": p.tolist(),
        "principal_point_from": "given" if principal_point_px else "the image centre (assumed)",
        "road_vanishing_point_px": u.tolist(),
        "road_vanishing_point_from": "motion, refined by the frame's road lines" if refined else "motion",
        "motion_vanishing_point_px": motion_u.tolist(),
        "road_vanishing_point_inliers": road.count,
        "road_vanishing_point_spread_px": round(road.spread_px, 2),
        "lens": lens_report,
    }
    evidence: dict = {}
    v, focal_known = _across_vanishing_point(
        segs,
        lines,
        frame is not None,
        road,
        p,
        (width_px, height_px),
        level,
        len(known_distances),
        report,
        evidence,
    )
    unit = camera_from_vanishing_points(u, v, width_px, height_px, p, camera_height_m=1.0)
    report["focal_px"] = float(unit.K[0, 0])
    if "segments" in evidence:  # the motion's segments for u, even where road lines refined it
        spread = focal_rel_spread(segs[road.inliers], evidence["segments"], p, report["focal_px"])
        report["focal_rel_spread"] = round(spread, 4) if np.isfinite(spread) else None
    if known_distances:
        camera = _scaled_by_distances(
            unit, u, v, p, known_distances, bool(evidence.get("fit_horizon")), report
        )
    elif not focal_known:
        raise CalibrationError(
            "the focal length is assumed, so lane widths cannot give the scale: give a known distance along the road"
        )
    else:
        along = [t.boxes_px for (t, _), inlier in zip(used, road.inliers, strict=True) if inlier]
        camera = _scaled_by_traffic(
            unit, segs[road.inliers], [b for b in along if b is not None], lane_width_m, fleet_width_m, report
        )
    report["camera_height_m"] = float(camera.centre_m[2])
    if lens is not None:
        k1 = lens.k1_for_focal(float(camera.K[0, 0]))
        camera = Camera(camera.K, camera.R, camera.t, np.array([k1, 0, 0, 0, 0.0]), width_px, height_px)
        lens_report["k1"] = round(k1, 5)
    return camera, report


def _scaled_by_distances(
    unit: Camera,
    u: np.ndarray,
    v: np.ndarray,
    p: np.ndarray,
    known_distances: Sequence[Distance],
    fit_horizon: bool,
    report: dict,
) -> Camera:
    """The unit-height camera scaled to the known distances (its height by least squares); where
    they run both along and across the road, its focal length (and with `fit_horizon` the
    horizon's angle) fitted to them first. Each distance's residual goes into the report."""
    if _along_and_across(unit, known_distances):
        width_px, height_px = unit.image_size("fitting the focal length to known distances")
        unit, spread = _focal_from_distances(u, v - u, p, width_px, height_px, known_distances, fit_horizon)
        report["focal_px"] = float(unit.K[0, 0])
        report["focal_rel_spread"] = round(spread, 4)
        report["focal_from"] = f"the {len(known_distances)} known distances, along and across the road"
    elif fit_horizon:
        raise CalibrationError(
            "the focal length is unknown: the known distances all run one way on the road, so they "
            "fix neither it nor the horizon (give some along the road and some across it)"
        )
    camera = fit_height(unit, known_distances)
    report["scale_from"] = f"{len(known_distances)} known distance(s)"
    report["distances"] = residuals(camera, known_distances)
    return camera


def _undistorted(trajectory: Trajectory, lens: RadialDistortion) -> Trajectory:
    """The trajectory with its points and its boxes' corners where a lens without distortion
    puts them."""
    boxes = trajectory.boxes_px
    if boxes is not None:
        boxes = lens.undistort(np.asarray(boxes, np.float64).reshape(-1, 2)).reshape(-1, 4)
    return Trajectory(trajectory.track_id, trajectory.frames, lens.undistort(trajectory.points_px), boxes)


def _undistorted_distance(distance: Distance, lens: RadialDistortion) -> Distance:
    a, b = lens.undistort(np.array([distance.a_px, distance.b_px], np.float64))
    return Distance(
        distance.name, (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), distance.distance_m
    )


def _along_and_across(unit: Camera, distances: Sequence[Distance]) -> bool:
    """Whether the distances run both ways on the road (one within 45 degrees of the road's
    direction, one farther from it), as `unit` places them: lengths along the road and across it
    scale differently with the focal length, so such a pair fixes it; lengths one way do not."""
    points = np.array([q for d in distances for q in (d.a_px, d.b_px)], np.float64)
    ground, codes = unit.back_project(points)
    if codes.any():
        return False
    delta = ground[1::2, :2] - ground[0::2, :2]
    along = np.abs(delta[:, 0]) >= np.abs(delta[:, 1])
    return bool(along.any() and (~along).any())


def _focal_from_distances(
    u: np.ndarray,
    horizon: np.ndarray,
    p: np.ndarray,
    width_px: int,
    height_px: int,
    distances: Sequence[Distance],
    fit_horizon: bool = False,
) -> tuple[Camera, float]:
    """The camera, at height 1, whose horizon runs through u along `horizon` (or, with
    `fit_horizon`, at the angle that fits best: a start at each degree within 15 of level) and
    whose focal length best fits the known distances (`fit_focal_on_horizon`), with the focal
    length's relative standard error for distances DISTANCE_ERROR off; refused where that passes
    MAX_DISTANCE_FOCAL_SPREAD or the fit leaves the plausible focal lengths (distances too close
    together, or a long lens whose few distances cannot tell its roll from its focal length)."""
    lo, hi = (k * width_px for k in FOCAL_RANGE_IMAGE_WIDTHS)
    camera, std = fit_focal_on_horizon(
        u, horizon, p, (width_px, height_px), distances, (lo, hi), fit_horizon, 15.0 if fit_horizon else 0.0
    )
    focal, spread = float(camera.K[0, 0]), float(std[0])  # of log f: relative
    if not lo <= focal <= hi or not spread <= MAX_DISTANCE_FOCAL_SPREAD:
        uncertain = f"{100 * spread:.0f} %" if spread < 10 else "over 1000 %"
        raise CalibrationError(
            f"the known distances do not fix the focal length (their best fit, {focal:.0f} px, is uncertain "
            f"by {uncertain} where distances are {100 * DISTANCE_ERROR:g} % off): give distances "
            "farther apart, along the road and across it"
        )
    return at_height(camera, 1.0), spread


def _straight_trajectories(
    trajectories: Sequence[Trajectory], diagonal_px: float
) -> list[tuple[Trajectory, np.ndarray]]:
    """Each trajectory straight and long enough, with its motion segment; refused below MIN_TRACKS."""
    used = [(t, s) for t in trajectories if (s := motion_segment(t, diagonal_px)) is not None]
    if len(used) < MIN_TRACKS:
        raise CalibrationError(
            f"only {len(used)} of {len(trajectories)} trajectories are straight and long enough "
            f"(at least {MIN_TRACKS} needed): use a longer stretch of traffic"
        )
    return used


def _road_vanishing_point(
    segs: np.ndarray, lines: np.ndarray, p: np.ndarray, diagonal_px: float
) -> tuple[RobustVanishingPoint, np.ndarray, bool]:
    """Step 1: where the trajectories meet (refused when at infinity or too loose), refined by the
    frame's road lines where they place it better; also the motion's own point, and whether the
    lines refined it."""
    road = robust_vanishing_point(segs, MOTION_INLIER_DEG, min_inliers=MIN_TRACKS // 2)
    if not road.point.finite:
        raise CalibrationError(
            "the trajectories are parallel in the image: the road's vanishing point is at infinity"
        )
    motion_u = road.point.pixel
    if road.spread_px > MAX_SPREAD * np.linalg.norm(motion_u - p):
        raise CalibrationError(
            f"the trajectories meet too loosely to place the road's vanishing point (spread "
            f"{road.spread_px:.0f} px at {np.linalg.norm(motion_u - p):.0f} px from the centre): "
            "traffic in one lane only?"
        )
    refined = refined_by_road_lines(lines, road, diagonal_px) if len(lines) else None
    if refined is None:
        return road, motion_u, False
    return RobustVanishingPoint(refined.point, road.inliers, refined.spread_px), motion_u, True


def _across_vanishing_point(
    segs: np.ndarray,
    lines: np.ndarray,
    have_frame: bool,
    road: RobustVanishingPoint,
    p: np.ndarray,
    size_px: tuple[int, int],
    level: bool,
    known_count: int,
    report: dict,
    evidence: dict,
) -> tuple[np.ndarray, bool]:
    """Step 2: the vanishing point across the road, which fixes the focal length and the horizon:
    from a second direction of motion, else the frame's vertical edges, else (`level`) on a level
    horizon at an assumed focal length, else (`HORIZON_FIT_DISTANCES` known distances or more)
    a start on a level horizon that the distances then correct (`evidence["fit_horizon"]`); and
    whether the focal length is measured, not assumed. Refused, with every reason, when nothing
    gives it. `evidence["segments"]` gets the segments that fixed the focal length with the
    road's point."""
    u = road.point.pixel
    reasons: list[str] = []
    width_px, diagonal_px = size_px[0], float(np.hypot(*size_px))
    v = _second_direction(segs[~road.inliers], lines, u, p, diagonal_px, report, reasons, evidence)
    if v is None:
        v = _from_vertical_edges(lines, have_frame, road, u, p, size_px, report, reasons, evidence)
    focal_known = v is not None
    if level:
        focal = float(np.sqrt(-(u - p) @ (v - p))) if v is not None else ASSUMED_FOCAL_IMAGE_WIDTHS * width_px
        v = across_on_horizon(u, np.array([1.0, 0.0]), p, focal)
        report["horizon"] = "level (given)"
        if not focal_known:
            report["focal_from"] = f"assumed ({ASSUMED_FOCAL_IMAGE_WIDTHS:g} image width)"
    if v is None and known_count >= HORIZON_FIT_DISTANCES:
        v = across_on_horizon(u, np.array([1.0, 0.0]), p, ASSUMED_FOCAL_IMAGE_WIDTHS * width_px)
        evidence["fit_horizon"] = True
        report["horizon"] = "fitted to the known distances"
    if v is None:
        raise CalibrationError(
            f"the focal length is unknown: {'; '.join(reasons)} (or allow a level horizon, or give "
            f"{HORIZON_FIT_DISTANCES} known distances along and across the road)"
        )
    return v, focal_known


def _scaled_by_traffic(
    unit: Camera,
    along: np.ndarray,
    boxes: list[np.ndarray],
    lane_width_m: float,
    fleet_width_m: float,
    report: dict,
) -> Camera:
    """The unit camera scaled by the lanes' spacing, else by the vehicles' widths where their
    boxes give enough; each figure that could be had goes into the report."""
    width_px, height_px = unit.image_size("scaling by the traffic")
    heights: dict[str, float] = {}
    try:
        spacing, lanes = lane_spacing(unit, along)
        heights["lanes"] = lane_width_m / spacing
        report["lanes"] = {"lanes": lanes, "lane_width_m": lane_width_m}
    except CalibrationError as exc:
        report["lanes"] = {"refused": str(exc)}
    if boxes:
        try:
            heights["vehicles"], report["vehicles"] = scale_from_vehicles(
                unit, boxes, 0.0, width_px, height_px, fleet_width_m
            )
        except CalibrationError as exc:
            report["vehicles"] = {"refused": str(exc)}
    else:
        report["vehicles"] = {"refused": "the tracks carry no boxes"}
    for name, height in heights.items():
        report[name]["camera_height_m"] = round(height, 3)
    if len(heights) == 2 and max(heights.values()) > SCALE_AGREEMENT * min(heights.values()):
        raise CalibrationError(
            f"the scale is inconsistent: lanes {lane_width_m:g} m wide put the camera "
            f"{heights['lanes']:.2f} m above the road, vehicles {fleet_width_m:g} m wide "
            f"{heights['vehicles']:.2f} m; the vanishing points are wrong or the lanes are not "
            f"{lane_width_m:g} m: give a known distance"
        )
    if "lanes" in heights:
        report["scale_from"] = f"{report['lanes']['lanes']} lanes taken as {lane_width_m} m wide"
        return at_height(unit, heights["lanes"])
    if "vehicles" in heights:
        report["scale_from"] = (
            f"{report['vehicles']['vehicles']} vehicles' widths, the fleet's {fleet_width_m} m"
        )
        return at_height(unit, heights["vehicles"])
    raise CalibrationError(
        f"nothing gives the scale: {report['lanes']['refused']}; {report['vehicles']['refused']}"
    )


def _second_direction(
    rest: np.ndarray,
    lines: np.ndarray,
    u: np.ndarray,
    p: np.ndarray,
    diagonal_px: float,
    report: dict,
    reasons: list[str],
    evidence: dict,
) -> np.ndarray | None:
    """The vanishing point of a second direction of motion at right angles to the road, if the
    trajectories that miss u hold one; refined, as the road's is, by the frame's lines that run
    to it (the crossing road's paint and kerbs), where they place it at right angles too. The
    crossing road often runs nearly along an image line, which places its point poorly along
    it from trajectories alone: its focal length came out 1.3 % off at the median in light
    synthetic traffic at 0.5 px, and 0.09 % with the empty road's frame."""
    reasons.append(f"{len(rest)} trajectories move in other directions")
    if len(rest) < SECOND_DIRECTION_MIN:
        return None
    try:
        second = robust_vanishing_point(rest, MOTION_INLIER_DEG, min_inliers=SECOND_DIRECTION_MIN, seed=1)
    except CalibrationError:
        return None
    if not second.point.finite:
        return None
    v = second.point.pixel
    if not _at_right_angles(u, v, p):
        reasons.append("they meet at no point at right angles to the road")
        return None
    reasons.clear()
    report["focal_from"] = f"a second direction of motion ({second.count} trajectories)"
    report["second_vanishing_point_px"] = v.tolist()
    evidence["segments"] = rest[second.inliers]  # the motion's, for the focal length's spread
    refined = refined_by_road_lines(lines, second, diagonal_px) if len(lines) else None
    if refined is not None and _at_right_angles(u, refined.point.pixel, p):
        report["focal_from"] += ", refined by the frame's lines across the road"
        report["motion_second_vanishing_point_px"] = v.tolist()
        v = refined.point.pixel
        report["second_vanishing_point_px"] = v.tolist()
    return v


def _at_right_angles(u: np.ndarray, v: np.ndarray, p: np.ndarray) -> bool:
    """Whether two vanishing points can be of directions at right angles on the road seen
    from a camera with principal point p: (u - p).(v - p) = -f^2 < 0, their rays at least
    SECOND_DIRECTION_MIN_DEG apart."""
    a, b = u - p, v - p
    angle = np.degrees(np.arccos(np.clip(abs(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b)), 0, 1)))
    return bool(a @ b < 0 and angle >= SECOND_DIRECTION_MIN_DEG)


def _from_vertical_edges(
    lines: np.ndarray,
    have_frame: bool,
    road: RobustVanishingPoint,
    u: np.ndarray,
    p: np.ndarray,
    size_px: tuple[int, int],
    report: dict,
    reasons: list[str],
    evidence: dict,
) -> np.ndarray | None:
    if not have_frame:
        reasons.append("no frame was given for vertical edges")
        return None
    width_px = size_px[0]
    # the image's diagonal: lengths are fractions of it (a principal point off the centre, a
    # cropped view's, says nothing of the image's size)
    segs = vertical_segments(lines, road, float(np.hypot(*size_px)))
    lo, hi = (k * width_px for k in FOCAL_RANGE_IMAGE_WIDTHS)

    def plausible(z: np.ndarray) -> bool:
        if abs(z[2]) < 1e-12:
            return False
        focal_sq = -float((u - p) @ (z[:2] / z[2] - p))
        return lo * lo <= focal_sq <= hi * hi

    try:
        vertical = robust_vanishing_point(segs, 1.0, VERTICAL_MIN_SEGMENTS, seed=2, accept=plausible)
    except CalibrationError:
        reasons.append(
            f"the frame's {len(segs)} near-vertical edges meet at no point that gives a focal length "
            f"of {lo:.0f}-{hi:.0f} px"
        )
        return None
    z = vertical.point.pixel
    if vertical.spread_px > MAX_SPREAD * np.linalg.norm(z - p):
        reasons.append(
            f"the frame's vertical edges ({vertical.count}) place their vanishing point too loosely "
            f"(spread {vertical.spread_px:.0f} px at {np.linalg.norm(z - p):.0f} px)"
        )
        return None
    focal = float(np.sqrt(-float((u - p) @ (z - p))))
    down = (z - p) / np.linalg.norm(z - p)
    reasons.clear()
    report["focal_from"] = f"the frame's vertical edges ({vertical.count} segments)"
    report["vertical_vanishing_point_px"] = z.tolist()
    report["vertical_vanishing_point_spread_px"] = round(vertical.spread_px, 2)
    evidence["segments"] = segs[vertical.inliers]
    return across_on_horizon(u, np.array([-down[1], down[0]]), p, focal)
