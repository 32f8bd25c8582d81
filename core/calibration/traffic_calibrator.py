"""Calibration from the traffic of a running stream (`projector.ground.camera: auto`): gather
the confirmed tracks' road-contact points for the first minutes, then calibrate and fix the
camera; until then there is none, and the projector reports nothing.

A try that fails (too little traffic yet) says why in a warning and is made again after as long
again, with everything gathered so far. Each try sees only tracks up to its frame, so a resumed
or rerun stream calibrates at the same frame to the same camera. A stream that ends before a
camera is fixed is tried once more with all it gave (`finish`): that camera comes too late for
the stream's own ground states, but a rerun of the projector can use it.

Where the projector can read the run's pictures again (`picture`: a video's frames, an image
folder's files, a live source's kept stills), each try takes the picture of its own frame for
its straight lines and edges, as `calibrate --auto` takes the run's first: the road's lines
refine the vanishing points, and vertical edges can give the focal length where the traffic
moves one way only.
"""

import warnings
from collections import defaultdict
from collections.abc import Callable, Sequence

import numpy as np

from traffic3d.core.calibration.from_traffic import calibrate_from_traffic, trajectory_of_boxes
from traffic3d.core.calibration.known_distances import Distance
from traffic3d.core.calibration.vehicle_size import CAR_WIDTH_M
from traffic3d.core.errors import CalibrationError, Traffic3dWarning
from traffic3d.core.geometry.camera import Camera
from traffic3d.schemas import Track, TrackState


class TrafficCalibrator:
    """Gathers a live stream's tracks for its first minutes, then calibrates the camera from them
    (`calibrate_from_traffic`) for the `ground` projector's `camera: auto`; while the evidence is short, it
    says why and keeps gathering."""

    def __init__(
        self,
        width_px: int,
        height_px: int,
        minutes: float,
        known: Sequence[Distance] = (),
        level: bool = False,
        lane_width_m: float = 3.5,
        fleet_width_m: float = CAR_WIDTH_M,
        start_s: float = 0.0,
        fit_lens: bool = True,
        picture: Callable[[int], np.ndarray | None] | None = None,
    ):
        """`start_s`: when the view to calibrate began (the stream's start, or when a PTZ camera
        settled on a new view); the first try is `minutes` after it. `picture(frame)`: the
        stream's picture of a frame, or None where it has none."""
        self.picture = picture
        self.size = (width_px, height_px)
        self.window_s = minutes * 60.0
        self.known, self.level, self.lane_width_m = list(known), level, lane_width_m
        self.fleet_width_m, self.fit_lens = fleet_width_m, fit_lens
        self.boxes: dict[int, list[tuple[int, float, float, float, float]]] = defaultdict(list)
        self.next_try_s = start_s + self.window_s
        self.camera: Camera | None = None
        self.report: dict | None = None

    def add(self, frame: int, timestamp_s: float, tracks: Sequence[Track]) -> Camera | None:
        """Gather this frame's confirmed tracks; the camera once it is fixed (else None)."""
        if self.camera is not None:
            return self.camera
        for track in tracks:
            if track.state is TrackState.CONFIRMED:
                self.boxes[track.track_id].append((frame, *track.box_px))
        if timestamp_s >= self.next_try_s:
            self._try(frame, timestamp_s)
        return self.camera

    def finish(self, frame: int, timestamp_s: float) -> Camera | None:
        """At the stream's end (its last frame), with no camera fixed: one more try with all the
        traffic gathered since the last (none if nothing came since), and a warning saying what
        came of it."""
        if self.camera is not None:
            return self.camera
        ended = f"camera: auto: the stream ended after {timestamp_s:.0f} s with no camera fixed"
        if not self.boxes:
            reason = "no confirmed track to calibrate from"
        else:
            try:
                self.camera, self.report = self._calibrate(frame)
            except CalibrationError as exc:
                reason = str(exc)
            else:
                warnings.warn(
                    f"{ended} (calibrated at its end, from {self.report['usable_trajectories']} "
                    "trajectories, too late for its ground states: rerun the projector with it)",
                    Traffic3dWarning,
                    stacklevel=3,
                )
                return self.camera
        warnings.warn(f"{ended}, so no ground state: {reason}", Traffic3dWarning, stacklevel=3)
        return None

    def _calibrate(self, frame: int) -> tuple[Camera, dict]:
        trajectories = [trajectory_of_boxes(track_id, rows) for track_id, rows in self.boxes.items()]
        image = self.picture(frame) if self.picture is not None else None
        if image is not None and (image.shape[1], image.shape[0]) != self.size:
            image = None  # another view's or size's picture says nothing of this one
        return calibrate_from_traffic(
            trajectories,
            *self.size,
            image,
            self.known,
            self.lane_width_m,
            level=self.level,
            fleet_width_m=self.fleet_width_m,
            fit_lens=self.fit_lens,
        )

    def _try(self, frame: int, timestamp_s: float) -> None:
        try:
            self.camera, self.report = self._calibrate(frame)
        except CalibrationError as exc:
            self.next_try_s = timestamp_s + self.window_s
            warnings.warn(
                f"camera: auto: not yet calibrated after {timestamp_s:.0f} s of traffic ({exc}); "
                f"trying again at {self.next_try_s:.0f} s",
                Traffic3dWarning,
                stacklevel=3,
            )
            return
        self.boxes.clear()
        warnings.warn(
            f"camera: auto: calibrated from {self.report['usable_trajectories']} trajectories in "
            f"{timestamp_s:.0f} s (focal length {self.camera.K[0, 0]:.0f} px{_spread(self.report)} from "
            f"{self.report.get('focal_from')}, height {self.camera.centre_m[2]:.2f} m from "
            f"{self.report['scale_from']}); the camera is fixed from here on",
            Traffic3dWarning,
            stacklevel=3,
        )


def _spread(report: dict) -> str:
    """The focal length's stated uncertainty, for a message (empty where none was measured)."""
    spread = report.get("focal_rel_spread")
    return "" if spread is None else f" +/- {100 * spread:.1f} %"
