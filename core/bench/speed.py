"""`traffic3d bench speed`: the whole chain at 1080p, `bgsub` and `yolox`, 1 and 2 workers.

Inputs: the synthetic world's T-bone scene rendered at 1920x1080, and the real CDnet highway
clip scaled up to 1920x1080 (its calibrated camera scaled with it). Each run is the ordinary
chain (detector, Deep SORT, the ground projector, kinematic and collision events) in a process
of its own, so its peak memory can be read: frames per second, the capture-to-events latency
percentiles, and the peak resident memory of the run and its workers.
"""

import argparse
import json
import multiprocessing as mp
import queue
import resource
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.bench import add_shared
from traffic3d.core.errors import Traffic3dError
from traffic3d.core.formats.camera_yaml import read_camera_yaml, write_camera_yaml
from traffic3d.core.geometry.camera import Camera

SIZE = (1920, 1080)
HIGHWAY_CAMERA = (
    Path(__file__).resolve().parents[2] / "configs" / "cameras" / "cdnet-highway.yaml"
)  # run from a checkout


def scaled_clip(video: Path, camera_file: Path, out: Path, frames: int) -> tuple[Path, Path]:
    """A clip scaled up to 1080p, and its camera file scaled with it."""
    capture = cv2.VideoCapture(str(video))
    writer = cv2.VideoWriter(
        str(out / "clip1080.mp4"), cv2.VideoWriter.fourcc(*"mp4v"), capture.get(cv2.CAP_PROP_FPS), SIZE
    )
    w, h = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
    for _ in range(frames):
        ok, image = capture.read()
        if not ok:
            break
        writer.write(cv2.resize(image, SIZE, interpolation=cv2.INTER_LINEAR))
    writer.release()
    camera, _ = read_camera_yaml(camera_file)
    sx, sy = SIZE[0] / w, SIZE[1] / h
    K = np.diag([sx, sy, 1.0]) @ camera.K
    K[0, 2] = (camera.K[0, 2] + 0.5) * sx - 0.5
    K[1, 2] = (camera.K[1, 2] + 0.5) * sy - 0.5
    write_camera_yaml(
        out / "clip1080.yaml",
        Camera(K, camera.R, camera.t, camera.distortion, *SIZE),
        "manual",
        notes=f"{camera_file} scaled to {SIZE[0]}x{SIZE[1]}",
    )
    return out / "clip1080.mp4", out / "clip1080.yaml"


def chain_config(
    video: Path, camera: Path, detector: str, workers: int, model: Path | None, run_dir: Path
) -> dict:
    """The real-time run config of a 1080p video with `detector` on `workers` processes."""
    settings = (
        {"bgsub": {"scale": 0.5, "min_area_px": 600}}
        if detector == "bgsub"
        else {"yolox": {"model": str(model), "threads": 1}}
    )
    return {
        "source": {"kind": "video", "path": str(video)},
        "detector": {"plugin": detector, "workers": workers, **settings},
        "tracker": {"plugin": "deepsort"},
        "projector": {"plugin": "ground", "ground": {"camera": str(camera)}},
        "events": {"plugins": ["kinematic", "collision"]},
        "output": {"dir": str(run_dir), "batch_frames": 30},
    }


def _child(config: dict, answer) -> None:
    from traffic3d.core.runtime.config import validate_config
    from traffic3d.core.runtime.runner import run

    start = time.perf_counter()
    try:
        manifest = run(
            validate_config(config, "bench speed", Path(config["output"]["dir"]).parent),
            Path(config["output"]["dir"]),
            force=True,
            quiet=True,
        )
    except Exception as exc:
        answer.put({"error": f"{type(exc).__name__}: {exc}"})
        return
    seconds = time.perf_counter() - start
    peak_kb = (
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        + resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    )
    answer.put(
        {
            "frames": manifest.frames,
            "seconds": seconds,
            "runtime": manifest.runtime,
            "peak_rss_mb": peak_kb / 1024,
        }
    )


def one_run(config: dict) -> dict:
    """Run a config in a fresh process and return its figures (fps, latency percentiles) from the manifest."""
    ctx = mp.get_context("spawn")
    answer = ctx.Queue()
    proc = ctx.Process(target=_child, args=(config, answer))
    proc.start()
    result = None
    while result is None:
        try:
            result = answer.get(timeout=1.0)
        except queue.Empty:
            if not proc.is_alive():
                result = {"error": f"the run's process died (exit code {proc.exitcode})"}
    proc.join()
    if "error" in result:
        raise Traffic3dError(
            f"bench speed: {config['detector']['plugin']} x{config['detector']['workers']}: {result['error']}"
        )
    return result


def bench_speed(shared: Path, out: Path, model: Path | None = None, frames: int = 300) -> dict:
    """`traffic3d bench speed`: bgsub and yolox at 1080p, with one and two workers, on the synthetic world and
    on CDnet scaled up."""
    from traffic3d.core.synth.world import synthesize

    shared = shared.resolve()
    model = (model or shared / "models" / "yolox_nano" / "yolox_nano.onnx").resolve()
    runs = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        world = tmp / "world"
        synthesize("t_bone", world, SIZE)
        clip, clip_camera = scaled_clip(
            shared / "data" / "videos" / "cdnet2014_highway.avi", HIGHWAY_CAMERA, tmp, frames
        )
        inputs = {
            "synthetic t_bone": (world / "video.mp4", world / "camera.yaml"),
            "cdnet highway scaled": (clip, clip_camera),
        }
        for name, (video, camera) in inputs.items():
            for detector in ("bgsub", "yolox"):
                for workers in (1, 2):
                    config = chain_config(
                        video, camera, detector, workers, model, tmp / f"run-{detector}-{workers}"
                    )
                    r = one_run(config)
                    entry = {
                        "input": name,
                        "detector": detector,
                        "workers": workers,
                        "width": SIZE[0],
                        "height": SIZE[1],
                        "frames": r["frames"],
                        "fps": round(r["frames"] / r["seconds"], 1),
                        "latency_p50_s": r["runtime"].get("latency_p50_s"),
                        "latency_p95_s": r["runtime"].get("latency_p95_s"),
                        "peak_rss_mb": round(r["peak_rss_mb"], 1),
                    }
                    runs.append(entry)
                    print(
                        f"speed: {name}, {detector} x{workers}: {entry['fps']} fps, latency p50 {entry['latency_p50_s']} s, "
                        f"p95 {entry['latency_p95_s']} s, peak {entry['peak_rss_mb']} MB",
                        flush=True,
                    )
    result = {"runs": runs}
    out.mkdir(parents=True, exist_ok=True)
    (out / "speed.json").write_text(json.dumps(result, indent=2))
    return result


HELP = "the whole chain at 1080p: bgsub and yolox, 1 and 2 workers"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench speed`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    add_shared(parser)
    parser.add_argument("--frames", type=int, default=300, help="frames of the real clip")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench speed` with the parsed arguments; returns the exit code."""
    bench_speed(args.shared, args.output, frames=args.frames)
    return 0
