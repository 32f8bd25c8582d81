"""The trajectories of a run directory's tracks, for `traffic3d calibrate --auto RUN_DIR`: each
confirmed track's box bottom centre (where the vehicle meets the road) and box per frame, over
the first minutes of the run (its first picture, for the edges, is `core/sources/pictures.py`'s
`run_picture`)."""

from collections import defaultdict
from pathlib import Path

from traffic3d.core.calibration.from_traffic import Trajectory, trajectory_of_boxes
from traffic3d.core.errors import ConfigError
from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.run_logs import read_log_window
from traffic3d.core.runtime.stages import TRACKER
from traffic3d.schemas import Track, TrackState
from traffic3d.schemas.arrow import from_table


def run_trajectories(run_dir: Path, minutes: float) -> tuple[list[Trajectory], int, int, float]:
    """(trajectories, width, height, seconds covered) of the run's first `minutes`."""
    manifest = read_manifest(run_dir)
    if manifest.source is None:
        raise ConfigError(f"{run_dir}: the run records no source (its image size and frame rate are unknown)")
    last = int(minutes * 60 * manifest.source.fps)
    rows: dict[int, list[tuple[int, float, float, float, float]]] = defaultdict(list)
    for track in from_table(Track, read_log_window(run_dir, TRACKER.log, Track, manifest, 0, last + 1)):
        if track.state == TrackState.CONFIRMED:
            rows[track.track_id].append((track.frame, *track.box_px))
    trajectories = [trajectory_of_boxes(track_id, boxes) for track_id, boxes in sorted(rows.items())]
    seconds = min(manifest.frames, last + 1) / manifest.source.fps
    return trajectories, manifest.source.width_px, manifest.source.height_px, seconds
