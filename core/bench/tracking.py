"""`traffic3d bench tracking`: the `deepsort` and `iou` trackers side by side.

* synthetic: the synthetic world's intersection, tracked from its exact boxes, and from the
  boxes `bgsub` finds in its video; scored against the true tracks.
* MEVA: the annotated vehicle boxes of the DEV clips, degraded the way a detector degrades them:
  each box edge jittered by 3 % of the box size (Gaussian), 10 % of the boxes missed, and on
  average 0.2 false boxes a frame (car-sized, at random places); scored against the annotations.
* throughput: 40 boxes a frame moving at random, frames per second of each tracker alone, on one
  core: measured in a child process pinned to one CPU with single-threaded BLAS, the median of
  three passes.

MOTA, IDF1 and ID switches (per 100 true tracks) come from py-motmetrics (matches at IoU >= 0.5).
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from traffic3d.core.bench import shared_default
from traffic3d.core.bench.meva_clips import discover
from traffic3d.core.bench.one_core import on_one_core
from traffic3d.core.bench.one_stage import stage_chain, stage_step
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.kpf import read_geom, read_types
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.chain import Chain
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.runtime.stages import DETECTOR, TRACKER
from traffic3d.core.tracking.boxes import iou_matrix
from traffic3d.schemas import Detection, FrameMeta, Track, TrackState

JITTER = 0.03
MISS = 0.10
FALSE_PER_FRAME = 0.2


TRACKERS = ("deepsort", "iou")  # each with its default settings


def _tracker(name: str, fps: float, size: tuple[int, int]) -> Chain:
    return stage_chain(TRACKER, {name: {}}, StreamInfo("bench", fps, *size), "bench tracking")


def _motmetrics():
    """py-motmetrics, a benchmark-only dependency (the `bench` extra)."""
    try:
        import motmetrics
    except ImportError:
        raise ConfigError("bench tracking needs motmetrics: pip install -e '.[bench]'") from None
    return motmetrics


def evaluate(
    frames: list[tuple[list[int], np.ndarray, list[Detection]]],
    name: str,
    fps: float,
    size: tuple[int, int] = (1920, 1080),
) -> dict:
    """frames: (true ids, true boxes xyxy, detections) per frame; the metrics and fps of the
    tracker `name`."""
    mm = _motmetrics()
    tracker = _tracker(name, fps, size)
    acc = mm.MOTAccumulator(auto_id=True)
    seconds = 0.0
    true_ids: set[int] = set()
    for i, (ids, boxes, detections) in enumerate(frames):
        meta = FrameMeta(frame=i, source="bench", timestamp_s=i / fps, width_px=size[0], height_px=size[1])
        start = time.perf_counter()
        tracks = stage_step(tracker, meta, detections, Track)
        seconds += time.perf_counter() - start
        shown = [t for t in tracks if t.state is TrackState.CONFIRMED]
        # 1 - IoU, NaN below IoU 0.5 (motmetrics' own helper uses an API numpy 2 removed)
        iou = iou_matrix(np.asarray(boxes).reshape(-1, 4), np.array([t.box_px for t in shown]).reshape(-1, 4))
        distances = np.where(iou >= 0.5, 1.0 - iou, np.nan)
        acc.update(list(ids), [t.track_id for t in shown], distances)
        true_ids.update(ids)
    summary = mm.metrics.create().compute(acc, metrics=["mota", "idf1", "num_switches"], name="x")
    return {
        "mota": round(float(summary["mota"].iloc[0]), 4),
        "idf1": round(float(summary["idf1"].iloc[0]), 4),
        "id_switches": int(summary["num_switches"].iloc[0]),
        "id_switches_per_100_tracks": round(
            100 * float(summary["num_switches"].iloc[0]) / max(len(true_ids), 1), 2
        ),
        "true_tracks": len(true_ids),
        "frames": len(frames),
        "tracker_fps": round(len(frames) / seconds, 1) if seconds else None,
    }


def synthetic_frames(world: Path, detections_from: str) -> list:
    """Each frame of a synthetic world as (frame, detections, true tracks): detections from its truth, or from
    bgsub on its video."""
    truth_tracks = read_records(world / "truth" / "tracks.arrow", Track)
    by_frame: dict[int, list[Track]] = {}
    for t in truth_tracks:
        by_frame.setdefault(t.frame, []).append(t)
    if detections_from == "truth":
        dets = read_records(world / "truth" / "detections.arrow", Detection)
    else:
        dets = _bgsub_detections(world)
    det_by_frame: dict[int, list[Detection]] = {}
    for d in dets:
        det_by_frame.setdefault(d.frame, []).append(d)
    n = len(read_records(world / "truth" / "frames.arrow", FrameMeta))
    return [
        (
            [t.track_id for t in by_frame.get(f, [])],
            np.array([t.box_px for t in by_frame.get(f, [])]).reshape(-1, 4),
            det_by_frame.get(f, []),
        )
        for f in range(n)
    ]


def _bgsub_detections(world: Path) -> list[Detection]:
    import cv2

    capture = cv2.VideoCapture(str(world / "video.mp4"))
    w, h = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
    settings = {"bgsub": {"min_area_px": 400, "history": 300}}
    detector = stage_chain(DETECTOR, settings, StreamInfo("bench", 30, w, h), "bench tracking")
    out: list[Detection] = []
    i = 0
    while True:
        ok, image = capture.read()
        if not ok:
            return out
        meta = FrameMeta(frame=i, source="b", timestamp_s=i / 30, width_px=w, height_px=h)
        out += stage_step(detector, meta, image, Detection)
        i += 1


def meva_frames(data: Path, clips: int, seed: int = 5) -> list[list]:
    """Per clip, the frames spanned by its vehicle tracks, with degraded boxes as detections."""
    rng = np.random.default_rng(seed)
    out = []
    for clip in discover(data)[:clips]:
        types = read_types(clip.folder / "types.yml")
        tracks = [
            t.interpolated()
            for k, t in read_geom(clip.folder / "geom.yml").items()
            if types.get(k) == "vehicle"
        ]
        if not tracks:
            continue
        first = min(int(t.frames[0]) for t in tracks)
        last = max(int(t.frames[-1]) for t in tracks)
        frames = []
        index: dict[int, list] = {f: [] for f in range(first, last + 1)}
        for t in tracks:
            for f, box in zip(t.frames.tolist(), t.boxes, strict=True):
                index[f].append((t.track_id, box))
        for f in range(first, last + 1):
            ids = [i for i, _ in index[f]]
            boxes = np.array([b for _, b in index[f]]).reshape(-1, 4)
            dets = []
            for box in boxes:
                if rng.random() < MISS:
                    continue
                size = np.array([box[2] - box[0], box[3] - box[1]] * 2)
                noisy = box + rng.normal(0, JITTER, 4) * size
                x1, y1, x2, y2 = noisy
                if x2 - x1 > 1 and y2 - y1 > 1:
                    dets.append(
                        Detection(frame=f - first, box_px=(x1, y1, x2, y2), score=0.9, class_name="car")
                    )
            for _ in range(rng.poisson(FALSE_PER_FRAME)):
                x, y = rng.uniform([0, 200], [1800, 1000])
                dets.append(
                    Detection(frame=f - first, box_px=(x, y, x + 120, y + 80), score=0.5, class_name="car")
                )
            frames.append((ids, boxes, dets))
        out.append(frames)
    return out


def throughput(boxes_per_frame: int = 40, frames: int = 600, seed: int = 9) -> dict:
    """Frames a second of each tracker with `boxes_per_frame` boxes drifting across a 1080p frame."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform([0, 0], [1800, 1000], size=(boxes_per_frame, 2))
    vel = rng.normal(0, 3, size=(boxes_per_frame, 2))
    sequence = []
    for f in range(frames):
        pos += vel
        pos %= [1800, 1000]
        dets = [
            Detection(frame=f, box_px=(x, y, x + 60, y + 40), score=0.9, class_name="car") for x, y in pos
        ]
        sequence.append(dets)
    out = {}
    for name in TRACKERS:
        tracker = _tracker(name, 30, (1920, 1080))
        start = time.perf_counter()
        for f, dets in enumerate(sequence):
            tracker.step(
                FrameMeta(frame=f, source="b", timestamp_s=f / 30, width_px=1920, height_px=1080), dets
            )
        out[name] = round(frames / (time.perf_counter() - start), 1)
    return {"boxes_per_frame": boxes_per_frame, "fps": out}


def throughput_on_one_core(repeats: int = 3) -> dict:
    """`throughput` on one pinned core (`core/bench/one_core.py`), the median of `repeats` passes."""
    runs = on_one_core(throughput, repeats=repeats)
    fps = {name: float(np.median([r["fps"][name] for r in runs])) for name in runs[0]["fps"]}
    return {
        "boxes_per_frame": runs[0]["boxes_per_frame"],
        "fps": fps,
        "fps_runs": [r["fps"] for r in runs],
        "cores": 1,
    }


def bench_tracking(meva: Path, out: Path, clips: int = 20) -> dict:
    """`traffic3d bench tracking`: IDF1 and MOTA on the synthetic world, ID switches on degraded MEVA clips,
    and each tracker's throughput."""
    from traffic3d.core.synth.world import synthesize

    start = time.perf_counter()
    result: dict = {
        "degradation": {
            "jitter_of_box_size": JITTER,
            "missed": MISS,
            "false_boxes_per_frame": FALSE_PER_FRAME,
        }
    }
    with tempfile.TemporaryDirectory() as tmp:
        world = Path(tmp) / "world"
        synthesize("intersection", world, (960, 540))
        for source in ("truth", "bgsub"):
            frames = synthetic_frames(world, source)
            result[f"synthetic_{source}_boxes"] = {
                name: evaluate(frames, name, 30, (960, 540)) for name in TRACKERS
            }
    clips_frames = meva_frames(meva.resolve(), clips)
    result["meva_degraded"] = {"clips": len(clips_frames)}
    for name in TRACKERS:
        per_clip = [evaluate(frames, name, 30) for frames in clips_frames]
        tracks = sum(p["true_tracks"] for p in per_clip)
        switches = sum(p["id_switches"] for p in per_clip)
        result["meva_degraded"][name] = {
            "mota_mean_over_clips": round(float(np.mean([p["mota"] for p in per_clip])), 4),
            "idf1_mean_over_clips": round(float(np.mean([p["idf1"] for p in per_clip])), 4),
            "id_switches": switches,
            "true_tracks": tracks,
            "id_switches_per_100_tracks": round(100 * switches / max(tracks, 1), 2),
        }
    result["throughput_40_boxes"] = throughput_on_one_core()
    result["seconds"] = round(time.perf_counter() - start, 1)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tracking.json").write_text(json.dumps(result, indent=2))
    return result


HELP = "deepsort and iou on synthetic scenes and degraded MEVA boxes"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench tracking`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--meva", type=Path, default=shared_default() / "data" / "meva")
    parser.add_argument("--clips", type=int, default=20, help="MEVA clips to use")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench tracking` with the parsed arguments; returns the exit code."""
    print(json.dumps(bench_tracking(args.meva, args.output, args.clips), indent=2))
    return 0
