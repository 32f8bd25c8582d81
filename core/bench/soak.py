"""`traffic3d bench soak`: hours of synthetic stream through a full chain at full speed, and how
the process's memory grows per hour of video.

The stream is the synthetic pattern (squares that cross the frame and come round again, so
tracks are born and die all the time), run as a user runs it, a `traffic3d run` process, through
bgsub, the IoU tracker, the homography projector and the kinematic, stationary and collision
event detectors, with every log written. The process's resident memory is sampled with the
frame it has reached; the slope of a least-squares line through the samples of the second half
(after the first half has warmed every cache and buffer) is the growth per hour of video.
The target is flat: under 1 MB per hour.

While it runs, the operator's page looks at it as a page polling it would (`RunView`: the
logs' new batches indexed, the vehicles of the newest committed frame read), once a sample, in
this process: the time of each look over the hours of video, and this process's peak memory,
show that a look costs what the run appended since the last one, not its length.

Then the run is rerun from the tracker (`traffic3d rerun RUN --from tracker`), which reads the
run's detections back from its logs: its peak resident memory, beside the run's own, shows that
a rerun holds a batch of the logs, not the logs (it held them whole before: 1.2 GB for an hour).
"""

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from traffic3d.core.serve.run_view import RunView


def _rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _committed(run_dir: Path) -> int | None:
    try:
        return json.loads((run_dir / "manifest.json").read_text()).get("committed_frame")
    except (OSError, ValueError):
        return None


def soak_config(run_dir: Path, frames: int, fps: float, homography: Path) -> dict:
    """The soak's run config: `frames` frames of the synthetic source through bgsub, iou, a homography and
    every event plugin."""
    return {
        "source": {
            "kind": "synthetic",
            "frames": frames,
            "fps": fps,
            "width_px": 320,
            "height_px": 240,
            "objects": 4,
        },
        "detector": {"plugin": "bgsub", "bgsub": {"warmup_frames": 20, "min_area_px": 60}},
        "tracker": {"plugin": "iou"},
        "projector": {
            "plugin": "homography",
            "homography": {"homography": str(homography), "velocity": "positions"},
        },
        "events": {"plugins": ["kinematic", "stationary", "collision"]},
        "output": {"dir": str(run_dir), "batch_frames": 64},
    }


def bench_soak(out: Path, hours: float = 2.0, fps: float = 10.0, sample_s: float = 0.5) -> dict:
    """`traffic3d bench soak`: `hours` of video through the chain with its memory sampled every `sample_s`, a
    page looking at the live run, and the run rerun from the tracker; writes `out/soak.json`."""
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    homography = out / "homography.yaml"
    homography.write_text(
        "image_to_road: [[0.1, 0, 0], [0, -0.1, 24], [0, 0, 1]]\nimage: {width_px: 320, height_px: 240}\n"
    )
    frames = round(hours * 3600 * fps)
    config = out / "soak.yaml"
    run_dir = out / "run"
    config.write_text(yaml.safe_dump(soak_config(run_dir, frames, fps, homography)))
    started = time.perf_counter()
    looks: list[tuple[float, float]] = []  # (video hours reached, seconds of the page's look)
    samples = _sampled(["run", str(config), "-q", "--force"], run_dir, fps, sample_s, looks)
    seconds = time.perf_counter() - started
    page_rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    started = time.perf_counter()
    rerun_dir = out / "rerun"
    rerun_samples = _sampled(
        ["rerun", str(run_dir), "--from", "tracker", "-o", str(rerun_dir), "--force"],
        rerun_dir,
        fps,
        sample_s,
    )
    rerun_seconds = time.perf_counter() - started
    hours_at, rss_at = np.array(samples).T
    second_half = hours_at >= hours_at.max() / 2
    slope, _ = np.polyfit(hours_at[second_half], rss_at[second_half], 1)
    residual = rss_at[second_half] - np.polyval(
        np.polyfit(hours_at[second_half], rss_at[second_half], 1), hours_at[second_half]
    )
    report = {
        "video_hours": hours,
        "frames": frames,
        "fps_of_video": fps,
        "wall_s": round(seconds, 1),
        "frames_per_s": round(frames / seconds, 1),
        "samples": len(samples),
        "rss_mb_first": round(float(rss_at[0]), 1),
        "rss_mb_at_half": round(float(rss_at[second_half][0]), 1),
        "rss_mb_last": round(float(rss_at[-1]), 1),
        "rss_mb_peak": round(float(rss_at.max()), 1),
        "rss_slope_mb_per_video_hour": round(float(slope), 3),
        "rss_noise_mb": round(float(residual.std()), 3),
        "target_mb_per_hour": 1.0,
        "page_looks": len(looks),
        "page_look_ms_median_first_half": _median_ms(looks, lambda h: h < hours / 2),
        "page_look_ms_median_second_half": _median_ms(looks, lambda h: h >= hours / 2),
        "page_look_ms_max": round(1000 * max((s for _, s in looks), default=0.0), 1),
        "page_process_rss_mb_peak": round(page_rss_mb, 1),
        "rerun_from_tracker_wall_s": round(rerun_seconds, 1),
        "rerun_rss_mb_peak": round(max(rss for _, rss in rerun_samples), 1),
    }
    (out / "soak.json").write_text(json.dumps(report, indent=2))
    return report


def _median_ms(looks: list[tuple[float, float]], when) -> float | None:
    chosen = [s for h, s in looks if when(h)]
    return round(1000 * float(np.median(chosen)), 2) if chosen else None


def _look(view: RunView, frame: int) -> float:
    """One look of the page at a live run: its new records indexed, the newest frame's vehicles."""
    started = time.perf_counter()
    view._checked_s = 0.0  # look now, not after the page's own pause between looks
    view.ground_at(frame)
    return time.perf_counter() - started


def _sampled(
    arguments: list[str],
    run_dir: Path,
    fps: float,
    sample_s: float,
    looks: list[tuple[float, float]] | None = None,
) -> list[tuple[float, float]]:
    """Run `traffic3d ARGUMENTS` and sample its resident memory with the frame its run directory
    has committed: (video hours reached, RSS MB) pairs. With `looks`, the page also looks at the
    run at each sample, and each look's (video hours, seconds) is appended to it."""
    view: RunView | None = None
    process = subprocess.Popen(
        [sys.executable, "-m", "traffic3d.core.cli", *arguments],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    samples: list[tuple[float, float]] = []
    while process.poll() is None:
        time.sleep(sample_s)
        rss, frame = _rss_mb(process.pid), _committed(run_dir)
        if rss is not None and frame is not None:
            samples.append(((frame + 1) / fps / 3600.0, rss))
            if looks is not None:
                view = view or RunView(run_dir)
                looks.append(((frame + 1) / fps / 3600.0, _look(view, frame)))
    _, stderr = process.communicate()
    if process.returncode != 0:
        raise RuntimeError(f"bench soak: traffic3d {arguments[0]} failed: {stderr.strip()[-300:]}")
    if not samples:
        raise RuntimeError(f"bench soak: traffic3d {arguments[0]} ended before a sample was taken")
    return samples


HELP = "hours of synthetic stream at full speed: memory per hour of video"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench soak`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--hours", type=float, default=2.0, help="hours of video (at --fps)")
    parser.add_argument("--fps", type=float, default=10.0)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench soak` with the parsed arguments; returns the exit code."""
    print(json.dumps(bench_soak(args.output, args.hours, args.fps), indent=2))
    return 0
