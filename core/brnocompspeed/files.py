"""BrnoCompSpeed's files: a video folder's ground truth, system results (ours and published),
and the official evaluation's anchors.

    <data>/<video>/gt_data.json                    fps, measurement and lane lines, LiDAR speeds
    <data>/<video>/screen.png                      one frame (gives the image size)
    <data>/<video>/system_<name>.json[.gz]         {"camera_calibration": ..., "cars": [...]}
    <data>/<video>/calibration_<name>.json         {"camera_calibration": ...} of the same
    <data>/anchors.json                            the official eval.py's figures

Image coordinates are pixels of the frame, origin top-left; speeds are km/h as in the files.
"""

import json
import math
from pathlib import Path
from typing import Annotated, TypeVar

import cv2
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from traffic3d.core.errors import FormatError, validation_line
from traffic3d.core.formats.frame_numbers import MAX_FRAME
from traffic3d.core.formats.text_file import read_json

M = TypeVar("M", bound=BaseModel)

Coordinate = Annotated[float, Field(ge=-1e7, le=1e7, description="pixels (beyond 10^7 is damage)")]
Line = tuple[Coordinate, Coordinate, Coordinate]  # a x + b y + c = 0, (a, b) of unit length
Pixel = tuple[Coordinate, Coordinate]


class _Record(BaseModel):
    model_config = ConfigDict(extra="ignore", allow_inf_nan=False, frozen=True)


class Crossing(_Record):
    """A ground-truth car's crossing of one measurement line, at a video time in seconds."""

    measurementLineId: int = Field(ge=0)
    videoTime: float = Field(ge=0, le=MAX_FRAME)


class GroundTruthCar(_Record):
    """A vehicle the LiDAR measured: its speed in km/h, its lanes and its crossings of the measurement
    lines."""

    carId: int
    valid: bool
    speed: float = Field(ge=0, le=1000, description="km/h, from the LiDAR gates")
    laneIndex: list[int] = Field(min_length=1)
    intersections: list[Crossing] = Field(min_length=1)


class MeasuredDistance(_Record):
    """A distance surveyed on the road between two image points, along the road (`toVP1`) or across it."""

    p1: tuple[Coordinate, Coordinate, Coordinate]
    p2: tuple[Coordinate, Coordinate, Coordinate]
    distance: float = Field(gt=0, le=10_000, description="metres, surveyed on the road")
    toVP1: bool


class GroundTruth(_Record):
    """A video's `gt_data.json`: its frame rate, measurement lines, lane dividers, invalid lanes, surveyed
    distances and measured cars."""

    fps: float = Field(gt=0, le=1000)
    measurementLines: list[Line] = Field(min_length=2)
    laneDivLines: list[Line] = Field(min_length=2)
    invalidLanes: list[int] = Field(default_factory=list)
    distanceMeasurement: list[MeasuredDistance] = Field(default_factory=list)
    cars: list[GroundTruthCar]

    @model_validator(mode="after")
    def _unit_normals(self) -> "GroundTruth":
        for name in ("measurementLines", "laneDivLines"):
            for k, (a, b, _) in enumerate(getattr(self, name)):
                if abs(math.hypot(a, b) - 1) > 1e-3:
                    raise ValueError(f"{name}.{k}: (a, b) must be of unit length, not {math.hypot(a, b):.4g}")
        return self


class BrnoCalibration(_Record):
    """The dataset's camera: two vanishing points, the principal point, and the metres per unit of
    its normalised road plane (see `core/brnocompspeed/road_plane.py`)."""

    vp1: Pixel
    vp2: Pixel
    pp: Pixel
    scale: float = Field(gt=0)


class SystemCar(_Record):
    """One vehicle of a system result: the frames it was seen in and its road-contact image point in each."""

    id: int
    frames: list[int]
    posX: list[Coordinate]
    posY: list[Coordinate]

    @model_validator(mode="after")
    def _same_lengths(self) -> "SystemCar":
        if not len(self.frames) == len(self.posX) == len(self.posY):
            raise ValueError(f"car {self.id}: frames, posX and posY differ in length")
        if any(not 0 <= f <= MAX_FRAME for f in self.frames):
            raise ValueError(f"car {self.id}: a frame number outside 0..{MAX_FRAME}")
        return self


class SystemResult(_Record):
    """A system result file (`system_<name>.json`): the camera calibration it used and its cars."""

    camera_calibration: BrnoCalibration
    cars: list[SystemCar]

    @model_validator(mode="after")
    def _unique_ids(self) -> "SystemResult":
        ids = [car.id for car in self.cars]
        if len(set(ids)) != len(ids):
            raise ValueError("car ids repeat (false positives are counted by id)")
        return self


def _read(path: Path, model: type[M], what: str) -> M:
    raw = read_json(path, what)
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise FormatError(f"{what} file {path}: {validation_line(exc)}") from None


def read_ground_truth(video_dir: Path) -> GroundTruth:
    """The ground truth of the video in `video_dir` (its `gt_data.json`); a malformed file is named with the
    key at fault."""
    return _read(Path(video_dir) / "gt_data.json", GroundTruth, "BrnoCompSpeed ground truth")


def read_system(path: Path) -> SystemResult:
    """A system result file; a malformed one is named with the key at fault."""
    return _read(path, SystemResult, "BrnoCompSpeed system result")


class CalibrationFile(_Record):
    """A `calibration_<name>.json` file: a published system's camera alone."""

    camera_calibration: BrnoCalibration


def read_calibration(path: Path) -> BrnoCalibration:
    """A `calibration_<name>.json` file: just the camera of a published system."""
    return _read(path, CalibrationFile, "BrnoCompSpeed calibration").camera_calibration


def write_system(path: Path, result: SystemResult) -> None:
    """Write a system result in the dataset's format, so that any BrnoCompSpeed evaluation can score it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result.model_dump(mode="json")), encoding="utf-8")


def image_size(video_dir: Path) -> tuple[int, int]:
    """(width, height) of the video, from its still."""
    path = Path(video_dir) / "screen.png"
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.is_file() else None
    if image is None:
        raise FormatError(f"BrnoCompSpeed still {path} is missing or not an image")
    return image.shape[1], image.shape[0]


def video_dirs(data: Path) -> list[Path]:
    """The video folders of a BrnoCompSpeed folder (those holding gt_data.json), sorted."""
    data = Path(data)
    if not data.is_dir():
        raise FormatError(f"BrnoCompSpeed folder {data} does not exist")
    found = sorted(p.parent for p in data.glob("*/gt_data.json"))
    if not found:
        raise FormatError(f"BrnoCompSpeed folder {data} holds no <video>/gt_data.json")
    return found


def published_systems(video_dir: Path) -> dict[str, Path]:
    """The published systems' result files of a video, by name (`system_<name>.json[.gz]`)."""
    systems = {}
    for path in sorted(Path(video_dir).glob("system_*.json*")):
        name = path.name.removeprefix("system_").removesuffix(".gz").removesuffix(".json")
        systems[name] = path
    return systems
