"""Whether the camera still holds the view it was calibrated in.

A camera's calibration (a camera file, a homography, `camera: auto`) holds for one view. A PTZ
camera that an operator zooms onto an incident, pans to another carriageway or returns to a
preset moves every box in the image at once: projected through the old calibration, every
vehicle at rest seems to drive and every moving one to change speed and heading, which the
event rules would report as starts, stops, turns and near misses. The guard measures the view
against the stream's first frame and stamps each frame with the answer (`FrameMeta.camera_moved`
and the measured zoom, shift and rotation); a projector withholds the ground states of a frame
whose camera has moved (`withheld_states`), and the event rules hold what they knew until the
view is back.

Every `every_s` the frame, shrunk to `width_px` and grey, is matched to the reference by ORB
features (Rublee et al. 2011) and a similarity transform (zoom, rotation, shift) is fitted to
the matches by RANSAC, so that moving vehicles, whose features move on their own, are outliers
of the background's one motion. The view has moved when the zoom is off by more than
`max_zoom`, the image centre has shifted by more than `max_shift` of the image width, or it has
turned by more than `max_rotation_deg`, on `confirm_checks` checks in a row (one frame's blur or
a passing truck filling the view does not move the camera); it is back when all three are within
their tolerances on as many checks. A check that finds fewer than `min_matches` background
matches (night, fog, a lens covered) decides nothing: the state stays, and the frame's figures
are left empty.

Measured on the four real fixed-camera clips in `../shared/data/videos` (every half second
against the first frame): zoom within 0.41 %, rotation within 0.46 degrees, and shift within
0.2 % of the width on three of them and 1.7 % on the fourth (the wet car park, whose mount drifts
13 px in 24 s, as phase correlation of the whole frames confirms: a sway that moves its road
points by centimetres). The default tolerances (2 % of zoom, 5 % of the width, 1 degree) leave
all four unmoved and catch what an operator does to a PTZ camera (zooms of tens of per cent,
pans of many degrees); `tests/test_view_guard.py` checks both on those clips.
Between checks a frame carries the last check's answer, so a move is known one to two checks
after it passes the tolerances (0.7 s after a 20 % zoom begins on the motorway clip; 2 s after a
zoom that ramps to 30 % over 4 s begins on the city street, whose few corners match less under
zoom). A check costs about 4 ms on a 720p frame (0.25 ms a frame at 30 fps, checked twice a
second).
"""

import math
import warnings
from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.errors import Traffic3dWarning
from traffic3d.schemas import FrameMeta, GroundState, Track, TrackState

VIEW_MOVED = "the camera has left the view it was calibrated in"
"""The invalid reason of a ground state withheld because the camera moved."""

MAX_CHANGES = 100  # the moves and returns a run's manifest lists (all are in its frames log)
ORB_FEATURES = 500  # a check of a 720p frame in about 4 ms; the background needs far fewer
FAST_THRESHOLD = 10  # corner contrast (OpenCV's default 20 finds 24 corners on a wet car park at 320 px)
RANSAC_PX = 2.0  # a match agrees with the background's motion within this, at the check's width


class ViewGuardConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    enabled: bool = Field(True, description="check the view against the stream's first frame")
    every_s: float = Field(0.5, gt=0, le=60, description="how often the view is checked")
    width_px: int = Field(320, ge=64, le=4096, description="the width the frame is shrunk to for the check")
    max_zoom: float = Field(0.02, gt=0, lt=1, description="a zoom off by more than this (2 %) is a move")
    max_shift: float = Field(
        0.05, gt=0, lt=1, description="a shift of the image centre, as a share of the width"
    )
    max_rotation_deg: float = Field(1.0, gt=0, lt=90, description="a turn about the optical axis")
    min_matches: int = Field(20, ge=4, description="fewer background matches decide nothing")
    confirm_checks: int = Field(2, ge=1, le=20, description="checks in a row that change the state")


class GuardedSourceConfig(BaseModel):
    """The `view_guard` setting of every source with pixels (a video, images, a camera, a URL)."""

    view_guard: ViewGuardConfig = Field(default_factory=ViewGuardConfig)


@dataclass(frozen=True)
class ViewCheck:
    """The view against the reference: zoom (1 = none), rotation (counter-clockwise as seen),
    shift of the image centre in full-size pixels, and the background matches that agree."""

    zoom: float
    rotation_deg: float
    shift_px: float
    matches: int


class _Features:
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


def measure_view(reference: _Features, image: np.ndarray, width_px: int) -> ViewCheck | None:
    """The similarity that carries the reference's background onto `image`, or None when too
    few features match to tell (fewer than four)."""
    current = _Features(image, width_px)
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


class ViewGuard:
    """The view state of one stream: checks at `every_s`, decided with hysteresis, stamped on
    every frame (`stamp`), with a warning when the camera moves and when it is back."""

    def __init__(self, config: ViewGuardConfig, description: str):
        self.config = config
        self.description = description
        self.reference: _Features | None = None
        self.next_check_s = 0.0
        self.moved = False
        self.streak = 0  # checks in a row that disagree with the state
        self.last: ViewCheck | None = None
        self.changes: list[dict] = []  # the first MAX_CHANGES moves and returns, for the manifest
        self.change_count = 0

    def stamp(self, meta: FrameMeta, image: np.ndarray) -> FrameMeta:
        c = self.config
        if self.reference is None:
            self.reference = _Features(image, c.width_px)
            self.next_check_s = meta.timestamp_s + c.every_s
            self.last = ViewCheck(1.0, 0.0, 0.0, len(self.reference.points))
        elif meta.timestamp_s >= self.next_check_s - 1e-9:
            self.next_check_s = meta.timestamp_s + c.every_s
            self._decide(meta, measure_view(self.reference, image, c.width_px))
        last = self.last
        return meta.model_copy(
            update={
                "camera_moved": self.moved,
                "view_zoom": None if last is None else last.zoom,
                "view_shift_px": None if last is None else last.shift_px,
                "view_rotation_deg": None if last is None else last.rotation_deg,
            }
        )

    def is_off(self, check: ViewCheck, width_px: int) -> bool:
        c = self.config
        return (
            abs(check.zoom - 1.0) > c.max_zoom
            or check.shift_px > c.max_shift * width_px
            or abs(check.rotation_deg) > c.max_rotation_deg
        )

    def _decide(self, meta: FrameMeta, check: ViewCheck | None) -> None:
        if check is None or check.matches < self.config.min_matches:
            self.last = None  # nothing measured: the state stays
            return
        self.last = check
        if self.is_off(check, meta.width_px) == self.moved:
            self.streak = 0
            return
        self.streak += 1
        if self.streak < self.config.confirm_checks:
            return
        self.moved, self.streak = not self.moved, 0
        self.change_count += 1
        if len(self.changes) < MAX_CHANGES:
            self.changes.append(
                {
                    "frame": meta.frame,
                    "camera_moved": self.moved,
                    "zoom": round(check.zoom, 4),
                    "shift_px": round(check.shift_px, 2),
                    "rotation_deg": round(check.rotation_deg, 3),
                }
            )
        figures = (
            f"zoom {check.zoom:.3f}, shift {check.shift_px:.1f} px, rotation {check.rotation_deg:.2f} deg"
        )
        if self.moved:
            message = (
                f"{self.description}: frame {meta.frame} ({meta.timestamp_s:.1f} s): the camera has moved "
                f"from the view it was calibrated in ({figures}); ground positions are withheld until it is back"
            )
        else:
            message = f"{self.description}: frame {meta.frame} ({meta.timestamp_s:.1f} s): the camera is back in its calibrated view ({figures})"
        warnings.warn(message, Traffic3dWarning, stacklevel=2)


def withheld_states(frame: FrameMeta, tracks: list[Track]) -> list[GroundState] | None:
    """The ground states of a frame whose camera has moved: every confirmed track's, invalid
    with the reason VIEW_MOVED (its box is still in the image; only its place on the road is
    unknown). None when the camera holds its view (or no guard ran): project as usual."""
    if not frame.camera_moved:
        return None
    return [
        GroundState(frame=frame.frame, track_id=t.track_id, valid=False, invalid_reason=VIEW_MOVED)
        for t in tracks
        if t.state is TrackState.CONFIRMED
    ]
