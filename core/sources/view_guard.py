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
the matches by RANSAC (`view_match.py`), so that moving vehicles, whose features move on their own, are outliers
of the background's one motion. The view has moved when the zoom is off by more than
`max_zoom`, the image centre has shifted by more than `max_shift` of the image width, or it has
turned by more than `max_rotation_deg`, on `confirm_checks` checks in a row (one frame's blur
does not move the camera); it is back when all three are within their tolerances on as many
checks. A frame that does not match the reference at all is told apart by `ViewGuard` (below):
a change of light, a passing vehicle, a cut to another view.

Measured on the four real fixed-camera clips in `../shared/data/videos` (every half second
against the first frame): zoom within 0.41 %, rotation within 0.46 degrees, and shift within
0.2 % of the width on three of them and 1.7 % on the fourth (the wet car park, whose mount drifts
13 px in 24 s, as phase correlation of the whole frames confirms: a sway that moves its road
points by centimetres). The default tolerances (2 % of zoom, 5 % of the width, 1 degree) leave
all four unmoved and catch what an operator does to a PTZ camera (zooms of tens of per cent,
pans of many degrees). `traffic3d bench view-guard` plays the four clips as they are, at dusk
(the light falling to a tenth) and through six camera changes each (zooms of 10 and 30 % over
2 s, a cut to a preset 20 % closer, a pan of 10 % of the width, a turn of 3 degrees, a cut to
another road): no frame of a still camera reads as moved, all 24 changes are flagged, half of
them within 1.4 s and all within 5.1 s (a cut on the wet car park, whose few corners match
nothing under zoom, waits out `lost_s`), and every return is cleared within 1.5 s. On the demo's junction, scored against its truth, a
20 % zoom held for 6 s raises 2 false starts without the guard (0.367 false alarms a minute,
against 0.122 for the same video unzoomed) and none with it (0.122). A check
costs 3.7-4.6 ms (two comparisons when the reference fails), 0.29-0.37 ms a frame at 25 fps.
"""

import warnings

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.errors import Traffic3dWarning
from traffic3d.core.sources.view_match import ViewCheck, ViewFeatures, compare_views
from traffic3d.schemas import FrameMeta, GroundState, Track, TrackState

VIEW_MOVED = "the camera has left the view it was calibrated in"
"""The invalid reason of a ground state withheld because the camera moved."""

MAX_CHANGES = 100  # the moves and returns a run's manifest lists (all are in its frames log)
STILL_SHARE = 0.25  # between two checks, a view within a quarter of the tolerances has not moved


class ViewGuardConfig(BaseModel):
    """The camera-moved check: how often the view is compared with the stream's first frame, and how far it
    may zoom, shift or turn before the tracks are held."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    enabled: bool = Field(True, description="check the view against the stream's first frame")
    every_s: float = Field(0.5, gt=0, le=60, description="how often the view is checked")
    width_px: int = Field(320, ge=64, le=4096, description="the width the frame is shrunk to for the check")
    max_zoom: float = Field(0.02, gt=0, lt=1, description="a zoom off by more than this (2 %) is a move")
    max_shift: float = Field(
        0.05, gt=0, lt=1, description="a shift of the image centre, as a share of the width"
    )
    max_rotation_deg: float = Field(1.0, gt=0, lt=90, description="a turn about the optical axis")
    min_matches: int = Field(
        20, ge=8, description="background matches that can show a move (half as many can show none)"
    )
    confirm_checks: int = Field(2, ge=1, le=20, description="checks in a row that change the state")
    adopt_after_s: float | None = Field(
        None,
        gt=0,
        description="a new view held still this long becomes the reference (view_epoch + 1), for a "
        "projector with camera: auto to calibrate afresh; null (the default): a moved camera stays moved",
    )
    lost_s: float = Field(
        5.0,
        gt=0,
        le=3600,
        description="no check matching the calibrated view this long: the view has changed",
    )


class GuardedSourceConfig(BaseModel):
    """The `view_guard` setting of every source with pixels (a video, images, a camera, a URL)."""

    view_guard: ViewGuardConfig = Field(default_factory=ViewGuardConfig)


class ViewGuard:
    """The view state of one stream: checks at `every_s`, decided with hysteresis, stamped on
    every frame (`stamp`), with a warning when the camera moves and when it is back.

    Each check compares the frame with the calibrated view, and with the last check's frame.
    Matched to the calibrated view, the figures decide. Not matched to it:
    * if the last check was in the calibrated view and this one is the same view, unmoved (a
      quarter of the tolerances), the light has changed (dusk, fog, a cloud), not the camera:
      the frame becomes the calibrated view's reference, step by step as the light goes;
    * otherwise the view is unknown (a vehicle filling a close view, a cut to another preset, a
      move past where the calibrated view matches, a covered lens); unknown for `lost_s` (a
      vehicle passes in a few seconds), the camera has moved, until a check matches again.
    A frame with fewer than `min_matches` features in all (night on a plain road) tells nothing:
    the state stays, an unknown view must last `lost_s` again after it, and the next check is
    compared with the last one that could be told. A stream that begins with such frames (a
    black frame while a stream opens) takes the first that can be told as its view.
    """

    def __init__(self, config: ViewGuardConfig, description: str):
        self.config = config
        self.description = description
        self.reference: ViewFeatures | None = None
        self.previous: ViewFeatures | None = None
        self.next_check_s = 0.0
        self.moved = False
        self.in_view = True  # the last check was known to show the calibrated view
        self.unmatched = 0  # checks in a row that could be told, since the view was last known
        self.streak = 0  # checks in a row that disagree with the state
        self.last: ViewCheck | None = None
        self.renewed = 0  # times the reference was renewed under a change of light
        self.epoch = 0  # the view held: 0 the first, one more for each adopted (`adopt_after_s`)
        self.held_since_s: float | None = None  # away and holding still since
        self.changes: list[dict] = []  # the first MAX_CHANGES moves and returns, for the manifest
        self.change_count = 0

    def stamp(self, meta: FrameMeta, image: np.ndarray) -> FrameMeta:
        """The frame's meta with the view check's verdict (`camera_moved`, `view_epoch`, and the last zoom,
        shift and rotation measured); the view is checked every `every_s`."""
        c = self.config
        if self.reference is None:
            self.reference = self.previous = ViewFeatures(image, c.width_px)
            self.next_check_s = meta.timestamp_s + c.every_s
            self.last = ViewCheck(1.0, 0.0, 0.0, len(self.reference.points))
        elif meta.timestamp_s >= self.next_check_s - 1e-9:
            self.next_check_s = meta.timestamp_s + c.every_s
            self._check(meta, ViewFeatures(image, c.width_px))
        last = self.last
        return meta.model_copy(
            update={
                "camera_moved": self.moved,
                "view_epoch": self.epoch,
                "view_zoom": None if last is None else last.zoom,
                "view_shift_px": None if last is None else last.shift_px,
                "view_rotation_deg": None if last is None else last.rotation_deg,
            }
        )

    def is_off(self, check: ViewCheck, width_px: int, share: float = 1.0) -> bool:
        """Whether the check is beyond the tolerances (`share` of them)."""
        c = self.config
        return (
            abs(check.zoom - 1.0) > share * c.max_zoom
            or check.shift_px > share * c.max_shift * width_px
            or abs(check.rotation_deg) > share * c.max_rotation_deg
        )

    def _matched(
        self, reference: ViewFeatures | None, current: ViewFeatures, width_px: int
    ) -> ViewCheck | None:
        """The comparison, if enough matches agree to believe it: `min_matches` for a move, half
        as many for no move (features that agree within `view_match.RANSAC_PX` of where they
        were are no chance matches; a dark frame has few)."""
        check = None if reference is None else compare_views(reference, current)
        if check is None or check.matches < self.config.min_matches // 2:
            return None
        if check.matches < self.config.min_matches and self.is_off(check, width_px):
            return None
        return check

    def _check(self, meta: FrameMeta, current: ViewFeatures) -> None:
        if len(current.points) < self.config.min_matches:
            self.last, self.unmatched = None, 0  # too dark or plain to tell anything (night)
            return
        if self.reference is None or len(self.reference.points) < self.config.min_matches:
            self.reference = self.previous = current  # the stream began blank: its first view seen
            return
        to_reference = self._matched(self.reference, current, meta.width_px)
        previous, self.previous = self.previous, current
        self.last = to_reference
        off = to_reference is None or self.is_off(to_reference, meta.width_px)
        to_previous = self._matched(previous, current, meta.width_px) if off else None
        unmoved = to_previous is not None and not self.is_off(to_previous, meta.width_px, STILL_SHARE)
        if self.moved and off and unmoved:  # away, and holding still where it is
            self.held_since_s = meta.timestamp_s if self.held_since_s is None else self.held_since_s
        else:
            self.held_since_s = None
        if to_reference is not None:
            self.in_view, self.unmatched = not off, 0
            self._vote(meta, off, to_reference)
        elif self.in_view and unmoved and not self.moved:
            self.reference = current  # the light changed, not the camera: its view seen anew
            self.renewed += 1
            self.streak = 0
        else:
            self.in_view = False
            self.unmatched += 1
            if self.unmatched * self.config.every_s >= self.config.lost_s - 1e-9 and not self.moved:
                self.streak = self.config.confirm_checks - 1  # the lost checks have confirmed it
                self._vote(meta, True, None)
        adopt_s = self.config.adopt_after_s
        if (
            adopt_s is not None
            and self.held_since_s is not None
            and meta.timestamp_s - self.held_since_s >= adopt_s - 1e-9
        ):
            self._adopt(meta, current)

    def _adopt(self, meta: FrameMeta, current: ViewFeatures) -> None:
        """The new view the camera has held for `adopt_after_s` becomes the reference: view
        `epoch` + 1, in which the camera is not moved (a `camera: auto` projector calibrates it
        afresh; a fixed calibration fits only view 0)."""
        self.reference, self.epoch = current, self.epoch + 1
        self.moved, self.in_view, self.streak, self.unmatched, self.held_since_s = False, True, 0, 0, None
        self.change_count += 1
        if len(self.changes) < MAX_CHANGES:
            self.changes.append({"frame": meta.frame, "camera_moved": False, "view_epoch": self.epoch})
        warnings.warn(
            f"{self.description}: frame {meta.frame} ({meta.timestamp_s:.1f} s): the camera has held a new "
            f"view for {self.config.adopt_after_s:g} s; it is view {self.epoch} from here on (a projector "
            "with camera: auto calibrates it afresh; a fixed calibration fits view 0 only)",
            Traffic3dWarning,
            stacklevel=3,
        )

    def _vote(self, meta: FrameMeta, off: bool, check: ViewCheck | None) -> None:
        """One check's say: `off` the calibrated view or not; the state turns after
        `confirm_checks` in a row."""
        if off == self.moved:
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
                    "zoom": None if check is None else round(check.zoom, 4),
                    "shift_px": None if check is None else round(check.shift_px, 2),
                    "rotation_deg": None if check is None else round(check.rotation_deg, 3),
                }
            )
        if check is None:
            figures = "its view no longer matches the calibrated one"
        else:
            figures = (
                f"zoom {check.zoom:.3f}, shift {check.shift_px:.1f} px, rotation {check.rotation_deg:.2f} deg"
            )
        where = f"{self.description}: frame {meta.frame} ({meta.timestamp_s:.1f} s)"
        if self.moved:
            message = (
                f"{where}: the camera has moved from the view it was calibrated in ({figures}); "
                "ground positions are withheld until it is back"
            )
        else:
            message = f"{where}: the camera is back in its calibrated view ({figures})"
        warnings.warn(message, Traffic3dWarning, stacklevel=3)


class ViewEpoch:
    """Which of the camera's views a stage's state was made in (0: the first; the guard's
    `view_epoch`): `moved_on(frame)` says, once, that the frame is in a view adopted since, so
    that the stage starts that view afresh (a background model, tracks, a calibration)."""

    def __init__(self) -> None:
        self.epoch = 0

    def moved_on(self, frame: FrameMeta) -> bool:
        """Whether the frame is in a view adopted since the last call (once for each new view)."""
        if frame.view_epoch is None or frame.view_epoch == self.epoch:
            return False
        self.epoch = frame.view_epoch
        return True


def withheld_states(frame: FrameMeta, tracks: list[Track], epoch: int = 0) -> list[GroundState] | None:
    """The ground states of a frame whose camera has moved, or holds another view than view
    `epoch` (the one the projector's calibration was made in): every confirmed track's, invalid
    with the reason VIEW_MOVED (its box is still in the image; only its place on the road is
    unknown). None when the camera holds that view (or no guard ran): project as usual."""
    other_view = frame.view_epoch is not None and frame.view_epoch != epoch
    if not (frame.camera_moved or other_view):
        return None
    return [
        GroundState(frame=frame.frame, track_id=t.track_id, valid=False, invalid_reason=VIEW_MOVED)
        for t in tracks
        if t.state is TrackState.CONFIRMED
    ]
