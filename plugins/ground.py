"""`ground`: the projector. Lifts each confirmed track onto the road plane with a calibrated camera.

For each confirmed track and frame (DESIGN.md section 2):
* position: the centre of the 3D box's footprint when the track carries a contour and a heading
  is known (the box is fitted from contour tangents through the three vanishing points), else the
  back-projection of the box's bottom centre onto z = 0 (the road; a camera file in a
  site-wide frame whose road lies elsewhere names its height, `road_height_m`, and the camera
  is moved to put it at z = 0);
* velocity: the least-squares slope of the track's footprint centres over the last
  `velocity_window_s` while 3D boxes are being fitted (the bottom centre of an image box slides
  along the vehicle as it turns, the footprint centre does not); otherwise the tracker's image
  velocity of the bottom centre through the image-to-ground Jacobian, or (`velocity: positions`,
  for tracks with no image velocity such as annotations) the slope of recent ground positions;
* heading: the direction of the velocity when the vehicle moves faster than
  `heading_min_speed_mps`, else the last heading it had (a stopped vehicle keeps its heading);
* validity: a point at or above the horizon, behind the camera, or farther than `max_range_m`
  from the camera's foot is reported invalid with the reason, and so is a box, or the outline
  a track carries, that the image border cuts; so is every state of a frame whose
  camera has left the view it was calibrated in (the source's view guard,
  `core/sources/view_guard.py`), and `camera: auto` gathers no traffic from such a frame.

`camera: auto` calibrates the camera from the stream's own traffic over its first
`auto_minutes` (`core/calibration/traffic_calibrator.py`), then fixes it and writes it to
`auto_write` if given; until then the projector reports no ground state. A stream that ends
first is calibrated at its end from all it gave, for a rerun of the projector (`auto_at_end`),
and a warning says so (or why it could not be). On a PTZ camera whose source's view guard adopts
the new views it settles on (`view_guard: {adopt_after_s: S}`), each new view is calibrated
afresh from its own traffic (written as `<auto_write>.view<k>.yaml`); a camera file fits only
the first view, and the states of any other are withheld.
"""

import warnings
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from traffic3d.core.calibration.known_distance_argument import parse_known
from traffic3d.core.calibration.traffic_calibrator import TrafficCalibrator
from traffic3d.core.calibration.vehicle_size import CAR_WIDTH_M
from traffic3d.core.errors import ConfigError, Traffic3dWarning
from traffic3d.core.formats.camera_yaml import RUN_CAMERA, load_camera, read_camera_yaml, write_camera_yaml
from traffic3d.core.geometry.box3d import fit_box
from traffic3d.core.geometry.camera import Camera, Invalid, reason_text
from traffic3d.core.hooks import hookimpl
from traffic3d.core.kinematics.position_history import (
    PositionHistory,
    bottom_cut_by_border,
    forget_stale,
    slope_velocity,
)
from traffic3d.core.runtime.config_paths import ConfigFile, ConfigPath
from traffic3d.core.sources.pictures import run_picture
from traffic3d.core.sources.view_guard import ViewEpoch, withheld_states
from traffic3d.schemas import GroundState, Track, TrackState

FOOTPRINT_SWITCH_S = 1.0  # how long into a track its point may change to the footprint centre


class GroundConfig(BaseModel):
    """The ground projector's settings: the camera (a file, or `auto` from the traffic), which point of a box
    stands on the road, and when a position is too uncertain to keep."""

    model_config = ConfigDict(extra="forbid")
    camera: Literal["auto"] | ConfigFile = Field(
        description="camera file: our YAML format or a KRTD file (.krtd); auto: calibrated from the traffic"
    )
    auto_minutes: float = Field(5.0, gt=0, description="camera: auto: minutes of traffic to calibrate from")
    auto_known: list[str] = Field(
        default_factory=list,
        description="camera: auto: known road distances, each X1,Y1,X2,Y2=METRES "
        "(along and across the road, they fix the focal length too)",
    )
    auto_level: bool = Field(False, description="camera: auto: the camera has no roll (horizon level)")
    auto_lane_width_m: float = Field(
        3.5, gt=0, description="camera: auto: the lane width that fixes the scale (without vehicle sizes)"
    )
    auto_fleet_width_m: float = Field(
        CAR_WIDTH_M,
        gt=0,
        description="camera: auto: the local fleet's car width that fixes the scale from the boxes",
    )
    auto_lens: bool = Field(
        True,
        description="camera: auto: fit the lens's radial distortion to the trajectories' bend, where they show one",
    )
    auto_write: ConfigPath | None = Field(None, description="camera: auto: write the calibrated camera here")
    auto_at_end: bool = Field(
        True, description="camera: auto: a stream that ends first is calibrated at its end, for a rerun"
    )

    @field_validator("auto_known")
    @classmethod
    def _known(cls, values: list[str]) -> list[str]:
        for value in values:
            try:
                parse_known(value)
            except ConfigError as exc:
                raise ValueError(str(exc)) from None
        return values

    quarter_turns: int = Field(
        0, ge=0, le=3, description="the video is the camera's image turned clockwise this many quarter turns"
    )
    road_height_m: float = Field(
        0.0,
        allow_inf_nan=False,
        description="the road plane's height in the camera file's world frame, where a site-wide "
        "frame has it elsewhere than z = 0 (core/geometry/stature.py measures it from people); "
        "positions keep their x and y",
    )
    position: Literal["auto", "bottom_centre"] = Field(
        "auto", description="auto: the footprint centre when a 3D box can be fitted"
    )
    velocity: Literal["tracker", "positions"] = Field(
        "tracker", description="from the tracker's image velocity, or from ground positions"
    )
    velocity_window_s: float = Field(
        0.5, gt=0, description="span of ground positions the velocity is fitted over"
    )
    heading_min_speed_mps: float = Field(
        0.5, ge=0, description="below this speed the heading is kept, not measured"
    )
    max_range_m: float = Field(300.0, gt=0, description="farther than this from the camera's foot is invalid")
    border_margin_px: float = Field(
        2.0,
        ge=0,
        description="a box edge this close to the image border is cut by it; a cut bottom edge is not where the vehicle meets the road (0: keep)",
    )
    side_cuts: Literal["invalid", "keep"] = Field(
        "invalid",
        description="a box cut at a side of the image: invalid (its bottom centre slides with the cut, a "
        "vehicle leaving seems to turn), or keep (annotated boxes whose activities run to the border)",
    )
    max_position_sigma_m: float | None = Field(
        None,
        gt=0,
        description="points whose road position is less certain than this are invalid (None: no limit)",
    )
    box_point: Literal["bottom_centre", "centre"] = Field(
        "bottom_centre",
        description="the image box point lifted to the road without a 3D box: its bottom centre (on the road), or its centre (at half the vehicle height)",
    )
    vehicle_height_m: float = Field(1.5, gt=0, description="height assumed for box_point: centre")
    box_as_outline: bool = Field(
        False, description="fit 3D boxes to the image box itself when a track has no contour"
    )
    pixel_sigma_px: float = Field(
        0.5, gt=0, description="image noise of a box edge; scaled by the Jacobian into position_sigma_m"
    )


class GroundProjector:
    """Confirmed tracks to ground states in metres through a calibrated camera."""

    name = "ground"
    config_model = GroundConfig

    def __init__(self, config: GroundConfig):
        self.config = config
        self.camera: Camera | None = None
        self.view = ViewEpoch()  # the camera's view this projector's calibration is for (view guard)

    def _new_calibrator(self, known: list, start_s: float) -> TrafficCalibrator:
        width, height = self.image_size_px
        c = self.config
        return TrafficCalibrator(
            width,
            height,
            c.auto_minutes,
            known,
            c.auto_level,
            c.auto_lane_width_m,
            c.auto_fleet_width_m,
            start_s,
            fit_lens=c.auto_lens,
            picture=self._picture,
        )

    def _picture(self, frame: int) -> np.ndarray | None:
        """The run's picture of a frame, for `camera: auto`'s lines and edges (None outside a
        run, or where the run keeps none)."""
        return run_picture(self.run_dir, frame) if self.run_dir is not None else None

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.view = ViewEpoch()
        self.run_dir = stream.run_dir
        self.memory: dict[int, PositionHistory] = {}
        self.image_size_px = (stream.width_px, stream.height_px)
        self.calibrator = None
        if self.config.camera == "auto":
            if self.config.quarter_turns:
                raise ConfigError(
                    "projector.ground.quarter_turns: camera: auto calibrates the image as it comes"
                )
            if self.config.road_height_m:
                raise ConfigError("projector.ground.road_height_m: camera: auto puts the road at z = 0")
            self.calibrator = self._new_calibrator([parse_known(k) for k in self.config.auto_known], 0.0)
            self.camera = None
            return
        turns = self.config.quarter_turns
        width, height = (
            (stream.width_px, stream.height_px) if turns % 2 == 0 else (stream.height_px, stream.width_px)
        )
        camera = self.camera = load_camera(self.config.camera, turns, width, height).with_road_at(
            self.config.road_height_m
        )
        if (camera.width_px, camera.height_px) != (stream.width_px, stream.height_px):
            raise ConfigError(
                f"projector.ground.camera {self.config.camera}: camera image is {camera.width_px}x{camera.height_px} "
                f"after {turns} quarter turns, the stream is {stream.width_px}x{stream.height_px}"
            )
        self._warn_if_blind(stream, camera)
        if stream.run_dir is not None:
            path = self.config.camera
            method = "krtd" if path.suffix.lower() == ".krtd" else read_camera_yaml(path)[1].obtained.method
            notes = f"projector.ground: {path}, {turns} quarter turns"
            if self.config.road_height_m:
                notes += f", its road at z = {self.config.road_height_m:g} m moved to z = 0"
            self._leave(stream.run_dir, camera, method, notes)

    @staticmethod
    def _leave(run_dir: Path | None, camera: Camera, method: str, notes: str) -> None:
        """The camera this run projects with, in the run's folder, for whoever draws its output."""
        if run_dir is not None:
            write_camera_yaml(run_dir / RUN_CAMERA, camera, method, notes=notes)

    def _warn_if_blind(self, stream, camera: Camera) -> None:
        """A camera through which no pixel meets the road in range (it looks up, or sits below
        the road) would run to the end with no ground state: say so at once."""
        xs, ys = np.meshgrid(np.linspace(0, stream.width_px, 17), np.linspace(0, stream.height_px, 10))
        pixels = np.column_stack([xs.ravel(), ys.ravel()])
        points, codes = camera.back_project(pixels)
        ranges = np.hypot(*(points[:, :2] - camera.centre_m[:2]).T)
        if not np.any((codes == Invalid.OK) & (ranges <= self.config.max_range_m)):
            road = self.config.road_height_m
            where = f", or road_height_m {road:g} at or above it" if road else ""
            warnings.warn(
                f"projector.ground.camera {self.config.camera}: no pixel of the image meets the road "
                f"within {self.config.max_range_m:g} m (a camera looking up, or below the road{where}?); "
                "every ground state will be invalid",
                Traffic3dWarning,
                stacklevel=2,
            )

    def _cut_by_border(self, track: Track) -> bool:
        """Whether the border cuts the track's box or, where it carries one, its outline: a
        tracker's box is filtered and lags the detection, whose outline the border already clips
        (a vehicle leaving at the side: the 3D box fitted to the clipped outline slides along
        the road, a false turn, while the filtered box is still whole)."""
        boxes = [track.box_px]
        if track.contour_px:
            outline = np.asarray(track.contour_px)
            boxes.append((*outline.min(axis=0).tolist(), *outline.max(axis=0).tolist()))
        return any(
            bottom_cut_by_border(
                box,
                self.image_size_px,
                self.config.border_margin_px,
                self.config.box_point == "centre",
                sides=self.config.side_cuts == "invalid",
            )
            for box in boxes
        )

    @hookimpl
    def traffic3d_project(self, frame, tracks: list[Track]) -> list[GroundState]:
        if self.calibrator is not None and self.view.moved_on(frame):
            self._new_view(frame)
        if (withheld := withheld_states(frame, tracks, self.view.epoch)) is not None:
            return withheld  # the camera has moved: this camera model is not its view's
        camera = self.camera if self.camera is not None else self._calibrated(frame, tracks)
        if camera is None:
            return []
        confirmed = [t for t in tracks if t.state is TrackState.CONFIRMED]
        self._forget_stale(frame.timestamp_s)
        if not confirmed:
            return []
        anchors, height = self._anchors(confirmed)
        points, codes = camera.back_project(anchors, height)
        jacobians, jac_codes = camera.ground_jacobian(anchors, height)
        # a pixel of image noise moves the ground point by up to the Jacobian's largest stretch
        sigmas = self.config.pixel_sigma_px * np.linalg.norm(jacobians, ord=2, axis=(1, 2))
        use_jacobian = self.config.velocity == "tracker"
        foot = camera.centre_m[:2]
        states = []
        for i, track in enumerate(confirmed):
            memory = self.memory.get(track.track_id)
            if memory is None:
                memory = self.memory[track.track_id] = PositionHistory()
            memory.last_seen_s = frame.timestamp_s
            reason = self._invalid_reason(track, int(codes[i]), points[i, :2], foot, float(sigmas[i]))
            if reason is not None:
                states.append(self._invalid(frame.frame, track.track_id, reason))
                continue
            states.append(
                self._state(
                    camera,
                    frame,
                    track,
                    memory,
                    points[i, :2],
                    (jacobians[i], jac_codes[i]) if use_jacobian else None,
                    float(sigmas[i]) if jac_codes[i] == Invalid.OK else None,
                )
            )
        return states

    def _new_view(self, frame) -> None:
        """`camera: auto` on a PTZ camera that settled on a new view (the view guard's
        `adopt_after_s`): the old camera fits it no more, so calibrate the new view afresh from
        its traffic, over `auto_minutes` from here; the known distances, image points of the
        first view, are left out."""
        self.camera, self.memory = None, {}
        self.calibrator = self._new_calibrator([], frame.timestamp_s)
        warnings.warn(
            f"projector.ground camera: auto: the camera holds view {self.view.epoch} from frame {frame.frame}: "
            f"calibrating it afresh from its traffic over {self.config.auto_minutes:g} min"
            + (" (without auto_known, whose points are in view 0)" if self.config.auto_known else ""),
            Traffic3dWarning,
            stacklevel=3,
        )

    def _calibrated(self, frame, tracks: list[Track]) -> Camera | None:
        """`camera: auto`: this frame's tracks to the calibrator; the camera once it is fixed
        (written to `auto_write` and left in the run directory), else None."""
        if self.calibrator is None:  # camera: auto only, which stream start set up
            raise ConfigError("projector.ground: no camera and no calibrator; was the stream started?")
        camera = self.camera = self.calibrator.add(frame.frame, frame.timestamp_s, tracks)
        if camera is not None:
            self._keep_calibrated(camera)
        return camera

    def _anchors(self, confirmed: list[Track]) -> tuple[np.ndarray, float]:
        """The image point projected of each box, and its height above the road."""
        if self.config.box_point == "centre":
            # the image of a box's centre is (to first order) the centre of its image box, from
            # any side: the ray through it meets the plane at half the vehicle's height above the
            # road point under the vehicle's centre, whatever the vehicle's orientation
            anchors = np.array(
                [((t.box_px[0] + t.box_px[2]) / 2, (t.box_px[1] + t.box_px[3]) / 2) for t in confirmed]
            )
            return anchors, self.config.vehicle_height_m / 2
        return np.array([((t.box_px[0] + t.box_px[2]) / 2, t.box_px[3]) for t in confirmed]), 0.0

    def _invalid_reason(
        self, track: Track, code: int, xy: np.ndarray, foot: np.ndarray, sigma_m: float
    ) -> str | None:
        """Why a track's state is not valid (the first reason that applies), or None."""
        c = self.config
        if self._cut_by_border(track):
            return "box cut by the image border"
        if code != Invalid.OK:
            return reason_text(code)
        if np.hypot(*(xy - foot)) > c.max_range_m:
            return f"farther than {c.max_range_m:g} m"
        if c.max_position_sigma_m and sigma_m > c.max_position_sigma_m:
            return f"position uncertain by more than {c.max_position_sigma_m:g} m"
        return None

    def _state(
        self,
        camera: Camera,
        frame,
        track: Track,
        memory: PositionHistory,
        bottom_xy: np.ndarray,
        jacobian,
        sigma_m,
    ) -> GroundState:
        footprint: list[tuple[float, float]] | None = None
        position = bottom_xy
        outline = track.contour_px
        if outline is None and self.config.box_as_outline:
            x1, y1, x2, y2 = track.box_px
            outline = [(x1, y1), (x2, y1), (x2, y2), (x1, y2)]
        if (
            self.config.position == "auto"
            and outline
            and memory.heading_rad is not None
            and self._may_fit(frame, memory)
        ):
            box = fit_box(camera, np.array(outline), memory.heading_rad)
            if box is not None:
                footprint = [(float(x), float(y)) for x, y in box.footprint()]
                position = box.centre_m
        window = self.config.velocity_window_s
        memory.add(frame.timestamp_s, position, footprint is not None, window)
        velocity: tuple[float, float] | None = None
        if footprint is not None or jacobian is None:
            velocity = slope_velocity(memory.positions, window)
        if velocity is None and jacobian is not None:
            jac, code = jacobian
            if code == Invalid.OK and track.velocity_pxps is not None:
                vx, vy = jac @ np.asarray(track.velocity_pxps)
                velocity = (float(vx), float(vy))
        return memory.state(
            frame.frame,
            track.track_id,
            position,
            velocity,
            self.config.heading_min_speed_mps,
            sigma_m,
            footprint,
        )

    @staticmethod
    def _may_fit(frame, memory: PositionHistory) -> bool:
        """Whether a track's position may come from its footprint: once one did, or in its first
        `FOOTPRINT_SWITCH_S`, while its speed is still being measured. A vehicle first seen at
        rest has no heading to fit its box to until it drives off; moving its point from the
        bottom centre to the footprint centre then (half the vehicle's depth away) would read
        as a jump no vehicle makes, just as it starts, so it keeps the bottom centre."""
        young = memory.born_s is None or frame.timestamp_s - memory.born_s <= FOOTPRINT_SWITCH_S
        return memory.had_footprint or young

    @staticmethod
    def _invalid(frame: int, track_id: int, reason: str) -> GroundState:
        return GroundState(frame=frame, track_id=track_id, valid=False, invalid_reason=reason)

    def _forget_stale(self, now_s: float) -> None:
        forget_stale(self.memory, now_s, 4 * self.config.velocity_window_s + 2.0)

    @hookimpl
    def traffic3d_stream_end(self, last_frame):
        self.memory = {}
        if self.calibrator is not None and self.camera is None and self.config.auto_at_end:
            # camera: auto, never fixed: said so, and a camera made at the end is kept for a rerun
            camera = self.calibrator.finish(
                last_frame.frame if last_frame is not None else 0,
                last_frame.timestamp_s if last_frame is not None else 0.0,
            )
            if camera is not None:
                self._keep_calibrated(camera)

    def _keep_calibrated(self, camera: Camera) -> None:
        """The camera `camera: auto` fixed, written to `auto_write` and left in the run directory
        (a later view k's as `<name>.view<k>.yaml` beside them)."""
        notes = "projector.ground camera: auto" + (f", view {self.view.epoch}" if self.view.epoch else "")
        if self.config.auto_write is not None:
            write_camera_yaml(
                _of_view(self.config.auto_write, self.view.epoch), camera, "traffic", notes=notes
            )
        if self.run_dir is not None:
            write_camera_yaml(
                _of_view(self.run_dir / RUN_CAMERA, self.view.epoch), camera, "traffic", notes=notes
            )


def _of_view(path: Path, epoch: int) -> Path:
    """The file of view `epoch`'s camera: `path` itself for the first view."""
    return path if epoch == 0 else path.with_name(f"{path.stem}.view{epoch}{path.suffix}")


traffic3d_plugin = GroundProjector
