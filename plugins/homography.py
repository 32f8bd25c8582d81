"""`homography`: the projector for cameras held as an image-to-road homography (a 3x3 matrix and
a scale), the form of RoadTrack's cameras and of supervision's four-point transforms.

For each confirmed track and frame, the same output and validity rules as `ground`, without
the 3D box (a homography knows the road plane and nothing above it):
* position: the box's bottom centre through the homography, in metres (`box_point: centre`: the
  box's centre, for a camera looking straight down, whose boxes are the vehicles' outlines seen
  from above: there the bottom edge is the vehicle's rear or front, not where it meets the road);
* velocity: the tracker's image velocity of the bottom centre through the homography's
  Jacobian, or (`velocity: positions`) the least-squares slope of the last `velocity_window_s`
  of road positions;
* heading: the direction of the velocity above `heading_min_speed_mps`, else the last one;
* position_sigma_m: `pixel_sigma_px` of image noise through the Jacobian's largest stretch;
* validity: a point beyond the horizon, a box whose bottom edge the image border cuts (any edge,
  with `box_point: centre`: a cut box's centre slides along its visible part), a box
  centred in one of the file's `ignore_regions_px` (an operator's mask of what is off the
  carriageway), a point farther than `max_range_m` from the image's bottom centre, or one less
  certain than `max_position_sigma_m`, is invalid with the reason; so is every state of a frame
  whose camera has left the view it was calibrated in (the source's view guard,
  `core/sources/view_guard.py`).
"""

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.homography_yaml import load_homography
from traffic3d.core.hooks import hookimpl
from traffic3d.core.kinematics.position_history import (
    PositionHistory,
    bottom_cut_by_border,
    forget_stale,
    slope_velocity,
    spectral_norms,
)
from traffic3d.core.runtime.config_paths import ConfigFile
from traffic3d.core.sources.view_guard import withheld_states
from traffic3d.schemas import GroundState, Track, TrackState


class HomographyConfig(BaseModel):
    """The homography projector's settings: the homography file and which point of a box stands on the
    road."""

    model_config = ConfigDict(extra="forbid")
    homography: ConfigFile = Field(
        description="homography file (YAML or JSON): image_to_road, units_per_m, image"
    )
    box_point: Literal["bottom_centre", "centre"] = Field(
        "bottom_centre",
        description="the box point that is on the road: bottom_centre, or centre (a camera looking straight down)",
    )
    velocity: Literal["tracker", "positions"] = Field(
        "tracker", description="from the tracker's image velocity, or from road positions"
    )
    velocity_window_s: float = Field(
        0.5, gt=0, le=60, description="span of road positions the velocity is fitted over"
    )
    heading_min_speed_mps: float = Field(
        0.5, ge=0, description="below this speed the heading is kept, not measured"
    )
    max_range_m: float | None = Field(
        None, gt=0, description="farther than this from the image's bottom centre is invalid (None: no limit)"
    )
    max_position_sigma_m: float | None = Field(
        None, gt=0, description="points less certain than this are invalid (None: no limit)"
    )
    border_margin_px: float = Field(
        2.0, ge=0, description="a bottom edge this close to the image border is cut by it (0: keep)"
    )
    side_cuts: Literal["invalid", "keep"] = Field(
        "invalid",
        description="a box cut at a side of the image: invalid (its bottom centre slides with the cut, a "
        "vehicle leaving seems to turn), or keep (annotated boxes whose activities run to the border)",
    )
    pixel_sigma_px: float = Field(
        0.5, gt=0, description="image noise of a box edge; scaled by the Jacobian into position_sigma_m"
    )

    @model_validator(mode="after")
    def _centre_needs_positions(self) -> "HomographyConfig":
        if self.box_point == "centre" and self.velocity == "tracker":
            raise ValueError(
                "box_point: centre needs velocity: positions (the tracker's image velocity is the bottom centre's)"
            )
        return self


def centred_in_regions(boxes_px: np.ndarray, regions: list[tuple[float, float, float, float]]) -> np.ndarray:
    """Which boxes (x1, y1, x2, y2) have their centre inside any of the (x1, y1, x2, y2) regions."""
    inside = np.zeros(len(boxes_px), dtype=bool)
    if regions:
        u, v = (boxes_px[:, 0] + boxes_px[:, 2]) / 2, (boxes_px[:, 1] + boxes_px[:, 3]) / 2
        for x1, y1, x2, y2 in regions:
            inside |= (u >= x1) & (u <= x2) & (v >= y1) & (v <= y2)
    return inside


class HomographyProjector:
    """Confirmed tracks to ground states in metres through an image-to-road homography."""

    name = "homography"
    config_model = HomographyConfig

    def __init__(self, config: HomographyConfig):
        self.config = config

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.homography, self.regions = load_homography(self.config.homography)
        size = (self.homography.width_px, self.homography.height_px)
        if size != (stream.width_px, stream.height_px):
            raise ConfigError(
                f"projector.homography.homography {self.config.homography}: made for a "
                f"{size[0]}x{size[1]} image, the stream is {stream.width_px}x{stream.height_px}"
            )
        self.image_size_px = size
        self.origin_m = self.homography.to_road(np.array([[size[0] / 2, size[1]]]))[0][0]
        self.memory: dict[int, PositionHistory] = {}

    @hookimpl
    def traffic3d_project(self, frame, tracks: list[Track]) -> list[GroundState]:
        if (withheld := withheld_states(frame, tracks)) is not None:
            return withheld  # the camera has moved: this homography is not its view's
        c = self.config
        forget_stale(self.memory, frame.timestamp_s, 4 * c.velocity_window_s + 2.0)
        confirmed = [t for t in tracks if t.state is TrackState.CONFIRMED]
        if not confirmed:
            return []
        boxes = np.array([t.box_px for t in confirmed])
        rows = boxes[:, 3] if c.box_point == "bottom_centre" else (boxes[:, 1] + boxes[:, 3]) / 2
        anchors = np.stack(((boxes[:, 0] + boxes[:, 2]) / 2, rows), axis=1)
        points, jacobians, ok = self.homography.to_road_with_jacobian(anchors)
        sigmas = c.pixel_sigma_px * spectral_norms(jacobians)
        ranges = np.hypot(*(points - self.origin_m).T)
        ignored = centred_in_regions(boxes, self.regions)
        states = []
        for i, track in enumerate(confirmed):
            reason = self._invalid_reason(track, bool(ok[i]), bool(ignored[i]), ranges[i], sigmas[i])
            if reason is not None:
                states.append(
                    GroundState(
                        frame=frame.frame, track_id=track.track_id, valid=False, invalid_reason=reason
                    )
                )
                continue
            states.append(self._state(frame, track, points[i], jacobians[i], float(sigmas[i])))
        return states

    def _invalid_reason(self, track: Track, on_road: bool, ignored: bool, range_m, sigma_m) -> str | None:
        c = self.config
        if not on_road:
            return "at or above the horizon"
        if ignored:
            return "in an ignore region"
        sides = c.side_cuts == "invalid"
        centre = c.box_point == "centre"
        if bottom_cut_by_border(
            track.box_px, self.image_size_px, c.border_margin_px, any_edge=centre, sides=sides
        ):
            return "box cut by the image border"
        if c.max_range_m is not None and range_m > c.max_range_m:
            return f"farther than {c.max_range_m:g} m"
        if c.max_position_sigma_m is not None and sigma_m > c.max_position_sigma_m:
            return f"position uncertain by more than {c.max_position_sigma_m:g} m"
        return None

    def _state(
        self, frame, track: Track, xy: np.ndarray, jacobian: np.ndarray, sigma_m: float
    ) -> GroundState:
        c = self.config
        memory = self.memory.get(track.track_id)
        if memory is None:
            memory = self.memory[track.track_id] = PositionHistory()
        memory.last_seen_s = frame.timestamp_s
        memory.add(frame.timestamp_s, xy, False, c.velocity_window_s)
        if c.velocity == "tracker" and track.velocity_pxps is not None:
            vx, vy = jacobian @ np.asarray(track.velocity_pxps)
            velocity: tuple[float, float] | None = (float(vx), float(vy))
        else:
            velocity = slope_velocity(memory.positions, c.velocity_window_s)
        return memory.state(frame.frame, track.track_id, xy, velocity, c.heading_min_speed_mps, sigma_m)

    @hookimpl
    def traffic3d_stream_end(self, last_frame):
        self.memory = {}


traffic3d_plugin = HomographyProjector
