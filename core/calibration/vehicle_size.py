"""The scale of a calibration from the size of the vehicles it sees.

A camera solved from vanishing points is known up to its height above the road. A vehicle
driving along the road is taken as a box of the fleet's proportions (length and height in
widths), heading along the road; the unit-height camera gives the one such box whose image
bounds best match the vehicle's image box (least squares on the four sides), and so the
vehicle's width in camera heights. The fleet's width in metres then fixes the height.

An image box is only the bounds of the vehicle's silhouette, so the three vanishing points'
tangents to it (`box3d.fit_box`, made for outlines) fit a box 1.65 times too wide (measured on
exact synthetic boxes): the box's corners lie outside the silhouette. Proportions take the place of the missing outline. The
width is what is kept: vehicles vary less in width than in length (a city car 3.6 m long, an
estate 4.8 m, a van 5.5 m, all 1.7-2.0 m wide), and a wrong length moves the fitted width only
where the vehicle is seen from the side.

Fleet statistics: the new passenger cars sold in the EU have had an average body width of about
1.80 m (mirrors folded), length 4.4 m and height 1.5 m since the late 2010s (ICCT, *European
Vehicle Market Statistics* pocketbook, 2021/22 and later editions); in the United States, where
large SUVs and pick-ups make up most sales, the median width is nearer 1.90 m. `CAR_WIDTH_M` is
the European figure; a user elsewhere sets `fleet_width_m`. The median over vehicles is taken,
so that the trucks and buses among them (2.5 m) move it little; the spread of the fleet's
widths, about +-0.1 m, bounds the scale's accuracy at about 5 %.

A detector's box holds the mirrors and often the shadow, so it is wider than the body and the
camera comes out too high by as much; the spread of the per-vehicle widths is reported with the
scale, and calibration from traffic prefers the lanes' spacing where the lanes show.
"""

from collections.abc import Sequence

import numpy as np
from scipy.optimize import least_squares

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.box3d import Box3D
from traffic3d.core.geometry.camera import Camera, Invalid

CAR_WIDTH_M = 1.80  # the EU's new passenger cars, mirrors folded (see above)
LENGTH_WIDTHS = 4.4 / 1.8  # their length, in widths
HEIGHT_WIDTHS = 1.5 / 1.8  # their height, in widths
MIN_VEHICLES = 10  # vehicles whose boxes gave a width
SAMPLES_PER_VEHICLE = 8  # boxes fitted along each vehicle's track
BORDER_PX = 2.0  # a box this close to the image border is cut by it


def vehicle_widths(
    unit: Camera, boxes: Sequence[np.ndarray], heading_rad: float, width_px: int, height_px: int
) -> np.ndarray:
    """The median fitted width (in the camera's units) of each vehicle that gave one, from its
    boxes (N, 4) spread along its track; boxes cut by the image border are left out."""
    out = []
    for track_boxes in boxes:
        b = np.asarray(track_boxes, np.float64).reshape(-1, 4)
        whole = (
            (b[:, 0] > BORDER_PX)
            & (b[:, 1] > BORDER_PX)
            & (b[:, 2] < width_px - BORDER_PX)
            & (b[:, 3] < height_px - BORDER_PX)
        )
        b = b[whole]
        if not len(b):
            continue
        picks = np.unique(np.linspace(0, len(b) - 1, SAMPLES_PER_VEHICLE).round().astype(int))
        widths = [w for box in b[picks] if (w := proportioned_width(unit, box, heading_rad)) is not None]
        if widths:
            out.append(float(np.median(widths)))
    return np.array(out)


def _bounds(camera: Camera, centre: np.ndarray, heading_rad: float, width: float) -> np.ndarray | None:
    box = Box3D(centre, heading_rad, LENGTH_WIDTHS * width, width, HEIGHT_WIDTHS * width)
    pixels, ok = camera.project(box.corners())
    if not np.all(ok):
        return None
    return np.concatenate([pixels.min(axis=0), pixels.max(axis=0)])


def proportioned_width(camera: Camera, box_px: np.ndarray, heading_rad: float) -> float | None:
    """The width (camera units) of the fleet-proportioned box heading along `heading_rad` whose
    image bounds best match `box_px` (x1, y1, x2, y2); None where no such box is in front of the
    camera."""
    x1, _, x2, y2 = box_px
    foot, codes = camera.back_project(np.array([[x1, y2], [(x1 + x2) / 2, y2], [x2, y2]]))
    if np.any(codes != Invalid.OK):
        return None
    start = np.array([*foot[1, :2], max(float(np.linalg.norm(foot[2, :2] - foot[0, :2])) / 2, 1e-3)])
    scale = np.full(3, float(start[2]))

    def residuals(x: np.ndarray) -> np.ndarray:
        bounds = _bounds(camera, x[:2], heading_rad, abs(x[2]))
        return (bounds - box_px) if bounds is not None else np.full(4, 1e6)

    fit = least_squares(residuals, start, x_scale=scale, method="lm")
    if not fit.success or np.any(np.abs(fit.fun) >= 1e5):
        return None
    return abs(float(fit.x[2]))


def scale_from_vehicles(
    unit: Camera,
    boxes: Sequence[np.ndarray],
    heading_rad: float,
    width_px: int,
    height_px: int,
    fleet_width_m: float = CAR_WIDTH_M,
) -> tuple[float, dict]:
    """Metres per unit of `unit` (a camera of height 1) from the vehicles' widths, and a report:
    how many vehicles, their median width in units and the relative spread (interquartile range
    over the median). CalibrationError when too few vehicles give a width."""
    widths = vehicle_widths(unit, boxes, heading_rad, width_px, height_px)
    if len(widths) < MIN_VEHICLES:
        raise CalibrationError(
            f"only {len(widths)} vehicles' boxes give a width (at least {MIN_VEHICLES} needed) "
            "to take the scale from vehicle sizes"
        )
    median = float(np.median(widths))
    q1, q3 = np.percentile(widths, [25, 75])
    report = {
        "vehicles": len(widths),
        "fleet_width_m": fleet_width_m,
        "median_width_units": round(median, 4),
        "width_spread": round(float((q3 - q1) / median), 3),
    }
    return fleet_width_m / median, report
