"""`traffic3d calibrate LINES.yaml -o CAMERA.yaml`: a camera from hand-labelled line segments
(the file is described in `core/calibration/lines_file.py`, the solution in
`core/calibration/from_lines.py`). It prints each segment's residual angle, the angle each
segment makes on the road with its axis once back-projected (a horizontal line keeps its
direction whatever its height), each known distance's residual and the checks.
`--frame IMG --show OUT.png` draws the road grid and the segments over a frame.

A file with `road_points` (image points with known road coordinates) is the four-point mode
(`core/calibration/road_points.py`): it writes a homography file, or a camera.

`traffic3d calibrate --auto RUN_DIR|VIDEO|URL -o CAMERA.yaml` calibrates from the run's tracks
instead (`core/calibration/from_traffic.py`), with the edges of a frame when there is one; a
video is first tracked over its first `--minutes`, a live stream over its next.

`--label`, the labelling page, is `core/tools/label.py`.
"""

import tempfile
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.calibration.from_lines import calibrate
from traffic3d.core.calibration.from_traffic import LANE_WIDTH_M, calibrate_from_traffic, motion_segment
from traffic3d.core.calibration.known_distance_argument import parse_known
from traffic3d.core.calibration.lines_file import LinesFile, parse_lines, read_calibration_yaml
from traffic3d.core.calibration.overlay import draw_overlay, draw_solved
from traffic3d.core.calibration.road_points import (
    PointsFile,
    calibrate_points,
    is_points_file,
    parse_points,
    write_points_result,
)
from traffic3d.core.calibration.vehicle_size import CAR_WIDTH_M
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.runner import run
from traffic3d.core.sources.pictures import run_picture
from traffic3d.core.sources.still import is_stream, read_frame, require_size
from traffic3d.core.tools.run_tracks import run_trajectories


def run_calibrate(
    lines_path: Path,
    out: Path,
    frame: str | Path | None,
    frame_index: int,
    show: Path | None,
    show_range_m: float = 60.0,
    frame_median: int = 0,
) -> dict:
    """`traffic3d calibrate LINES.yaml`: calibrate a lines or points file, write the camera (or homography),
    print the report, and with `show` draw the overlay on the frame."""
    if show is not None and frame is None:
        raise ConfigError("--show needs --frame (an image, or a video with --frame-index)")
    raw = read_calibration_yaml(lines_path)
    parsed: LinesFile | PointsFile = (
        parse_points(raw, lines_path) if is_points_file(raw) else parse_lines(raw, lines_path)
    )
    image = None
    if show is not None and frame is not None:  # checked before anything is written
        image = read_frame(frame, frame_index, frame_median)
        size = parsed.image
        require_size(image, size.width_px, size.height_px, frame, f"{lines_path}'s image")
    if isinstance(parsed, PointsFile):
        result, report = calibrate_points(parsed)
        write_points_result(out, result, parsed, str(lines_path))
    else:
        result, report = calibrate(parsed)
        write_camera_yaml(out, result, "vanishing_points", source=str(lines_path), notes=parsed.note)
    if show is not None and image is not None:
        _write_image(show, draw_solved(parsed, result, report, image, show_range_m))
    return report


def _write_image(path: Path, image: np.ndarray) -> None:
    if not cv2.imwrite(str(path), image):
        raise ConfigError(f"--show: {path} cannot be written (folder missing, or not .png/.jpg?)")


def track_video(video: str | Path, minutes: float, run_dir: Path) -> Path:
    """A short run of a video's first minutes (or a live stream's next), for its tracks: bgsub,
    the IoU tracker, and a projector that waits for a camera it is never given (`camera: auto`
    that never calibrates)."""
    if is_stream(video):
        source: dict = {"kind": "url", "url": str(video), "seconds": minutes * 60}
    elif Path(video).is_file():
        source = {"kind": "video", "path": str(Path(video).resolve()), "seconds": minutes * 60}
    else:
        raise ConfigError(f"calibrate --auto {video}: neither a run directory, a video file nor a stream URL")
    config = {
        "source": source,
        "detector": {"plugin": "bgsub"},
        "tracker": {"plugin": "iou"},
        "projector": {
            "plugin": "ground",
            "ground": {"camera": "auto", "auto_minutes": 1e9, "auto_at_end": False},
        },
        "output": {"dir": str(run_dir)},
    }
    run(validate_config(config, f"calibrate --auto {video}", Path.cwd()), run_dir, quiet=True)
    return run_dir


def run_calibrate_auto(
    run_dir: str | Path,
    out: Path,
    frame: str | Path | None,
    frame_index: int,
    show: Path | None,
    minutes: float = 5.0,
    level: bool = False,
    known: Sequence[str] = (),
    lane_width_m: float = LANE_WIDTH_M,
    show_range_m: float = 60.0,
    fleet_width_m: float = CAR_WIDTH_M,
    fit_lens: bool = True,
    frame_median: int = 0,
) -> dict:
    """`calibrate --auto RUN_DIR`: a camera from the run's tracks (and a frame's edges: the
    given one, else the run video's first). Given a video instead, its first `minutes` are run
    through bgsub and the IoU tracker first, in a temporary run. Without `fit_lens` the lens is
    taken as free of distortion."""
    if is_stream(run_dir) or not Path(run_dir).is_dir():
        with tempfile.TemporaryDirectory(prefix="traffic3d-calibrate-") as folder:
            tracks = track_video(run_dir, minutes, Path(folder) / "run")
            if frame is None and is_stream(run_dir):
                frame = run_dir  # a stream's frame for its edges: the next one it gives
            return run_calibrate_auto(
                tracks,
                out,
                frame,
                frame_index,
                show,
                minutes,
                level,
                known,
                lane_width_m,
                show_range_m,
                fleet_width_m=fleet_width_m,
                fit_lens=fit_lens,
                frame_median=frame_median,
            )
    run_dir = Path(run_dir)
    trajectories, width, height, seconds = run_trajectories(run_dir, minutes)
    image = read_frame(frame, frame_index, frame_median) if frame is not None else run_picture(run_dir)
    if image is not None and frame is not None:
        require_size(image, width, height, frame, "the traffic's video")
    distances = [parse_known(k) for k in known]
    camera, report = calibrate_from_traffic(
        trajectories,
        width,
        height,
        image,
        distances,
        lane_width_m,
        level=level,
        fleet_width_m=fleet_width_m,
        fit_lens=fit_lens,
    )
    report["seconds_of_traffic"] = round(seconds, 1)
    write_camera_yaml(
        out,
        camera,
        "vanishing_points",
        source=str(run_dir),
        notes=f"calibrated from traffic: {report['scale_from']}",
    )
    if show is not None:
        if image is None:
            raise ConfigError("--show needs --frame (the run's source is not a readable video file)")
        diagonal = float(np.hypot(width, height))
        segs = [s.tolist() for t in trajectories if (s := motion_segment(t, diagonal)) is not None]
        points = [p for d in distances for p in (d.a_px, d.b_px)]
        _write_image(show, draw_overlay(camera, image, {"trajectories": segs}, points, report, show_range_m))
    return report
