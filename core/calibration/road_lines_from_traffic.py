"""The lines along the road that the traffic draws, as a lines file's `along` segments: what
`traffic3d calibrate LINES.yaml --label --auto RUN_DIR|VIDEO` labels before the user does.

The straight trajectories (`from_traffic.motion_segment`) meet at the road's vanishing point
(`robust_vanishing.py`, as step 1 of the automatic calibration). Where a frame is given, the
candidates are its painted lines, kerbs and barriers that meet there too (the refinement of
step 1: straight lines on the road locate the point better than trajectories, whose tracked
point slides over each vehicle); else the trajectories themselves. The longest are taken
first, each only if it runs at another angle from that point than those already taken
(another lane, or another side of one), so that a few segments span the road instead of a
single busy lane. The user then adds what traffic cannot give: a distance or two, a level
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
MIN_ANGLE_APART_DEG = 0.5  # at the vanishing point, between two segments taken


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
    if road.point.finite:
        # each segment's angle seen from the vanishing point
        towards = middles - road.point.pixel
        place = np.arctan2(towards[:, 1], towards[:, 0])
        apart, period = math.radians(MIN_ANGLE_APART_DEG), math.pi
    else:
        # parallel in the image: each segment's offset across the common direction
        direction = road.point.point[:2] / np.linalg.norm(road.point.point[:2])
        place = middles @ np.array([-direction[1], direction[0]])
        apart, period = math.radians(MIN_ANGLE_APART_DEG) * diagonal, math.inf
    lengths = np.linalg.norm(inliers[:, 2:] - inliers[:, :2], axis=1)
    taken: list[int] = []
    for k in np.argsort(-lengths).tolist():
        gaps = [place[k] - place[j] for j in taken]
        if all(abs(math.remainder(g, period) if period < math.inf else g) >= apart for g in gaps):
            taken.append(k)
        if len(taken) == count:
            break
    return [[round(float(v), 1) for v in inliers[k]] for k in taken]
