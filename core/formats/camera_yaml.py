"""traffic3d's own camera file: K, R, t, distortion, image size, and how it was obtained.

    intrinsics: {K: [[fx, s, cx], [0, fy, cy], [0, 0, 1]], distortion: [k1, k2, p1, p2, k3]}
    extrinsics: {R: [[...], [...], [...]], t: [tx, ty, tz]}
    image: {width_px: 1280, height_px: 720}
    obtained: {method: vanishing_points, notes: "lane width 3.5 m assumed"}

`load_camera` reads this format or a KRTD file (by suffix `.krtd`), optionally rotating the
image by quarter turns (MEVA's G639 annotations are on the rotated video).
"""

from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from traffic3d.core.errors import CalibrationError, FormatError, validation_line
from traffic3d.core.formats.krtd import read_krtd
from traffic3d.core.formats.text_file import read_text
from traffic3d.core.geometry.camera import Camera

Row3 = tuple[float, float, float]


class Intrinsics(BaseModel):
    """A camera file's intrinsics: the matrix K and OpenCV's distortion coefficients."""

    model_config = ConfigDict(extra="forbid")
    K: tuple[Row3, Row3, Row3]
    distortion: list[float] = Field(default_factory=lambda: [0.0] * 5, max_length=5)


class Extrinsics(BaseModel):
    """A camera file's extrinsics: rotation R and translation t from the road frame to the camera."""

    model_config = ConfigDict(extra="forbid")
    R: tuple[Row3, Row3, Row3]
    t: Row3


class ImageSize(BaseModel):
    """The size of the images the camera file is for."""

    model_config = ConfigDict(extra="forbid")
    width_px: int = Field(gt=0)
    height_px: int = Field(gt=0)


class Obtained(BaseModel):
    """How a camera file was obtained (its method, source and notes), for whoever reads it later."""

    model_config = ConfigDict(extra="forbid")
    method: Literal["krtd", "vanishing_points", "four_points", "traffic", "synthetic", "manual"]
    source: str | None = None
    notes: str | None = None


class CameraFile(BaseModel):
    """The camera file format (`cameras/*.yaml`): intrinsics, extrinsics, image size and provenance."""

    model_config = ConfigDict(extra="forbid")
    intrinsics: Intrinsics
    extrinsics: Extrinsics
    image: ImageSize | None = None
    obtained: Obtained


def camera_to_file(
    camera: Camera, method: str, source: str | None = None, notes: str | None = None
) -> CameraFile:
    """The camera file of a camera, with how it was obtained."""
    image = (
        None if camera.width_px is None else ImageSize(width_px=camera.width_px, height_px=camera.height_px)
    )
    return CameraFile(
        intrinsics=Intrinsics(K=camera.K.tolist(), distortion=camera.distortion.tolist()),
        extrinsics=Extrinsics(R=camera.R.tolist(), t=camera.t.tolist()),
        image=image,
        obtained=Obtained(method=method, source=source, notes=notes),
    )


RUN_CAMERA = "camera.yaml"
"""The camera a run's projector used, as it left it in the run's folder (`render` and the page
draw with it)."""


def write_camera_yaml(
    path: Path, camera: Camera, method: str, source: str | None = None, notes: str | None = None
) -> None:
    """Write a camera as a camera file at `path`."""
    data = camera_to_file(camera, method, source, notes).model_dump(mode="json", exclude_none=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def read_camera_yaml(path: Path) -> tuple[Camera, CameraFile]:
    """The camera of a camera file, and the file's contents; a malformed file names the file and the key."""
    text = read_text(path, "camera")
    try:
        raw = yaml.safe_load(text)
        data = CameraFile.model_validate(raw)
    except yaml.YAMLError as exc:
        raise FormatError(f"camera file {path}: malformed YAML: {str(exc).splitlines()[0]}") from None
    except ValidationError as exc:
        raise FormatError(f"camera file {path}: {validation_line(exc)}") from None
    size = data.image
    try:
        camera = Camera(
            np.array(data.intrinsics.K),
            np.array(data.extrinsics.R),
            np.array(data.extrinsics.t),
            np.array(data.intrinsics.distortion),
            size.width_px if size else None,
            size.height_px if size else None,
        )
    except CalibrationError as exc:
        raise CalibrationError(f"camera file {path}: {exc}") from None
    return camera, data


def load_camera(
    path: Path, quarter_turns: int = 0, width_px: int | None = None, height_px: int | None = None
) -> Camera:
    """A camera from a `.krtd` or YAML file; image size from the file or the arguments, then
    the image rotated clockwise by `quarter_turns` quarter turns."""
    if path.suffix.lower() == ".krtd":
        camera = read_krtd(path, width_px, height_px)
    else:
        camera, _ = read_camera_yaml(path)
        if camera.width_px is None and width_px is not None:
            camera = Camera(camera.K, camera.R, camera.t, camera.distortion, width_px, height_px)
    return camera.rotated(quarter_turns) if quarter_turns % 4 else camera
