"""`traffic3d bench detection`: the detectors on real footage with ground truth.

On the CDnet 2014 highway clip inside its temporal ROI (ground-truth frames 470-1700, video
frames 469-1699) and its spatial ROI: `bgsub`'s foreground precision, recall and F-measure
against the ground-truth masks (255 vehicle, 0 background; 50 shadow and 170 unknown count as
neither), and the box recall of `bgsub` and `yolox` against the ground truth's connected
components (IoU >= 0.5; touching vehicles merge into one component in the truth, so recall is
measured on components, not vehicles). Then milliseconds per frame for each detector at the
clip's size and at 1920x1080.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.bench import add_shared
from traffic3d.core.bench.one_stage import stage_chain
from traffic3d.core.formats.image_file import read_image
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.stages import DETECTOR
from traffic3d.core.tracking.boxes import iou_matrix
from traffic3d.schemas import FrameMeta

FIRST, LAST = 469, 1699  # video frames of ground truth 470..1700


def gt_mask(folder: Path, video_frame: int) -> np.ndarray | None:
    """CDnet's ground-truth mask of a video frame (the dataset counts frames from 1), or None outside its
    labelled frames."""
    path = folder / f"gt{video_frame + 1:06d}.png"
    return cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path.is_file() else None


def gt_boxes(mask: np.ndarray, min_area: int = 100) -> np.ndarray:
    """The boxes of a mask's moving-vehicle blobs of at least `min_area` pixels (touching vehicles are one
    blob)."""
    n, _, stats, _ = cv2.connectedComponentsWithStats((mask == 255).astype(np.uint8))
    return np.array([[x, y, x + w, y + h] for x, y, w, h, a in stats[1:n] if a >= min_area], float).reshape(
        -1, 4
    )


def box_recall(truth: list[np.ndarray], found: list[np.ndarray]) -> float:
    """The share of true boxes, over all frames, that some found box overlaps at IoU 0.5 or more."""
    hits = total = 0
    for t, f in zip(truth, found, strict=True):
        total += len(t)
        if len(t) and len(f):
            hits += int((iou_matrix(t, f).max(axis=1) >= 0.5).sum())
    return hits / total if total else 0.0


def _meta(i: int, image: np.ndarray) -> FrameMeta:
    return FrameMeta(
        frame=i, source="bench", timestamp_s=i / 60, width_px=image.shape[1], height_px=image.shape[0]
    )


def bench_detection(video: Path, truth: Path, model: Path | None, out: Path) -> dict:
    """The accuracy figures score the background model's mask and the network's raw boxes, which
    no hook returns, so they use the plugins' own classes; the timing is of their hooks, called
    as a run calls them."""
    from traffic3d.plugins.bgsub import BackgroundSubtraction, BgSubConfig

    roi = read_image(truth / "ROI.bmp", "CDnet region of interest", cv2.IMREAD_GRAYSCALE) > 0
    capture = cv2.VideoCapture(str(video))
    frames = []
    while True:
        ok, image = capture.read()
        if not ok:
            break
        frames.append(image)
    h, w = frames[0].shape[:2]
    bgsub = BackgroundSubtraction(BgSubConfig(scale=1.0, min_area_px=100, warmup_frames=0))
    bgsub.traffic3d_stream_start(StreamInfo("cdnet", 60, w, h))
    tp = fp = fn = 0
    truth_boxes, bg_boxes, yolo_boxes = [], [], []
    yolox, not_run = _yolox(model)
    start = time.perf_counter()
    for i, image in enumerate(frames[: LAST + 1]):
        mask = bgsub.foreground(image)
        if i < FIRST:
            continue
        gt = gt_mask(truth, i)
        if gt is None:
            continue
        scored = roi & ((gt == 255) | (gt == 0))
        fg, true_fg = (mask > 0) & scored, (gt == 255) & scored
        tp += int((fg & true_fg).sum())
        fp += int((fg & ~true_fg).sum())
        fn += int((~fg & true_fg).sum())
        truth_boxes.append(gt_boxes(np.where(roi, gt, 0)))
        bg_boxes.append(np.array([d.box_px for d in bgsub.blobs(i, mask, image)]).reshape(-1, 4))
        if yolox is not None:
            boxes, _, _ = yolox.infer(image)
            yolo_boxes.append(boxes)
    precision = tp / max(tp + fp, 1)
    recall = tp / max(tp + fn, 1)
    result = {
        "clip": video.name,
        "frames_scored": len(truth_boxes),
        "bgsub": {
            "precision": round(precision, 4),
            "recall": round(recall, 4),
            "f_measure": round(2 * precision * recall / max(precision + recall, 1e-12), 4),
            "box_recall_iou50": round(box_recall(truth_boxes, bg_boxes), 4),
        },
        "yolox": {"not_run": not_run}
        if yolox is None
        else {"box_recall_iou50": round(box_recall(truth_boxes, yolo_boxes), 4)},
        "seconds": round(time.perf_counter() - start, 2),
    }
    result["timing_ms_per_frame"] = timing(frames[FIRST : FIRST + 120], model if yolox is not None else None)
    out.mkdir(parents=True, exist_ok=True)
    (out / "detection.json").write_text(json.dumps(result, indent=2))
    return result


def _yolox(model: Path | None):
    """The yolox detector on `model`, or None, with why on stderr (the extra missing, the model
    unreadable): the figures then say `not_run` and the reason, never a silent null."""
    from traffic3d.core.errors import Traffic3dError
    from traffic3d.plugins.yolox import Yolox, YoloxConfig

    try:
        return Yolox(YoloxConfig(model=model, threads=1)), None
    except Traffic3dError as exc:
        print(f"bench detection: yolox not run: {exc}", file=sys.stderr)
        return None, str(exc)


def timing(frames: list[np.ndarray], yolox_model: Path | None) -> dict:
    """ms per frame of each detector's hook (yolox where its model is given), at the clip's size
    and scaled up to 1920x1080."""
    detectors: dict[str, dict] = {"bgsub": {"warmup_frames": 0}}
    if yolox_model is not None:
        detectors["yolox"] = {"model": str(yolox_model), "threads": 1}
    out = {}
    for label, size in (("clip", None), ("1920x1080", (1920, 1080))):
        images = (
            frames if size is None else [cv2.resize(f, size, interpolation=cv2.INTER_LINEAR) for f in frames]
        )
        h, w = images[0].shape[:2]
        for name, settings in detectors.items():
            chain = stage_chain(DETECTOR, {name: settings}, StreamInfo("timing", 30, w, h), "bench detection")
            start = time.perf_counter()
            for i, image in enumerate(images):
                chain.step(_meta(i, image), image)
            out[f"{name}_{label}"] = round((time.perf_counter() - start) / len(images) * 1000, 2)
    return out


HELP = "bgsub and yolox on the CDnet highway clip against its masks"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench detection`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    add_shared(parser)
    parser.add_argument("--model", type=Path, help="YOLOX ONNX file (default: shared/models/yolox_nano)")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench detection` with the parsed arguments; returns the exit code."""
    videos = args.shared / "data" / "videos"
    model = args.model or args.shared / "models" / "yolox_nano" / "yolox_nano.onnx"
    result = bench_detection(
        videos / "cdnet2014_highway.avi", videos / "cdnet2014_highway_groundtruth", model, args.output
    )
    print(json.dumps(result, indent=2))
    return 0
