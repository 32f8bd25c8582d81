"""`traffic3d bench perception-noise -o OUT`: how real detectors err, measured, to argue the
degradation model of `bench meva --perception degraded` (`core/detection/degraded_boxes.py`).

* RoadTrack (YOLO11m detections against the boxes of vehicles at rest, all P sequences): a
  vehicle at rest has one true box, so the spread of its matched detections' edges about their
  median is the detector's edge jitter (robust: 1.4826 x the median absolute deviation, as a
  share of the box's width for left and right, of its height for top and bottom), and the
  annotated frames without a detection at IoU >= 0.5 are its misses, with their run lengths.
* CDnet highway (yolox-nano through a `traffic3d run`, against the clip's ground-truth
  foreground masks in frames 470-1699 inside the ROI): a detection with under 10 % foreground
  pixels in its box is a false box; how long false boxes last at one place (IoU >= 0.5 with one
  in the frame before); and the car-sized foreground blobs (>= 400 px) no detection covers by
  half are misses.

Writes `OUT/perception-noise.json`. The degradation model takes its figures from MEVA-sized
boxes (the RoadTrack vehicles taller than 20 px), not from these clips' tiny far vehicles.
"""

import argparse
import statistics
import time
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.bench import add_configs, add_shared, write_result
from traffic3d.core.bench.detection import gt_mask
from traffic3d.core.formats.image_file import read_image
from traffic3d.core.formats.mot_detections import read_mot
from traffic3d.core.roadtrack.files import discover, read_ground_truth
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.runtime.runner import run
from traffic3d.core.tracking.boxes import iou_matrix
from traffic3d.schemas import Detection

MATCH_IOU = 0.5
MAD_TO_SIGMA = 1.4826
TALL_PX = 20.0  # MEVA's vehicles are 30-300 px tall at 1080p: compare with the taller ones
CDNET_FIRST, CDNET_LAST = 470, 1698  # the labelled frames that the video holds (0-based)
FALSE_FOREGROUND = 0.10
BLOB_MIN_PX = 400


def _runs(flags: list[bool]) -> list[int]:
    """Lengths of the runs of True."""
    out, n = [], 0
    for f in flags:
        if f:
            n += 1
        elif n:
            out.append(n)
            n = 0
    return out + ([n] if n else [])


def roadtrack_noise(data: Path) -> dict:
    """How YOLO11m errs on RoadTrack's stopped vehicles: its boxes' edge jitter against the ground truth's,
    and the frames it misses and in what runs."""
    jitter_all, jitter_tall, missed, frames, bursts = [], [], 0, 0, []
    for seq in (s for s in discover(data) if s.positive):
        by_frame: dict[int, list] = {}
        for d in read_mot(seq.detections, "car"):
            by_frame.setdefault(d.frame, []).append(d.box_px)
        for boxes in read_ground_truth(seq.ground_truth).values():
            matched, misses = [], []
            for frame, box in sorted(boxes.items()):
                dets = np.array(by_frame.get(frame, []), float).reshape(-1, 4)
                iou = iou_matrix(np.array([box]), dets)[0] if len(dets) else np.zeros(0)
                hit = len(iou) and iou.max() >= MATCH_IOU
                misses.append(not hit)
                if hit:
                    matched.append(dets[int(iou.argmax())])
            frames += len(misses)
            missed += sum(misses)
            bursts += _runs(misses)
            if len(matched) < 10:
                continue
            edges = np.array(matched)
            centre = np.median(edges, axis=0)
            size = np.array([centre[2] - centre[0], centre[3] - centre[1]] * 2)
            spread = float(np.median(MAD_TO_SIGMA * np.median(np.abs(edges - centre), axis=0) / size))
            jitter_all.append(spread)
            if size[1] >= TALL_PX:
                jitter_tall.append(spread)
    return {
        "vehicles_with_jitter": len(jitter_all),
        "edge_jitter_of_box_size_median": round(statistics.median(jitter_all), 4),
        "tall_vehicles": len(jitter_tall),
        "edge_jitter_of_box_size_median_tall": round(statistics.median(jitter_tall), 4),
        "annotated_frames": frames,
        "missed_share": round(missed / max(frames, 1), 4),
        "miss_runs": len(bursts),
        "miss_run_frames_mean": round(statistics.mean(bursts), 2) if bursts else 0.0,
    }


def _cdnet_detections(shared: Path, configs: Path, out: Path) -> list[Detection]:
    run_dir = out / "cdnet-yolox"
    config = {
        "source": {"kind": "video", "path": str(shared / "data" / "videos" / "cdnet2014_highway.avi")},
        "detector": {
            "plugin": "yolox",
            "yolox": {"model": str(shared / "models" / "yolox_nano" / "yolox_nano.onnx")},
        },
        "tracker": {"plugin": "iou"},
        "projector": {
            "plugin": "ground",
            "ground": {"camera": str(configs / "cameras" / "cdnet-highway.yaml")},
        },
        "output": {"dir": str(run_dir)},
    }
    run(validate_config(config, "bench perception-noise", out), run_dir, force=True, quiet=True)
    return read_records(run_dir / "detections.arrow", Detection)


def cdnet_noise(shared: Path, configs: Path, out: Path) -> dict:
    """How yolox-nano errs on CDnet's highway: false boxes a frame (on no foreground) and how long they last,
    and the car-sized blobs it misses."""
    truth_dir = shared / "data" / "videos" / "cdnet2014_highway_groundtruth"
    roi = read_image(truth_dir / "ROI.bmp", "CDnet region of interest", cv2.IMREAD_GRAYSCALE) > 0
    by_frame: dict[int, list] = {}
    for d in _cdnet_detections(shared, configs, out):
        by_frame.setdefault(d.frame, []).append(d.box_px)
    false_boxes, lasting, blobs, missed, frames = 0, 0, 0, 0, 0
    previous_false = np.zeros((0, 4))
    for frame in range(CDNET_FIRST, CDNET_LAST + 1):
        mask = gt_mask(truth_dir, frame)
        if mask is None:
            continue
        frames += 1
        fg = (mask == 255) & roi
        dets = np.array(by_frame.get(frame, []), float).reshape(-1, 4)
        found_false = []
        for box in dets:
            x1, y1, x2, y2 = np.clip(box, 0, [fg.shape[1], fg.shape[0]] * 2).astype(int)
            patch = fg[y1:y2, x1:x2]
            if patch.size and patch.mean() < FALSE_FOREGROUND:
                found_false.append(box)
        false_now = np.array(found_false).reshape(-1, 4)
        false_boxes += len(false_now)
        if len(false_now) and len(previous_false):
            lasting += int((iou_matrix(false_now, previous_false).max(axis=1) >= MATCH_IOU).sum())
        previous_false = false_now
        count, labels, stats, _ = cv2.connectedComponentsWithStats(fg.astype(np.uint8))
        for k in range(1, count):
            if stats[k, cv2.CC_STAT_AREA] < BLOB_MIN_PX:
                continue
            blobs += 1
            blob = labels == k
            covered = any(
                blob[int(y1) : int(y2), int(x1) : int(x2)].sum() >= 0.5 * blob.sum()
                for x1, y1, x2, y2 in dets
            )
            missed += not covered
    return {
        "frames": frames,
        "false_boxes_per_frame": round(false_boxes / max(frames, 1), 4),
        "false_boxes_lasting_share": round(lasting / max(false_boxes, 1), 4),
        "false_box_mean_life_frames": round(1.0 / max(1e-9, 1.0 - lasting / max(false_boxes, 1)), 2),
        "car_sized_blobs": blobs,
        "blobs_missed_share": round(missed / max(blobs, 1), 4),
    }


def bench_perception_noise(shared: Path, configs: Path, out: Path) -> dict:
    """`traffic3d bench perception-noise`: RoadTrack and CDnet, written to `out/perception-noise.json`."""
    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    result: dict[str, object] = {
        "roadtrack_yolo11m": roadtrack_noise(shared / "data" / "roadtrack"),
        "cdnet_yolox_nano": cdnet_noise(shared, configs, out.resolve()),
    }
    result["seconds"] = round(time.perf_counter() - start, 1)
    return write_result(out, "perception-noise", result)


HELP = "how real detectors err (jitter, misses, false boxes), measured on RoadTrack and CDnet"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench perception-noise`."""
    add_shared(parser)
    add_configs(parser)
    parser.add_argument("-o", "--output", type=Path, required=True)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench perception-noise` with the parsed arguments; returns the exit code."""
    bench_perception_noise(args.shared, args.configs, args.output)
    return 0
