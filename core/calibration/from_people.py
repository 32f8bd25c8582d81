"""A camera from the people walking in its view: focal length, tilt, roll and height, from how
their image heights change across the frame (the idea of Lv, Zhao and Nevatia, "Camera
calibration from video of a walking human", PAMI 2006, and of Krahnstoever and Mendonça,
"Bayesian autocalibration for surveillance", ICCV 2005; this is a least-squares form of it).

Every person standing on the road is a vertical of about the same height, `STATURE_M`. Through a
camera of focal length f, tilt, roll and height h above the road (its principal point at the image
centre, or given), a box's feet (the bottom of its axis, `core/geometry/stature.py`), cast onto
the road and raised by that height, land on the box's top when the camera is right. The camera
fitted is the one that makes every box's person nearest that height: least squares on the
statures' relative errors, robust (soft L1 at `SPREAD`, one person's spread about the mean), so
that children, people sitting and people half hidden behind cars weigh little; started from a few
focal lengths and tilts, the best fit kept. The fit sees the height in the people's size, the tilt
and the focal length in how they shrink up the frame, and the roll in how they change from left
to right. The camera's direction on the road is arbitrary (it looks along +x from above the
origin): events do not depend on it.

The lens must be known. A barrel lens shrinks people towards the frame's corners, which a shorter
focal length mimics: on MEVA's cameras, fitting k1 with the rest put the focal length 27-74 % off.
Give it from three straight edges clicked on the labelling page (`edge` tool) or from a camera
file. Boxes are upright rectangles, so they do not show which way a person leans, which would
give the vertical vanishing point directly.

Refused, with the reason, when fewer than `MIN_PEOPLE` people or `MIN_BOXES` standing boxes
are given, when the focal length is known worse than `MAX_FOCAL_SPREAD` (its standard error
from the fit's Jacobian), or when the fit ends at a bound of what a camera may be. A camera
that looks level is refused as such: a person d metres away is f H / d pixels tall with their
feet f h / d below the horizon, so the ratio of the two gives the height h and nothing of f.
"""

from collections.abc import Sequence

import numpy as np
from scipy.optimize import least_squares

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.stature import STATURE_M, standing, statures_m
from traffic3d.core.geometry.synthetic_camera import look_at_camera

MIN_PEOPLE = 10
MIN_BOXES = 200
SPREAD = 0.05  # one adult's stature about the mean: about 4 % (NCD-RisC 2016), and a box's pixel
MAX_FOCAL_SPREAD = 0.15
FOCAL_STARTS = (0.6, 1.0, 1.6)  # image widths
TILT_STARTS_RAD = (0.2, 0.45, 0.7)
# what a camera may be: focal 0.2-6 image widths, looking from 0.3 rad (17 degrees) up to 1.5
# rad (86 degrees) down, rolled up to 0.3 rad (17 degrees), 0.5-50 m above the road
LOWER = (0.2, -0.3, -0.3, 0.5)
UPPER = (6.0, 1.5, 0.3, 50.0)
AT_BOUND = 1e-3  # a fitted value this close to a bound (in its scale) is at it
LEVEL_RAD = 0.05  # a camera within 3 degrees of level: its people do not show its focal length
MAX_BOXES = 2000  # boxes the fit takes, evenly through them (more add seconds, not precision)
START_BOXES = 400  # boxes each start is fitted on before the best is refined on them all


def calibrate_from_people(
    people_boxes_px: Sequence[np.ndarray],
    width_px: int,
    height_px: int,
    distortion: np.ndarray | None = None,
    principal_point_px: tuple[float, float] | None = None,
    stature_m: float = STATURE_M,
) -> tuple[Camera, dict]:
    """The camera the people give, from each person's image boxes (N, 4: x1, y1, x2, y2), and a
    report: people and boxes used, the fitted figures, the focal length's standard error over it
    (`focal_rel_spread`) and the spread of the statures the camera gives them."""
    kept = [b[standing(b, width_px, height_px)] for b in map(_boxes, people_boxes_px)]
    kept = [b for b in kept if len(b)]
    boxes = np.vstack(kept) if kept else np.zeros((0, 4))
    if len(kept) < MIN_PEOPLE or len(boxes) < MIN_BOXES:
        raise CalibrationError(
            f"{len(kept)} people in {len(boxes)} standing boxes: calibrating from people needs at "
            f"least {MIN_PEOPLE} people and {MIN_BOXES} boxes of them standing whole in the frame"
        )
    used = boxes[np.unique(np.linspace(0, len(boxes) - 1, MAX_BOXES).round().astype(int))]
    centre = principal_point_px or ((width_px - 1) / 2, (height_px - 1) / 2)
    lens = np.zeros(5) if distortion is None else np.asarray(distortion, np.float64)
    scale = np.array([width_px, 0.1, 0.05, 1.0])
    lower = np.array(LOWER) * [width_px, 1, 1, 1]
    upper = np.array(UPPER) * [width_px, 1, 1, 1]

    def camera(x: np.ndarray) -> Camera:
        focal, tilt, roll, height = x
        moved = look_at_camera(
            np.array([0.0, 0.0, height]), 0.0, tilt, focal, width_px, height_px, lens, roll
        )
        K = moved.K.copy()
        K[:2, 2] = centre
        return Camera(K, moved.R, moved.t, lens, width_px, height_px)

    def fit(start, boxes_fitted: np.ndarray):
        def residuals(x: np.ndarray) -> np.ndarray:
            found = statures_m(camera(x), boxes_fitted)
            # a box whose feet miss the road is as wrong as a stature can be here
            return np.concatenate([found / stature_m - 1, np.full(len(boxes_fitted) - len(found), 1.0)])

        return least_squares(
            residuals, start, loss="soft_l1", f_scale=SPREAD, x_scale=scale, bounds=(lower, upper)
        )

    # every start on a sample of the boxes, then the best of them on all the boxes used
    sample = used[np.unique(np.linspace(0, len(used) - 1, START_BOXES).round().astype(int))]
    starts = [fit([f * width_px, tilt, 0.0, 5.0], sample) for f in FOCAL_STARTS for tilt in TILT_STARTS_RAD]
    best = fit(min(starts, key=lambda f: f.cost).x, used)
    x = best.x
    at = np.flatnonzero((np.abs(x - lower) < AT_BOUND * scale) | (np.abs(upper - x) < AT_BOUND * scale))
    if abs(x[1]) < LEVEL_RAD:
        raise CalibrationError(
            f"the camera looks level (tilt {np.degrees(x[1]):.1f} degrees), where a person's image "
            "height over their feet's depth below the horizon is the same at any focal length: the "
            "people give its height, not its focal length (give a distance across the road, or lines)"
        )
    if len(at):
        names = ("focal length", "tilt", "roll", "height")
        raise CalibrationError(
            f"the people fit no camera: its {names[at[0]]} ends at the bound of what a camera may "
            f"be ({x[at[0]]:.3g}); they are not adults standing, or the lens is not the one given"
        )
    spread = _focal_rel_spread(best, len(used) / len(kept))
    if not spread <= MAX_FOCAL_SPREAD:
        raise CalibrationError(
            f"the people place the focal length too loosely (standard error {spread:.0%} of it, at "
            f"most {MAX_FOCAL_SPREAD:.0%}): they stand over too little of the frame"
        )
    fitted = camera(x)
    statures = statures_m(fitted, boxes)
    q1, q3 = np.percentile(statures, [25, 75])
    report = {
        "people": len(kept),
        "boxes": len(boxes),
        "stature_m": stature_m,
        "focal_px": round(float(x[0]), 2),
        "tilt_deg": round(float(np.degrees(x[1])), 3),
        "roll_deg": round(float(np.degrees(x[2])), 3),
        "camera_height_m": round(float(x[3]), 3),
        "focal_rel_spread": round(spread, 4),
        "stature_iqr_m": [round(float(q1), 3), round(float(q3), 3)],
        "principal_point_from": "given" if principal_point_px else "the image centre (assumed)",
        "lens_from": "given" if distortion is not None and np.any(lens) else "none: taken as distortion-free",
    }
    return fitted, report


def _boxes(boxes: np.ndarray) -> np.ndarray:
    return np.asarray(boxes, np.float64).reshape(-1, 4)


def _focal_rel_spread(fit, boxes_per_person: float) -> float:
    """The focal length's standard error over it, from the fit's Jacobian: the covariance
    (J'J)^-1 times the residuals' variance (the robust cost's, per degree of freedom), times the
    boxes a person gives: their stature's error is one error, repeated in every box of theirs,
    so the evidence is as many independent errors as people, not as boxes."""
    J = fit.jac
    dof = max(len(fit.fun) - len(fit.x), 1)
    variance = 2 * fit.cost / dof * max(boxes_per_person, 1.0)
    information = J.T @ J
    if np.linalg.cond(information) > 1e12:
        return float("inf")  # a direction the people do not show (a level camera's focal length)
    covariance = np.linalg.inv(information) * variance
    return float(np.sqrt(max(covariance[0, 0], 0.0)) / fit.x[0])
