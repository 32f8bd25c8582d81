"""`traffic3d bench clips`: the real straight-road clips end to end, as negative tests.

Each clip of `CLIPS` runs through its shipped config (bgsub, Deep SORT, its hand calibration,
the event rules), or, with `--detector yolox`, the same with the YOLOX network detecting. On these straight roads every turn is a false alarm, and so is every
collision; starts and stops are counted too. Speeds are summarised over the valid ground states.

A speed that looks wrong can come from the calibration or from the clip's time base, so a
second speed is measured without the calibration: the frames a vehicle's box bottom takes from
one image row to another, the rows being the two ends of the calibration's own scale marking
(a known distance along the road, `scale` in the lines file). If both speeds agree, the
geometry is consistent and the doubt is about the frame rate the clip is tagged with. A clip
calibrated from four points of its markings (the city street) has no such second measure: its
markings are its calibration.
"""

import argparse
import json
import time
from collections import Counter, defaultdict
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from traffic3d.core.actev.names import COLLISION, TURNS_LEFT, TURNS_RIGHT, U_TURN
from traffic3d.core.bench import add_configs, add_shared
from traffic3d.core.errors import FormatError
from traffic3d.core.runtime.config import apply_overrides, read_yaml, validate_config
from traffic3d.core.runtime.eventlog import read_records, read_table
from traffic3d.core.runtime.manifest import Manifest
from traffic3d.core.runtime.runner import run
from traffic3d.schemas import Event, GroundState, Track, TrackState


@dataclass(frozen=True)
class Clip:
    """One of the real clips: its run config, its video in the shared folder, and its hand calibration's lines
    file."""

    name: str
    config: str  # relative to the repository's configs/
    video: str  # relative to shared/data/videos/
    lines: str | None  # the calibration's lines file, relative to configs/; None: four points


CLIPS = (
    Clip(
        "motorway-cctv", "motorway-cctv.yaml", "motorway_cctv_320x240.avi", "cameras/motorway-cctv-lines.yaml"
    ),
    Clip("cdnet-highway", "cdnet-highway.yaml", "cdnet2014_highway.avi", "cameras/cdnet-highway-lines.yaml"),
    Clip("street-overhead", "street-overhead.yaml", "street_overhead_traffic.mp4", None),
    Clip("intel-parking", "intel-parking.yaml", "intel_car-detection.mp4", None),
)
FALSE_ON_A_STRAIGHT_ROAD = (TURNS_LEFT, TURNS_RIGHT, U_TURN, COLLISION)


def run_clip(
    clip: Clip, configs: Path, shared: Path, run_dir: Path, detector: dict | None = None
) -> tuple[Manifest, float]:
    """A clip through its shipped config, as a user runs it (with `detector` in place of the
    config's, if given); its manifest and wall seconds."""
    path = configs / clip.config
    raw = apply_overrides(
        read_yaml(path),
        [
            f"source.path={(shared / 'data' / 'videos' / clip.video).resolve()}",
            f"output.dir={run_dir.resolve()}",
        ],
    )
    if detector is not None:
        raw["detector"] = detector
    loaded = validate_config(raw, str(path), path.resolve().parent)
    start = time.perf_counter()
    manifest = run(loaded, run_dir, force=True, quiet=True)
    return manifest, time.perf_counter() - start


def bench_clips(
    configs: Path,
    shared: Path,
    out: Path,
    detector: str = "config",
    model: Path | None = None,
    names: Collection[str] | None = None,
) -> dict:
    """Every clip (or those `names`d) through its config, or with `detector: yolox` through the
    YOLOX network (`model`, else the shared folder's yolox-nano, else the models directory's) in
    place of its detector."""
    shared_model = shared / "models" / "yolox_nano" / "yolox_nano.onnx"
    model = model or (shared_model if shared_model.is_file() else None)
    chosen = {"plugin": "yolox", "yolox": {"model": str(model.resolve())} if model else {}}
    clips: dict[str, dict] = {}
    result = {"clips": clips, "detector": detector}
    for clip in CLIPS:
        if names is not None and clip.name not in names:
            continue
        run_dir = out / "runs" / clip.name
        manifest, seconds = run_clip(clip, configs, shared, run_dir, chosen if detector == "yolox" else None)
        if manifest.source is None:
            raise FormatError(f"{run_dir}: the clip's run names no source")
        fps = manifest.source.fps
        minutes = manifest.frames / fps / 60
        events = Counter(e.event_type for e in read_records(run_dir / "events.arrow", Event))
        false = sum(events[k] for k in FALSE_ON_A_STRAIGHT_ROAD)
        clips[clip.name] = {
            "frames": manifest.frames,
            "tagged_fps": fps,
            "minutes": round(minutes, 3),
            "chain_fps": round(manifest.frames / seconds, 1),
            "events": dict(events),
            "turn_and_collision_false_alarms_per_min": round(false / minutes, 2),
            "speed_kmh": _speeds(run_dir),
            "marking_speed_kmh": _marking_speed(run_dir, configs / clip.lines, fps) if clip.lines else None,
        }
    out.mkdir(parents=True, exist_ok=True)
    (out / "clips.json").write_text(json.dumps(result, indent=2))
    return result


def _speeds(run_dir: Path) -> dict:
    table = read_table(run_dir / "ground.arrow", GroundState)
    speeds = np.array([s for s in table.column("speed_mps").to_pylist() if s is not None]) * 3.6
    if not len(speeds):
        return {"states": 0}
    p10, p50, p90 = np.percentile(speeds, [10, 50, 90])
    return {"states": len(speeds), "p10": round(p10, 1), "median": round(p50, 1), "p90": round(p90, 1)}


def _marking_speed(run_dir: Path, lines_file: Path, fps: float) -> dict:
    """Speed from the frames box bottoms take between the scale marking's two image rows."""
    scale = read_yaml(lines_file)["scale"]
    (_, row_a), (_, row_b) = scale["points_px"]
    bottoms: dict[int, list[tuple[int, float]]] = defaultdict(list)
    for track in read_records(run_dir / "tracks.arrow", Track):
        if track.state is TrackState.CONFIRMED:
            bottoms[track.track_id].append((track.frame, track.box_px[3]))
    frames = []
    for samples in bottoms.values():
        f, v = np.array(sorted(samples), float).T
        a, b = _crossing(f, v, row_a), _crossing(f, v, row_b)
        if a is not None and b is not None and a != b:
            frames.append(abs(b - a))
    if not frames:
        return {"vehicles": 0}
    median_frames = float(np.median(frames))
    return {
        "vehicles": len(frames),
        "distance_m": scale["distance_m"],
        "rows_px": [row_a, row_b],
        "median_frames": round(median_frames, 1),
        "median_at_tagged_fps": round(scale["distance_m"] / (median_frames / fps) * 3.6, 1),
    }


def _crossing(frames: np.ndarray, rows: np.ndarray, row: float) -> float | None:
    """The (interpolated) frame at which a track's box bottom first crosses an image row."""
    side = np.sign(rows - row)
    changes = np.flatnonzero(np.diff(side) != 0)
    if not len(changes):
        return None
    i = changes[0]
    return float(frames[i] + (row - rows[i]) / (rows[i + 1] - rows[i]) * (frames[i + 1] - frames[i]))


HELP = "the real straight-road clips end to end: false alarms and speeds"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench clips`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    add_shared(parser)
    add_configs(parser)
    parser.add_argument(
        "--detector",
        choices=["config", "yolox"],
        default="config",
        help="config: each clip's own (bgsub); yolox: the YOLOX network instead",
    )
    parser.add_argument(
        "--model",
        type=Path,
        help="--detector yolox: the ONNX file (default: shared/models/yolox_nano, else the models directory's)",
    )


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench clips` with the parsed arguments; returns the exit code."""
    result = bench_clips(args.configs, args.shared, args.output, args.detector, args.model)
    print(json.dumps(result, indent=2))
    return 0
