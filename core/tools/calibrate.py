"""`traffic3d calibrate LINES.yaml -o CAMERA.yaml`: a camera from hand-labelled line segments
(the file is described in `core/calibration/lines_file.py`, the solution in
`core/calibration/from_lines.py`). It prints each segment's residual angle, the angle each
segment makes on the road with its axis once back-projected (a horizontal line keeps its
direction whatever its height), each known distance's residual and the checks.
`--frame IMG --show OUT.png` draws the road grid and the segments over a frame.
"""

from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.calibration.from_lines import calibrate
from traffic3d.core.calibration.lines_file import read_lines
from traffic3d.core.calibration.overlay import draw_overlay
from traffic3d.core.errors import ConfigError, SourceError
from traffic3d.core.formats.camera_yaml import write_camera_yaml


def read_frame(path: Path, index: int) -> np.ndarray:
    if not path.is_file():
        raise SourceError(f"frame source {path} does not exist")
    image = cv2.imread(str(path)) if path.suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp") else None
    if image is None:
        capture = cv2.VideoCapture(str(path))
        capture.set(cv2.CAP_PROP_POS_FRAMES, index)
        ok, image = capture.read()
        capture.release()
        if not ok:
            raise SourceError(f"{path}: frame {index} cannot be decoded")
    return image


def run_calibrate(
    lines_path: Path,
    out: Path,
    frame: Path | None,
    frame_index: int,
    show: Path | None,
    show_range_m: float = 60.0,
) -> dict:
    lines = read_lines(lines_path)
    camera, report = calibrate(lines)
    write_camera_yaml(out, camera, "vanishing_points", source=str(lines_path), notes=lines.note)
    if show is not None:
        if frame is None:
            raise ConfigError("--show needs --frame (an image, or a video with --frame-index)")
        cv2.imwrite(
            str(show), draw_overlay(camera, read_frame(frame, frame_index), lines, report, show_range_m)
        )
    return report
