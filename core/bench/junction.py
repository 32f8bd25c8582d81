"""`traffic3d bench junction`: the collision plugin's cost as traffic gets dense.

N vehicles drive straight across a 300 m square along the four compass directions at 5-15 m/s
(wrapping round at its edges, so the density stays constant), for 30 s at 30 fps; the plugin
sees every state. The figures: vehicle-frames per second and milliseconds per frame for each N,
on one process. Pairs are pre-filtered in one vectorised test, so the cost grows with the pairs
close enough to matter, not with N squared Python calls.
"""

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from traffic3d.core.bench.one_stage import stage_chain
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.stages import EVENTS
from traffic3d.schemas import FrameMeta, GroundState

FPS = 30.0
SIDE_M = 300.0


def junction_states(n: int, frames: int, seed: int = 0) -> list[tuple[FrameMeta, list[GroundState]]]:
    """`frames` frames of `n` vehicles driving straight across a square in the four directions at 5-15 m/s
    (wrapping at its sides), as ground states."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform(-SIDE_M / 2, SIDE_M / 2, (n, 2))
    headings = rng.choice([0.0, math.pi / 2, math.pi, -math.pi / 2], n)
    speeds = rng.uniform(5.0, 15.0, n)
    directions = np.column_stack([np.cos(headings), np.sin(headings)])
    out = []
    for f in range(frames):
        t = f / FPS
        centres = (starts + directions * speeds[:, None] * t + SIDE_M / 2) % SIDE_M - SIDE_M / 2
        states = [
            GroundState(
                frame=f,
                track_id=k,
                valid=True,
                x_m=float(centres[k, 0]),
                y_m=float(centres[k, 1]),
                vx_mps=float(directions[k, 0] * speeds[k]),
                vy_mps=float(directions[k, 1] * speeds[k]),
                speed_mps=float(speeds[k]),
                heading_rad=float(headings[k]),
                position_sigma_m=0.1,
            )
            for k in range(n)
        ]
        out.append(
            (FrameMeta(frame=f, source="junction", timestamp_s=t, width_px=1280, height_px=720), states)
        )
    return out


def bench_junction(
    out: Path | None, counts: tuple[int, ...] = (10, 20, 40, 80), seconds: float = 30.0
) -> dict:
    """`traffic3d bench junction`: the collision plugin's time a frame with 10 to 80 vehicles at the junction,
    and the events it raised."""
    report: dict = {"seconds_of_traffic": seconds, "fps": FPS, "side_m": SIDE_M, "runs": {}}
    for n in counts:
        frames = junction_states(n, round(seconds * FPS))
        chain = stage_chain(
            EVENTS, {"collision": {}}, StreamInfo("junction", FPS, 1280, 720), "bench junction"
        )
        events = 0
        started = time.perf_counter()
        for meta, states in frames:
            events += len(chain.step(meta, states)[0])
        elapsed = time.perf_counter() - started
        report["runs"][str(n)] = {
            "vehicle_frames_per_s": round(n * len(frames) / elapsed),
            "ms_per_frame": round(1000 * elapsed / len(frames), 2),
            "events": events,
        }
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "junction.json").write_text(json.dumps(report, indent=2))
    return report


HELP = "the collision plugin's cost with 10 to 80 vehicles in view"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench junction`."""
    parser.add_argument("-o", "--output", type=Path, help="write junction.json here")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench junction` with the parsed arguments; returns the exit code."""
    print(json.dumps(bench_junction(args.output), indent=2))
    return 0
