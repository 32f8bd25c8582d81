"""`traffic3d bench view-guard -o OUT`: the view guard on the four real fixed-camera clips, as
they are and with known camera motions applied to them (`core/synth/camera_motion.py`).

Each clip is played as it is (a fixed camera: no frame may read as moved), then once per
scenario, each from 5 s in:
* a move: the camera goes to the scenario's pose over its ramp, holds it for 8 s (an operator
  looking closer, or a preset) and comes back as it went;
* a cut to another view for 8 s: the frames are another clip's (a preset on another road);
* dusk: the light falls to a tenth over 10 s and stays there (the camera does not move: no
  frame may read as moved).
For each: the frames flagged while the camera was in its first view (false), the delay from the
change's start to the first flagged frame and from its end (the view exactly back) to the first
frame cleared; and the guard's cost, in milliseconds per check and per frame.

Then what it is for, with a truth to score against: the demo's synthetic junction
(`traffic3d demo`'s world and chain) with its camera zoomed in 20 % from 30 s (over 2 s, held
6 s, back over 2 s), the guard off and on, beside the same video written again unzoomed through
the same codec; each run's events are scored against the scene's truth, and those that overlap
the zoom are listed. Writes `OUT/view-guard.json`.
"""

import argparse
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.bench import add_shared, write_result
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.runtime.runner import run
from traffic3d.core.sources.view_guard import ViewGuard, ViewGuardConfig
from traffic3d.core.synth.camera_motion import FIXED, CameraPose, dimmed, moved_view, ramped
from traffic3d.core.synth.world import synthesize
from traffic3d.core.tools.demo import demo_config, score_against_world
from traffic3d.schemas import Event, FrameMeta

CLIPS = (
    "motorway_cctv_320x240.avi",
    "cdnet2014_highway.avi",
    "street_overhead_traffic.mp4",
    "intel_car-detection.mp4",
)
START_S, HOLD_S, DUSK_S = 5.0, 8.0, 10.0
MOVES: dict[str, tuple[CameraPose, float]] = {  # pose (a shift as a share of the width), ramp (s)
    "zoom in 10 % over 2 s": (CameraPose(zoom=1.10), 2.0),
    "zoom in 30 % over 2 s": (CameraPose(zoom=1.30), 2.0),
    "cut to a preset 20 % closer": (CameraPose(zoom=1.20), 0.0),
    "pan 10 % of the width over 2 s": (CameraPose(shift_px=(0.10, 0.0)), 2.0),
    "turn 3 degrees over 1 s": (CameraPose(rotation_deg=3.0), 1.0),
}

# a scenario: (t_s, frame) -> (the frame the camera gives, whether it still shows its first view),
# and when the change ends (the view exactly back), None for one that never ends
Scenario = tuple[Callable[[float, np.ndarray], tuple[np.ndarray, bool]], float | None]


def _move(target: CameraPose, ramp_s: float) -> Scenario:
    def frame(t: float, image: np.ndarray) -> tuple[np.ndarray, bool]:
        w = image.shape[1]
        shift = (target.shift_px[0] * w, target.shift_px[1] * w)
        pose = ramped(CameraPose(target.zoom, target.rotation_deg, shift), t, START_S, ramp_s, HOLD_S)
        return moved_view(image, pose), pose == FIXED

    return frame, START_S + 2 * ramp_s + HOLD_S


def _cut(other: np.ndarray) -> Scenario:
    def frame(t: float, image: np.ndarray) -> tuple[np.ndarray, bool]:
        if START_S <= t < START_S + HOLD_S:
            return cv2.resize(other, (image.shape[1], image.shape[0])), False
        return image, True

    return frame, START_S + HOLD_S


def _dusk(t: float, image: np.ndarray) -> tuple[np.ndarray, bool]:
    light = 1.0 - 0.9 * min(1.0, max(0.0, (t - START_S) / DUSK_S))
    return dimmed(image, light), True


def play(path: Path, scenario: Scenario | None, config: ViewGuardConfig) -> dict:
    """One clip through the guard, changed by `scenario` (None: as it is)."""
    change, end_s = scenario if scenario is not None else (None, None)
    capture = cv2.VideoCapture(str(path))
    fps = capture.get(cv2.CAP_PROP_FPS)
    guard = ViewGuard(config, path.name)
    false_frames, flagged_s, cleared_s, frames, spent = 0, None, None, 0, 0.0
    while True:
        ok, image = capture.read()
        if not ok:
            break
        h, w = image.shape[:2]
        t = frames / fps
        view, first_view = (image, True) if change is None else change(t, image)
        meta = FrameMeta(frame=frames, source=path.name, timestamp_s=t, width_px=w, height_px=h)
        started = time.perf_counter()
        moved = guard.stamp(meta, view).camera_moved
        spent += time.perf_counter() - started
        frames += 1
        if moved and first_view and (t < START_S or end_s is None or cleared_s is not None):
            false_frames += 1
        if moved and not first_view and flagged_s is None:
            flagged_s = t - START_S
        if end_s is not None and t >= end_s and not moved and flagged_s is not None and cleared_s is None:
            cleared_s = t - end_s
    capture.release()
    checks = max(1, round(frames / fps / config.every_s))
    return {
        "frames": frames,
        "false_frames": false_frames,
        "flagged_after_s": None if flagged_s is None else round(flagged_s, 2),
        "cleared_after_s": None if cleared_s is None else round(cleared_s, 2),
        "ms_per_frame": round(1e3 * spent / max(frames, 1), 3),
        "ms_per_check": round(1e3 * spent / checks, 2),
    }


def _middle_frame(path: Path) -> np.ndarray:
    capture = cv2.VideoCapture(str(path))
    capture.set(cv2.CAP_PROP_POS_FRAMES, int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) // 2)
    ok, image = capture.read()
    capture.release()
    if not ok:
        raise RuntimeError(f"{path}: no frame")
    return image


DEMO_ZOOM = CameraPose(zoom=1.20)
DEMO_ZOOM_AT_S, DEMO_RAMP_S, DEMO_HOLD_S = 30.0, 2.0, 6.0


def _written(world: Path, path: Path, zoom: CameraPose) -> None:
    """The world's video written again through the same codec, its camera zoomed to `zoom` over
    DEMO_RAMP_S from DEMO_ZOOM_AT_S, held DEMO_HOLD_S and back (FIXED: the frames as they are)."""
    capture = cv2.VideoCapture(str(world / "video.mp4"))
    fps = capture.get(cv2.CAP_PROP_FPS)
    size = (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, size)
    frame = 0
    while True:
        ok, image = capture.read()
        if not ok:
            break
        writer.write(moved_view(image, ramped(zoom, frame / fps, DEMO_ZOOM_AT_S, DEMO_RAMP_S, DEMO_HOLD_S)))
        frame += 1
    capture.release()
    writer.release()


def demo_through_a_zoom(out: Path) -> dict:
    """The demo's world zoomed, the guard off and on, against the same video written again
    unzoomed (a second encoding alone moves blobs by a pixel and changes events): scores, and
    the events that overlap the zoom (from its start to 3 s after its end)."""
    world = out / "world"
    synthesize("intersection", world, (1280, 720))
    _written(world, out / "unzoomed.mp4", FIXED)
    _written(world, out / "zoomed.mp4", DEMO_ZOOM)
    fps = cv2.VideoCapture(str(world / "video.mp4")).get(cv2.CAP_PROP_FPS)
    first = round(DEMO_ZOOM_AT_S * fps)
    last = round((DEMO_ZOOM_AT_S + 2 * DEMO_RAMP_S + DEMO_HOLD_S + 3.0) * fps)
    result: dict = {"zoom": DEMO_ZOOM.zoom, "zoom_frames": [first, last]}
    for name, video, guard in (
        ("unzoomed", out / "unzoomed.mp4", True),
        ("zoomed, guard off", out / "zoomed.mp4", False),
        ("zoomed, guard on", out / "zoomed.mp4", True),
    ):
        folder = out / "demo" / name.replace(", ", "-").replace(" ", "-")
        config = demo_config(world, folder / "run")
        config["source"] = {"kind": "video", "path": str(video), "view_guard": {"enabled": guard}}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the guard's own warnings: its moves are in the run's manifest
            run(validate_config(config, "bench view-guard", out), folder / "run", force=True, quiet=True)
        events = [e for e in read_records(folder / "run" / "events.arrow", Event) if not e.ongoing]
        mean = score_against_world(world, events, folder)["mean"]
        result[name] = {
            "mean_p_miss": round(mean["p_miss"], 3),
            "rfa_per_min": round(mean["rfa"], 3),
            "events": len(events),
            "during_the_zoom": [
                [e.event_type, e.start_frame, e.end_frame]
                for e in events
                if e.end_frame >= first and e.start_frame <= last
            ],
        }
    return result


def bench_view_guard(out: Path, shared: Path) -> dict:
    """`traffic3d bench view-guard`: the camera-moved check on each real clip as it is, at dusk, and moved
    (zoomed, panned, turned, cut away), with how soon each change was flagged and cleared."""
    config = ViewGuardConfig()
    videos = [shared / "data" / "videos" / name for name in CLIPS]
    clips = {}
    for i, path in enumerate(videos):
        other = _middle_frame(videos[(i + 1) % len(videos)])
        scenarios: dict[str, Scenario | None] = {"as it is": None, "dusk": (_dusk, None)}
        scenarios |= {name: _move(pose, ramp) for name, (pose, ramp) in MOVES.items()}
        scenarios["cut to another road"] = _cut(other)
        clips[path.name] = {name: play(path, s, config) for name, s in scenarios.items()}
    runs = [r for per_clip in clips.values() for r in per_clip.values()]
    changes = [
        r for per_clip in clips.values() for name, r in per_clip.items() if name not in ("as it is", "dusk")
    ]
    flagged = [r["flagged_after_s"] for r in changes if r["flagged_after_s"] is not None]
    cleared = [r["cleared_after_s"] for r in changes if r["cleared_after_s"] is not None]
    summary = {
        "false_frames": sum(r["false_frames"] for r in runs),
        "frames": sum(r["frames"] for r in runs),
        "changes_flagged": f"{len(flagged)} of {len(changes)}",
        "flagged_after_s_median": float(np.median(flagged)) if flagged else None,
        "flagged_after_s_max": max(flagged, default=None),
        "cleared_after_s_max": max(cleared, default=None),
        "ms_per_check_mean": round(float(np.mean([r["ms_per_check"] for r in runs])), 2),
        "ms_per_frame_mean": round(float(np.mean([r["ms_per_frame"] for r in runs])), 3),
    }
    demo = demo_through_a_zoom(out)
    return write_result(
        out, "view-guard", {"summary": summary, "demo": demo, "settings": config.model_dump(), "clips": clips}
    )


HELP = "the view guard on real fixed clips, as they are, at dusk, and with known camera motions"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench view-guard`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    add_shared(parser)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench view-guard` with the parsed arguments; returns the exit code."""
    bench_view_guard(args.output, args.shared)
    return 0
