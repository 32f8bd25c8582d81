"""`traffic3d calibrate LINES.yaml --label --frame IMG|VIDEO|URL -o CAMERA.yaml [--auto
RUN_DIR|VIDEO|URL]`: the labelling page over one frame (`core/serve/labeller_app.py`, its
session `core/calibration/labelling.py`), a new file started, with `--auto`, from the lines
along the road that the traffic draws (`core/calibration/road_lines_from_traffic.py`).
"""

import tempfile
from pathlib import Path

import numpy as np

from traffic3d.core.calibration.labelling import LabelSession
from traffic3d.core.calibration.road_lines_from_traffic import along_from_traffic
from traffic3d.core.errors import ConfigError
from traffic3d.core.sources.pictures import run_picture
from traffic3d.core.sources.still import frame_name, is_stream, read_frame, require_size
from traffic3d.core.tools.calibrate import track_video
from traffic3d.core.tools.run_tracks import run_trajectories


def run_label(
    lines_path: Path,
    out: Path,
    frame: str | Path | None,
    frame_index: int,
    show_range_m: float,
    host: str,
    port: int,
    token: str | None,
    frame_median: int = 0,
    traffic: Path | None = None,
    minutes: float = 5.0,
) -> None:
    """`traffic3d calibrate LINES.yaml --label --frame IMG -o CAMERA.yaml`: the labelling page
    over the frame until Ctrl-C (`core/serve/labeller_app.py`); with `traffic` (a run
    directory or a video), a new file starts with the lines along the road its traffic draws."""
    from traffic3d.core.serve.extra import require_serve_extra

    require_serve_extra("traffic3d calibrate --label")
    from traffic3d.core.serve.server import serve_labeller

    session = label_session(lines_path, out, frame, frame_index, show_range_m, frame_median, traffic, minutes)
    serve_labeller(session, host, port, token)


def label_session(
    lines_path: Path,
    out: Path,
    frame: str | Path | None,
    frame_index: int,
    show_range_m: float,
    frame_median: int = 0,
    traffic: str | Path | None = None,
    minutes: float = 5.0,
) -> LabelSession:
    """The session `run_label` serves: the frame (given, else the traffic's video, else the
    run's first frame) and, from the traffic, the lines a new file starts with."""
    if traffic is None:
        if frame is None:
            raise ConfigError("calibrate --label needs --frame IMG (or --auto RUN_DIR|VIDEO|URL)")
        image = read_frame(frame, frame_index, frame_median)
        return LabelSession(
            image, lines_path, out, frame_name(frame, frame_index, frame_median), show_range_m
        )
    if lines_path.exists():
        raise ConfigError(
            f"calibrate --label --auto: {lines_path} exists; the traffic labels a new file only "
            "(leave out --auto to edit this one)"
        )
    run_dir = None if is_stream(traffic) or not Path(traffic).is_dir() else Path(traffic)
    if frame is None and run_dir is None:
        frame = traffic  # the video, or the stream, the traffic comes from
    if frame is not None:
        image = read_frame(frame, frame_index, frame_median)
        source = frame_name(frame, frame_index, frame_median)
    elif run_dir is not None and (first := run_picture(run_dir)) is not None:
        image, source = first, f"{traffic} (its first frame)"
    else:
        raise ConfigError(
            f"calibrate --label --auto {traffic}: the run's video cannot be read; give --frame IMG"
        )
    if run_dir is not None:
        along = _along(run_dir, minutes, image, source)
    else:
        with tempfile.TemporaryDirectory(prefix="traffic3d-label-") as folder:
            along = _along(track_video(traffic, minutes, Path(folder) / "run"), minutes, image, source)
    return LabelSession(image, lines_path, out, source, show_range_m, along)


def _along(run_dir: Path, minutes: float, image: np.ndarray, source: str) -> list[list[float]]:
    """The lines along the road a new file starts with: the run's traffic, and the frame's road
    lines that agree with it."""
    trajectories, width, height, _ = run_trajectories(run_dir, minutes)
    require_size(image, width, height, source, "the traffic's video")
    return along_from_traffic(trajectories, width, height, image)
