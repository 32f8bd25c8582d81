"""The lines file of `traffic3d calibrate`: labelled image segments, scale facts and checks.

    image: {width_px: 320, height_px: 240}
    principal_point_px: [159.5, 119.5]        # optional (else from three vanishing points, else
                                              # the image centre)
    along:  [[x1, y1, x2, y2], ...]           # segments along the road
    across: [[x1, y1, x2, y2], ...]           # horizontal segments at right angles to it
    vertical: [[x1, y1, x2, y2], ...]         # optional: poles, building edges
    straight: [[[x, y], [x, y], [x, y], ...], ...]   # optional: points along straight edges the
                                              # lens bends, for its radial distortion
    level: false                              # true: the camera has no roll (horizon level)
    scale: {distance_m: 12.19, points_px: [[u1, v1], [u2, v2]], note: "why this distance"}
    #  or  {camera_height_m: 8.0, note: ...}
    distances: [{name: ..., distance_m: 7.0, points_px: [[u1, v1], [u2, v2]]}, ...]
    focal_from: vanishing_points              # or distances
    checks: [{name: lane width, distance_m: 3.66, points_px: [[u1, v1], [u2, v2]]}]

Give `scale` (one fact) or `distances` (any number, combined by least squares).
"""

from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from traffic3d.core.errors import ConfigError, validation_line
from traffic3d.core.formats.text_file import read_text

Pixel = Annotated[
    float, Field(ge=-1e6, le=1e6, description="a pixel coordinate (beyond a million is damage)")
]
Segment = tuple[Pixel, Pixel, Pixel, Pixel]
Point = tuple[Pixel, Pixel]
Metres = Annotated[float, Field(gt=0, le=1e5)]


class ImageSize(BaseModel):
    """The size of the image the lines were labelled on."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    width_px: int = Field(gt=0, le=100_000)
    height_px: int = Field(gt=0, le=100_000)


class Scale(BaseModel):
    """The scale of a lines file: one distance between two image points, or the camera's height."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    distance_m: Metres | None = None
    points_px: tuple[Point, Point] | None = None
    camera_height_m: Metres | None = None
    note: str = ""

    @model_validator(mode="after")
    def _one_fact(self) -> "Scale":
        distance = self.distance_m is not None and self.points_px is not None
        if distance == (self.camera_height_m is not None):
            raise ValueError("give either distance_m with points_px, or camera_height_m")
        return self


class Check(BaseModel):
    """A distance measured only to test the camera: its residual is reported, and it does not enter the
    fit."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    name: str
    distance_m: Metres
    points_px: tuple[Point, Point]


class KnownAcross(BaseModel):
    """A known distance across the road: fixes the focal length when the across lines are too
    close to parallel in the image for their vanishing point to be found."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    distance_m: Metres
    points_px: tuple[Point, Point]
    note: str = ""


class LinesFile(BaseModel):
    """A hand calibration's lines file: segments along the road, across it and vertical, the scale or known
    distances, straight edges for the lens, checks, and the options (`level`, `focal_from`) that say how to
    solve it."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    image: ImageSize
    principal_point_px: Point | None = None
    along: list[Segment] = Field(min_length=2)
    across: list[Segment] = Field(default_factory=list)
    vertical: list[Segment] = Field(default_factory=list)
    straight: list[list[Point]] = Field(
        default_factory=list, description="polylines along straight world edges, for the lens distortion"
    )
    level: bool = False
    scale: Scale | None = None
    distances: list[Check] = Field(default_factory=list)
    focal_from: Literal["vanishing_points", "distances"] = "vanishing_points"
    across_distance: KnownAcross | None = None
    checks: list[Check] = Field(default_factory=list)
    source: dict[str, Any] = Field(default_factory=dict, description="where the lines were labelled")
    notes: str = ""

    @model_validator(mode="after")
    def _consistent(self) -> "LinesFile":
        if (self.scale is None) == (not self.distances):
            raise ValueError("give the scale as one fact (scale) or as known distances (distances), not both")
        fits_horizon = self.focal_from == "distances" and len(self.distances) >= 3
        if not self.level and len(self.across) < 2 and not fits_horizon:
            raise ValueError(
                "across needs at least 2 segments (or level: true, or 3 distances and focal_from: distances)"
            )
        if any(len(line) < 3 for line in self.straight):
            raise ValueError("each straight line needs at least 3 points")
        if self.vertical and len(self.vertical) < 2:
            raise ValueError("vertical needs at least 2 segments")
        fitted = self.focal_from == "distances" or self.across_distance is not None
        if self.level and not fitted:
            raise ValueError("level: true needs the focal length from distances (focal_from: distances)")
        if self.focal_from == "distances" and len(self.distances) < 2:
            raise ValueError("focal_from: distances needs at least 2 distances, along and across the road")
        return self

    @property
    def note(self) -> str:
        """What gave the scale, for the camera file's notes."""
        note = self.scale.note if self.scale is not None else f"{len(self.distances)} known distances"
        return note + (f"; {self.notes}" if self.notes else "")


def read_calibration_yaml(path: Path) -> Any:
    """The YAML of a lines or points file, with the one-line errors of a config."""
    try:
        return yaml.safe_load(read_text(path, "lines", ConfigError))
    except yaml.YAMLError as exc:
        raise ConfigError(f"lines file {path}: malformed YAML: {str(exc).splitlines()[0]}") from None


def parse_lines(raw: Any, path: Path) -> LinesFile:
    """A lines file from its parsed YAML; what is wrong is named with `path` and the key, in one line."""
    try:
        return LinesFile.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(f"lines file {path}: {validation_line(exc)}") from None


def read_lines(path: Path) -> LinesFile:
    """The lines file at `path`."""
    return parse_lines(read_calibration_yaml(path), path)
