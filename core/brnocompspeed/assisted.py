"""The assisted calibration of a BrnoCompSpeed camera: the lines file a user would label on the
still, taken from what the dataset's authors labelled there.

    along:     the lane dividers, cut between the outer measurement lines, and the surveyed
               segments that run along the road (toVP1)
    across:    the surveyed segments across the road (the measurement lines are left out: they
               are gates across the carriageway, not drawn at right angles to it)
    distances: every surveyed segment, combined by least squares; they also fix the focal
               length (the across vanishing point is thousands of pixels away in these views)
"""

import numpy as np
from pydantic import ValidationError

from traffic3d.core.brnocompspeed.files import GroundTruth
from traffic3d.core.calibration.lines_file import LinesFile
from traffic3d.core.errors import CalibrationError, validation_line


def _cut(line, a, b) -> list[float]:
    """The segment of `line` between its crossings with lines `a` and `b`."""
    p = np.cross(line, a)
    q = np.cross(line, b)
    if abs(p[2]) < 1e-12 or abs(q[2]) < 1e-12:
        raise CalibrationError("a lane divider runs parallel to a measurement line")
    return [float(v) for v in (*p[:2] / p[2], *q[:2] / q[2])]


def lines_from_ground_truth(gt: GroundTruth, size: tuple[int, int], level: bool = False) -> LinesFile:
    """A lines file for our hand calibration from a BrnoCompSpeed video's own labels: its lane dividers cut to
    the measured stretch and its surveyed segments along the road, the surveyed segments across it, and every
    surveyed distance (with `level`, the horizon held level)."""
    first, last = gt.measurementLines[0], gt.measurementLines[-1]
    surveyed = gt.distanceMeasurement
    along = [_cut(line, first, last) for line in gt.laneDivLines]
    along += [[*m.p1[:2], *m.p2[:2]] for m in surveyed if m.toVP1]
    across = [[*m.p1[:2], *m.p2[:2]] for m in surveyed if not m.toVP1]
    distances = [
        {
            "name": f"surveyed {k} ({'along' if m.toVP1 else 'across'})",
            "distance_m": m.distance,
            "points_px": [m.p1[:2], m.p2[:2]],
        }
        for k, m in enumerate(surveyed)
    ]
    data = {
        "image": {"width_px": size[0], "height_px": size[1]},
        "along": along,
        "across": across if len(across) >= 2 else [],
        "level": level,
        "distances": distances,
        "focal_from": "distances",
        "source": {"dataset": "BrnoCompSpeed", "from": "gt_data.json laneDivLines and distanceMeasurement"},
    }
    try:
        return LinesFile.model_validate(data)
    except ValidationError as exc:
        raise CalibrationError(
            f"the ground truth's lines give no lines file: {validation_line(exc)}"
        ) from None
