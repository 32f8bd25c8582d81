"""A labelling session of `traffic3d calibrate LINES.yaml --label --frame IMG -o CAMERA.yaml`:
one frame, the lines file (or points file) being labelled on it, and the camera it gives.

The page (`core/serve/labeller_app.py`) sends the whole file as it stands after each click;
`solve` validates it as `traffic3d calibrate` would (the same models, the same one-line
errors), calibrates, and draws the `--show` overlay: the metre grid over the near road, the
horizon, each segment with its residual. A file with `road_points` is the four-point mode: a
homography (or, with `write: camera`, a camera) drawn as its grid with each point's residual.
`save` writes the file and what it gives to `-o`. The file is written as YAML without its
comments, so the first save of a session keeps the file it replaces beside it as
`LINES.yaml.bak`. `edges` gives the frame's long smooth edges (`edge_chains.py`), traced once,
for the page's `edge` tool: one click makes one a `straight` polyline of the lens fit.
"""

import shutil
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from traffic3d.core.calibration.edge_chains import edge_chains
from traffic3d.core.calibration.from_lines import calibrate
from traffic3d.core.calibration.lines_file import LinesFile, parse_lines, read_calibration_yaml
from traffic3d.core.calibration.overlay import draw_solved
from traffic3d.core.calibration.road_points import (
    PointsFile,
    calibrate_points,
    is_points_file,
    parse_points,
    write_points_result,
)
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.homography import Homography

JPEG_QUALITY = 90


class LabelSession:
    """The frame, where the lines file and the camera go, and the overlay's range."""

    def __init__(
        self,
        frame: np.ndarray,
        lines_path: Path,
        camera_path: Path,
        frame_source: str,
        range_m: float,
        along: list[list[float]] | None = None,
    ):
        """`along`: segments a new file starts with (the traffic's lines, `--auto`)."""
        self.frame = frame
        self.along = along or []
        self.lines_path = lines_path
        self.camera_path = camera_path
        self.frame_source = frame_source
        self.range_m = range_m
        self._edges: list[list[list[float]]] | None = None
        self.backed_up = False
        for path, what in ((lines_path, "the lines file"), (camera_path, "the camera")):
            if not path.parent.is_dir():
                raise ConfigError(f"{path}: no folder {path.parent} to save {what} in")
        self.initial = self._initial()

    @property
    def size(self) -> tuple[int, int]:
        """The frame's (width, height) in pixels."""
        h, w = self.frame.shape[:2]
        return w, h

    def _initial(self) -> dict[str, Any]:
        """The lines file as it is on disk (checked against the frame), or an empty one."""
        w, h = self.size
        if not self.lines_path.exists():
            return {"image": {"width_px": w, "height_px": h}, "along": list(self.along), "across": []}
        raw = read_calibration_yaml(self.lines_path)
        parsed = _parse(raw, self.lines_path)
        if (parsed.image.width_px, parsed.image.height_px) != (w, h):
            raise ConfigError(
                f"--label {self.lines_path}: labelled on a {parsed.image.width_px}x{parsed.image.height_px} "
                f"image, but the frame {self.frame_source} is {w}x{h}"
            )
        return raw

    def edges(self) -> list[list[list[float]]]:
        """The frame's long smooth edges as polylines of pixels (to 0.1 px), longest first;
        traced at the first call."""
        if self._edges is None:
            self._edges = [np.round(chain, 1).tolist() for chain in edge_chains(self.frame)]
        return self._edges

    def frame_jpeg(self) -> bytes:
        """The frame being labelled, as JPEG."""
        return _jpeg(self.frame)

    def solve(self, raw: Any) -> tuple[Camera | Homography, dict, bytes]:
        """The camera (or the four points' homography) the file gives, its report, and the
        overlay over the frame (JPEG); a ConfigError or CalibrationError in one line when it
        gives none."""
        parsed, result, report = self._solved(raw)
        return result, report, _jpeg(draw_solved(parsed, result, report, self.frame, self.range_m))

    def _solved(self, raw: Any) -> tuple[LinesFile | PointsFile, Camera | Homography, dict]:
        parsed = _parse(raw, self.lines_path)
        w, h = self.size
        if (parsed.image.width_px, parsed.image.height_px) != (w, h):
            raise ConfigError(f"{self.lines_path}: image: the frame is {w}x{h}")
        result, report = calibrate_points(parsed) if isinstance(parsed, PointsFile) else calibrate(parsed)
        return parsed, result, report

    def save(self, raw: Any) -> dict[str, str]:
        """Both files, once the file calibrates: the file itself (the one it replaces kept as
        `.bak` at the first save) and what it gives (the camera, or the homography)."""
        parsed, result, _ = self._solved(raw)
        try:
            return self._write(raw, result, parsed)
        except OSError as exc:  # the disk full, the folder gone or read-only since the start
            raise ConfigError(f"{exc.filename or self.lines_path}: {exc.strerror}") from None

    def _write(self, raw: Any, result: Camera | Homography, parsed: LinesFile | PointsFile) -> dict[str, str]:
        if self.lines_path.exists() and not self.backed_up:
            shutil.copyfile(self.lines_path, _backup(self.lines_path))
            self.backed_up = True
        data = {**raw, "source": {**(raw.get("source") or {}), "frame": self.frame_source}}
        self.lines_path.write_text(yaml.safe_dump(data, sort_keys=False))
        if isinstance(parsed, PointsFile):
            write_points_result(self.camera_path, result, parsed, str(self.lines_path))
        else:
            assert isinstance(result, Camera)
            write_camera_yaml(
                self.camera_path, result, "vanishing_points", source=str(self.lines_path), notes=parsed.note
            )
        saved = {"lines": str(self.lines_path), "camera": str(self.camera_path)}
        if self.backed_up:
            saved["backup"] = str(_backup(self.lines_path))
        return saved


def _parse(raw: Any, path: Path) -> LinesFile | PointsFile:
    """A lines file, or a points file where it has `road_points`."""
    return parse_points(raw, path) if is_points_file(raw) else parse_lines(raw, path)


def _backup(path: Path) -> Path:
    return path.with_name(path.name + ".bak")


def _jpeg(image: np.ndarray) -> bytes:
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise ValueError("the frame cannot be encoded as JPEG")
    return data.tobytes()


def road_mapping(result: Camera | Homography, image_px: list[float] | None = None) -> dict:
    """What the page needs to read road coordinates under the pointer: a camera's K, R, centre
    and lens (OpenCV's k1 k2 p1 p2 k3, which the page undoes by OpenCV's fixed-point iteration),
    or a homography with the sign its third coordinate has on the road (that of a point known
    to lie there)."""
    if isinstance(result, Camera):
        return {
            "kind": "camera",
            "K": result.K.tolist(),
            "R": result.R.tolist(),
            "centre_m": result.centre_m.tolist(),
            "distortion": [float(v) for v in result.distortion],
        }
    matrix = result.matrix
    on_road = np.array([*(image_px or [0.0, 0.0]), 1.0])
    sign = float(np.sign(matrix[2] @ on_road) or 1.0)
    return {"kind": "homography", "matrix": matrix.tolist(), "units_per_m": result.units_per_m, "sign": sign}
