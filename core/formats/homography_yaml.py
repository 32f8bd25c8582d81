"""traffic3d's homography file: an image-to-road matrix, its scale, and an operator's mask.

    image_to_road: [[h00, h01, h02], [h10, h11, h12], [h20, h21, h22]]
    units_per_m: 9.2           # road units per metre (1 when the matrix gives metres)
    image: {width_px: 640, height_px: 540}
    ignore_regions_px: [[x1, y1, x2, y2], ...]   # off the carriageway: detections centred here are ignored
    obtained: {method: four_points, source: "...", notes: "..."}

JSON is YAML, so the same reader takes a `.json` file.
"""

from pathlib import Path

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from traffic3d.core.errors import CalibrationError, FormatError, validation_line
from traffic3d.core.formats.camera_yaml import ImageSize
from traffic3d.core.geometry.homography import Homography

Row3 = tuple[float, float, float]
Region = tuple[float, float, float, float]


class Obtained(BaseModel):
    """How a homography file was obtained (its method, source and notes)."""

    model_config = ConfigDict(extra="forbid")
    method: str = Field(min_length=1)
    source: str | None = None
    notes: str | None = None


class HomographyFile(BaseModel):
    """A homography file: the image-to-road matrix, road units a metre, the image size, regions of the image
    to ignore, and provenance."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    image_to_road: tuple[Row3, Row3, Row3]
    units_per_m: float = Field(1.0, gt=0)
    image: ImageSize
    ignore_regions_px: list[Region] = Field(default_factory=list)
    obtained: Obtained | None = None

    @field_validator("ignore_regions_px")
    @classmethod
    def _ordered(cls, regions: list[Region]) -> list[Region]:
        for x1, y1, x2, y2 in regions:
            if x2 <= x1 or y2 <= y1:
                raise ValueError(f"region {[x1, y1, x2, y2]} is not x1 < x2, y1 < y2")
        return regions


def read_homography_file(path: Path) -> HomographyFile:
    """The homography file at `path` (YAML or JSON); what is wrong is named with the file and the key."""
    try:
        raw = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except OSError as error:
        raise FormatError(f"{path}: cannot read the homography file: {error.strerror}") from None
    except (yaml.YAMLError, UnicodeDecodeError) as error:
        raise FormatError(f"{path}: not a YAML or JSON file: {str(error).splitlines()[0]}") from None
    if not isinstance(raw, dict):
        raise FormatError(f"{path}: a homography file is a mapping with image_to_road, units_per_m, image")
    try:
        return HomographyFile.model_validate(raw)
    except ValidationError as error:
        raise FormatError(f"{path}: {validation_line(error)}") from None


def write_homography_file(path: Path, content: HomographyFile) -> None:
    """Write a homography file at `path`."""
    Path(path).write_text(yaml.safe_dump(content.model_dump(mode="json", exclude_none=True), sort_keys=False))


def load_homography(path: Path) -> tuple[Homography, list[Region]]:
    """The homography of a file and its ignore regions; a degenerate matrix names the file."""
    content = read_homography_file(path)
    try:
        homography = Homography(
            np.array(content.image_to_road, np.float64),
            content.units_per_m,
            content.image.width_px,
            content.image.height_px,
        )
    except CalibrationError as error:
        raise CalibrationError(f"{path}: {error}") from None
    return homography, list(content.ignore_regions_px)
