"""The lines along the road that the traffic draws, as a lines file's `along` segments: what
`traffic3d calibrate LINES.yaml --label --auto RUN_DIR|VIDEO` labels before the user does.

The straight trajectories (`from_traffic.motion_segment`) meet at the road's vanishing point
(`robust_vanishing.py`, as step 1 of the automatic calibration). Where a frame is given, the
candidates are its painted lines, kerbs and barriers that meet there too (the refinement of
step 1: straight lines on the road locate the point better than trajectories, whose tracked
point slides over each vehicle); else the trajectories themselves. The longest are taken
first, each only if its middle lies off the lines of those already taken (another lane line,
not the other edge or the next dash of one), so that a few segments span the road instead of
a single busy lane. The user then adds what traffic cannot give: a distance or two, a level
horizon, or lines across the road.
"""

import math
from collections.abc import Sequence

import numpy as np

from traffic3d.core.calibration.from_traffic import (
    MOTION_INLIER_DEG,
    Trajectory,
    frame_segments,
    motion_segment,
    refined_by_road_lines,
    road_line_candidates,
)
from traffic3d.core.calibration.robust_vanishing import robust_vanishing_point
from traffic3d.core.errors import CalibrationError

ALONG_COUNT = 8  # segments labelled from the traffic
MIN_APART = 0.02  # of the image diagonal: how far a segment's middle lies off every line taken


def along_from_traffic(
    trajectories: Sequence[Trajectory],
    width_px: int,
    height_px: int,
    frame: np.ndarray | None = None,
    count: int = ALONG_COUNT,
) -> list[list[float]]:
    """Up to `count` segments (x1, y1, x2, y2) along the road: the frame's road lines where it
    has enough, else the trajectories; a CalibrationError in one line when the trajectories
    meet at no vanishing point."""
    diagonal = math.hypot(width_px, height_px)
    found = [s for t in trajectories if (s := motion_segment(t, diagonal)) is not None]
    if len(found) < 2:
        raise CalibrationError(
            f"only {len(found)} of {len(trajectories)} trajectories are straight and long enough to "
            "draw the road's lines"
        )
    segs = np.array(found)
    road = robust_vanishing_point(segs, MOTION_INLIER_DEG, min_inliers=2)
    if (
        frame is not None
        and (painted := refined_by_road_lines(lines := frame_segments(frame), road, diagonal)) is not None
    ):
        segs, road = road_line_candidates(lines, road, diagonal), painted
    inliers = segs[road.inliers]
    middles = (inliers[:, :2] + inliers[:, 2:]) / 2
    lines = np.cross(
        np.column_stack([inliers[:, :2], np.ones(len(inliers))]),
        np.column_stack([inliers[:, 2:], np.ones(len(inliers))]),
    )
    lines /= np.linalg.norm(lines[:, :2], axis=1, keepdims=True)
    apart = MIN_APART * diagonal
    lengths = np.linalg.norm(inliers[:, 2:] - inliers[:, :2], axis=1)
    taken: list[int] = []
    for k in np.argsort(-lengths).tolist():
        # the middle of this one lies off the line of every one taken: another lane line
        if all(abs(lines[j] @ np.array([*middles[k], 1.0])) >= apart for j in taken):
            taken.append(k)
        if len(taken) == count:
            break
    return [[round(float(v), 1) for v in inliers[k]] for k in taken]
