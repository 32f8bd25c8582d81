"""`traffic3d bench roadtrack`: RoadTrack's stopped-vehicle benchmark, every sequence a run.

Each sequence is an ordinary run in `OUT/runs/<seq>`: a timeline source at the benchmark's
10 fps, the `replay` detector on its det.txt (the benchmark's YOLO11m detections), and the run
template's tracker, projector (the camera's homography, written from cameras.json to
`OUT/cameras/<camera>.yaml`) and event plugins. The frames at which the run called a vehicle
stopped are those from each `vehicle_stationary` event's `confirmed_frame` (when it was first
reported) to its `end_frame`, with the track's box at each, under the stopped vehicle's identity
(`vehicle_track_id`: a vehicle whose track broke is one vehicle); they are scored with the benchmark's
protocol (`core/roadtrack/scoring.py`). Only what was known at a frame counts at that frame, so
the latency is the latency a live user would see.

Every miss and false positive is written to `OUT/errors.jsonl`, one a line with its sequence and
camera (`core/roadtrack/scoring.py` says what each holds), so that the errors can be read, and
looked at in their runs, without rerunning anything. `--sequences` runs only the sequences whose
names match a pattern (`'*_K295_*'`, one camera; `'04-23_*'`, one day), to look at a few again.

Besides the protocol, the recall of every confirmed track against the ground-truth vehicles at
event-IoU thresholds 0-0.3 (as Table I of Yu et al.) measures the tracker alone.
"""

import argparse
import fnmatch
import json
import os
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc

from traffic3d.core.actev.names import STATIONARY, STATIONARY_VEHICLE
from traffic3d.core.bench import add_dataset, add_template
from traffic3d.core.errors import ConfigError, FormatError
from traffic3d.core.formats.homography_yaml import write_homography_file
from traffic3d.core.roadtrack.files import Sequence, discover, last_frame, read_cameras, read_ground_truth
from traffic3d.core.roadtrack.scoring import SequenceScore, matched_event_ious, recall_at, score_sequence
from traffic3d.core.runtime.config import apply_overrides, read_yaml, validate_config
from traffic3d.core.runtime.eventlog import read_records, read_table
from traffic3d.core.runtime.runner import run
from traffic3d.schemas import Event, Track, TrackState

FPS = 10.0  # every RoadTrack sequence (the published code assumes it; the one video agrees)
WIDTH_PX, HEIGHT_PX = 640, 540  # every RoadTrack camera (the video; no detection lies outside it)
ANCHOR = {
    "method": "RoadTrack (published)",
    "precision": 0.946,
    "recall": 0.980,
    "f1": 0.962,
    "latency_frames": 31.2,
}


def sequence_config(
    seq: Sequence, template: dict[str, Any], cameras: Path, out: Path, overrides: list[str]
) -> dict:
    """The run config of one RoadTrack sequence: a timeline of its frames, its detections replayed, its
    camera's homography, and the template's tracker and events."""
    frames = max(last_frame(seq.detections), last_frame(seq.ground_truth) if seq.positive else -1) + 1
    run_template = json.loads(json.dumps(template.get("run", {})))
    detector = run_template.pop("detector", {})
    if detector.get("plugin", "replay") != "replay":
        raise ConfigError(f"run.detector.plugin: {detector['plugin']!r}: RoadTrack gives detections (replay)")
    replay = detector.get("replay", {})
    config = {
        "source": {
            "kind": "timeline",
            "name": seq.name,
            "frames": frames,
            "fps": FPS,
            "width_px": WIDTH_PX,
            "height_px": HEIGHT_PX,
        },
        **run_template,
        # the sequence's detections, with the template's replay settings (a score floor)
        "detector": {"plugin": "replay", "replay": {**replay, "path": str(seq.detections), "format": "mot"}},
        "output": {"dir": str(out / "runs" / seq.name), "batch_frames": 1000},
    }
    projector = config.setdefault("projector", {"plugin": "homography"})
    if projector.get("plugin") == "homography":
        projector.setdefault("homography", {})["homography"] = str(cameras / f"{seq.camera}.yaml")
    return apply_overrides(config, overrides)


def stopped_reports(
    run_dir: Path, all_tracks: bool = True
) -> tuple[dict[int, dict[int, tuple]], dict[int, dict[int, tuple]]]:
    """(the boxes the run reported as stopped, every confirmed track's boxes), identity -> frame -> box.
    The tracks log is read as columns: it holds every box of every track. Without `all_tracks`
    (a sequence with no ground truth to measure the tracks against), only the stopped ones'
    boxes are gathered, and the second mapping is empty."""
    events = [
        e
        for e in read_records(run_dir / "events.arrow", Event)
        if e.event_type == STATIONARY and not e.ongoing
    ]
    table = read_table(run_dir / "tracks.arrow", Track)
    if not all_tracks:
        named = pa.array(sorted({e.track_ids[0] for e in events}), pa.int64())
        table = table.filter(pc.is_in(table.column("track_id"), value_set=named))
    frames = table.column("frame").to_numpy()
    ids = table.column("track_id").to_numpy()
    boxes = table.column("box_px").combine_chunks().flatten().to_numpy().reshape(-1, 4)
    confirmed = table.column("state").to_numpy(zero_copy_only=False) == TrackState.CONFIRMED.value
    everything: dict[int, dict[int, tuple]] = defaultdict(dict)
    tracks: dict[int, dict[int, tuple]] = defaultdict(dict)
    for track_id, frame, box, kept in zip(
        ids.tolist(), frames.tolist(), map(tuple, boxes.tolist()), confirmed.tolist(), strict=True
    ):
        everything[track_id][frame] = box
        if kept and all_tracks:
            tracks[track_id][frame] = box
    reported: dict[int, dict[int, tuple]] = defaultdict(dict)
    for event in events:
        track_id = event.track_ids[0]
        vehicle = int(event.attributes.get(STATIONARY_VEHICLE, track_id))  # one identity per stopped vehicle
        first = int(event.attributes["confirmed_frame"])
        for frame in range(first, event.end_frame + 1):
            if (seen := everything[track_id].get(frame)) is not None:
                reported[vehicle][frame] = seen
    return dict(reported), dict(tracks)


def _run_sequence(job: tuple[dict, str | None]) -> dict:
    config, truth_file = job
    loaded = validate_config(config, f"bench roadtrack ({config['source']['name']})", Path.cwd())
    run_dir = Path(config["output"]["dir"])
    start = time.perf_counter()
    manifest = run(loaded, run_dir, force=True)
    seconds = time.perf_counter() - start
    truth = read_ground_truth(Path(truth_file)) if truth_file else {}
    reported, tracks = stopped_reports(run_dir, all_tracks=bool(truth))
    score = score_sequence(truth, reported)
    return {
        "score": score.__dict__,
        "event_ious": matched_event_ious(truth, tracks),
        "seconds": seconds,
        "frames": manifest.frames,
    }


def bench_roadtrack(
    data: Path,
    out: Path,
    config_path: Path,
    overrides: list[str],
    workers: int = 2,
    pattern: str = "*",
) -> dict:
    """`traffic3d bench roadtrack`: every sequence matching `pattern` through the chain on `workers`
    processes, scored with the benchmark's protocol; writes `out/roadtrack.json` and `out/errors.jsonl`."""
    start = time.perf_counter()
    data, out = data.resolve(), out.resolve()
    template = read_yaml(config_path)
    unknown = set(template) - {"run"}
    if unknown:
        raise ConfigError(f"{config_path}: {sorted(unknown)[0]}: unknown key (known: run)")
    sequences = [s for s in discover(data) if fnmatch.fnmatchcase(s.name, pattern)]
    if not sequences:
        raise ConfigError(f"--sequences {pattern!r}: no sequence of {data} has a name that matches")
    cameras = out / "cameras"
    cameras.mkdir(parents=True, exist_ok=True)
    for camera, content in read_cameras(data / "cameras.json", WIDTH_PX, HEIGHT_PX).items():
        write_homography_file(cameras / f"{camera}.yaml", content)
    missing = sorted({s.camera for s in sequences} - {p.stem for p in cameras.glob("*.yaml")})
    if missing:
        raise FormatError(f"{data / 'cameras.json'} has no camera {missing[0]}")
    jobs = [
        (sequence_config(s, template, cameras, out, overrides), str(s.ground_truth) if s.positive else None)
        for s in sequences
    ]
    validate_config(jobs[0][0], str(config_path), config_path.parent)  # fail fast on a bad template
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(_run_sequence, jobs, chunksize=4))
    total = SequenceScore()
    per_camera: dict[str, SequenceScore] = defaultdict(SequenceScore)
    ious: list[float] = []
    frames = 0
    run_seconds = 0.0
    errors = []
    for seq, result in zip(sequences, results, strict=True):
        score = SequenceScore(**result["score"])
        errors += [{"sequence": seq.name, "camera": seq.camera, **e} for e in score.errors]
        total.add(score)
        per_camera[seq.camera].add(score)
        ious += result["event_ious"]
        frames += result["frames"]
        run_seconds += result["seconds"]
    seconds = time.perf_counter() - start
    summary = {
        "sequences": len(sequences),
        **total.summary(),
        "seconds": round(seconds, 1),
        "frames": frames,
        "frames_per_s": round(frames / seconds, 1),
        "run_seconds_summed_over_workers": round(run_seconds, 1),
        "per_camera": {k: {**v.summary()} for k, v in sorted(per_camera.items())},
        "track_recall_at_event_iou": recall_at(ious),
        "stopped_vehicles": len(ious),
        "anchor": ANCHOR,
        "errors_file": str(out / "errors.jsonl"),
        "config": str(config_path),
        "overrides": overrides,
        "sequences_pattern": pattern,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "errors.jsonl").write_text("".join(json.dumps(e) + "\n" for e in errors))
    (out / "roadtrack.json").write_text(json.dumps(summary, indent=2))
    return summary


HELP = "RoadTrack's stopped-vehicle benchmark on its detections, scored"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench roadtrack`."""
    add_dataset(parser, "data", "roadtrack")
    parser.add_argument("-o", "--output", type=Path, required=True)
    add_template(parser, "roadtrack.yaml")
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="sequences run in this many processes (default: one a core)",
    )
    parser.add_argument(
        "--sequences",
        default="*",
        metavar="PATTERN",
        help="only the sequences whose names match this shell pattern (e.g. '*_K295_*')",
    )


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench roadtrack` with the parsed arguments; returns the exit code."""
    result = bench_roadtrack(
        args.data, args.output, args.config, args.overrides, args.workers, args.sequences
    )
    print(json.dumps(result, indent=2))
    return 0
