"""How a frame's view differs from a reference view: the similarity transform (zoom, rotation,
shift) that carries the reference's background features onto the frame's, fitted by RANSAC to
their ORB matches (Rublee et al. 2011), so that moving vehicles, whose features move on their
own, are outliers of the background's one motion. The view guard (`view_guard.py`) decides
from these figures whether the camera has moved."""

import math
from dataclasses import dataclass

import cv2
import numpy as np

ORB_FEATURES = 500  # a check of a 720p frame in about 4 ms; the background needs far fewer
FAST_THRESHOLD = 10  # corner contrast (OpenCV's default 20 finds 24 corners on a wet car park at 320 px)
RANSAC_PX = 2.0  # a match agrees with the background's motion within this, at the check's width


@dataclass(frozen=True)
class ViewCheck:
    """The view against the reference: zoom (1 = none), rotation (counter-clockwise as seen),
    shift of the image centre in full-size pixels, and the background matches that agree."""

    zoom: float
    rotation_deg: float
    shift_px: float
    matches: int


class ViewFeatures:
    """One grey image's ORB keypoints and descriptors, at the check's width."""

    def __init__(self, image: np.ndarray, width_px: int):
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        self.scale = width_px / grey.shape[1]  # check pixels per full-size pixel
        small = cv2.resize(grey, None, fx=self.scale, fy=self.scale, interpolation=cv2.INTER_AREA)
        self.centre = np.array([small.shape[1], small.shape[0]], np.float64) / 2
        keypoints, self.descriptors = cv2.ORB.create(
            ORB_FEATURES, fastThreshold=FAST_THRESHOLD
        ).detectAndCompute(small, None)
        self.points = np.array([k.pt for k in keypoints], np.float32).reshape(-1, 2)


def compare_views(reference: ViewFeatures, current: ViewFeatures) -> ViewCheck | None:
    """The similarity that carries the reference's background onto the current frame's, or None
    when too few features match to tell (fewer than four)."""
    if reference.descriptors is None or current.descriptors is None:
        return None
    matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(
        reference.descriptors, current.descriptors
    )
    if len(matches) < 4:
        return None
    a = reference.points[[m.queryIdx for m in matches]]
    b = current.points[[m.trainIdx for m in matches]]
    M, inliers = cv2.estimateAffinePartial2D(a, b, method=cv2.RANSAC, ransacReprojThreshold=RANSAC_PX)
    if M is None:
        return None
    zoom = math.hypot(M[0, 0], M[1, 0])
    rotation = math.degrees(math.atan2(-M[1, 0], M[0, 0]))  # counter-clockwise as seen (y runs down)
    centre = reference.centre
    moved_centre = M[:, :2] @ centre + M[:, 2]
    shift = float(np.linalg.norm(moved_centre - centre)) / reference.scale
    return ViewCheck(zoom, rotation, shift, int(inliers.sum()))


def measure_view(reference: ViewFeatures, image: np.ndarray, width_px: int) -> ViewCheck | None:
    """`compare_views` of the reference and an image."""
    return compare_views(reference, ViewFeatures(image, width_px))
