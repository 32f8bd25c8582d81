"""`traffic3d bench fleet -o OUT`: what running on Ray costs and gains, measured as a user runs.

(a) one camera (the CDnet clip through its shipped config: bgsub, Deep SORT, ground) through
    `traffic3d fleet` against the same through `traffic3d run`: the chain's frames/s in each
    (target >= 0.9 of it), and the fleet's wall time with Ray's start;
(b) two such cameras on a Ray of 2 CPUs against a Ray of 1 (the second camera waits for the
    first): total frames/s, and the ratio (target >= 1.7 on 2 cores);
(c) 16 synthetic cameras at 160x120 (the spine demo's pattern and test plugins) sharing 2 CPUs:
    total frames/s and each camera's latency p95.
Writes `OUT/fleet.json`; every figure is from the runs' own manifests.
"""

import argparse
import time
from pathlib import Path

import yaml

from traffic3d.core.bench import add_configs, add_shared, write_result
from traffic3d.core.bench.clips import CLIPS, run_clip
from traffic3d.core.fleet.runner import run_fleet


def _fleet_file(out: Path, name: str, base: Path, cameras: list[dict], cpus: int, per_camera: float) -> Path:
    path = out / f"{name}.yaml"
    fleet = {
        "archive": str((out / name).resolve()),
        "base": str(base.resolve()),
        "cameras": cameras,
        "engine": {"local_cpus": cpus, "cpus_per_camera": per_camera},
    }
    path.write_text(yaml.safe_dump(fleet, sort_keys=False))
    return path


def _timed_fleet(path: Path) -> tuple[dict, float]:
    started = time.perf_counter()
    result = run_fleet(path, quiet=True)
    return result, time.perf_counter() - started


def bench_fleet(out: Path, shared: Path, configs: Path) -> dict:
    """`traffic3d bench fleet`: one camera through `fleet` against `run`, two cameras on a Ray of 2 CPUs
    against 1, and 16 small synthetic cameras at once."""
    out.mkdir(parents=True, exist_ok=True)
    clip = next(c for c in CLIPS if c.name == "cdnet-highway")
    video = (shared / "data" / "videos" / clip.video).resolve()
    base = configs / clip.config
    source = [f"source.path={video}"]
    manifest, _ = run_clip(clip, configs, shared, out / "local")
    local_fps = manifest.frames / manifest.seconds
    one, one_wall = _timed_fleet(_fleet_file(out, "one", base, [{"name": "cdnet", "set": source}], 2, 1.0))
    camera = one["cameras"]["cdnet"]
    result: dict = {
        "one_camera": {
            "run_fps": round(local_fps, 1),
            "fleet_fps": camera["fps"],
            "ratio": round(camera["fps"] / local_fps, 3),
            "fleet_wall_s_with_ray_start": round(one_wall, 2),
            "frames": camera["frames"],
        }
    }
    two = [{"name": "a", "set": source}, {"name": "b", "set": source}]
    totals = {}
    for cpus in (1, 2):
        fleet, _ = _timed_fleet(_fleet_file(out, f"two-on-{cpus}", base, two, cpus, 1.0))
        totals[cpus] = fleet["total_frames"] / fleet["seconds"]
    result["two_cameras"] = {
        "total_fps_on_1_cpu": round(totals[1], 1),
        "total_fps_on_2_cpus": round(totals[2], 1),
        "ratio": round(totals[2] / totals[1], 3),
    }
    sixteen = [{"name": f"synthetic{k:02d}", "set": ["source.frames=3000"]} for k in range(16)]
    fleet, _ = _timed_fleet(_fleet_file(out, "sixteen", configs / "spine-demo.yaml", sixteen, 2, 2 / 16))
    p95 = sorted(c["latency_p95_s"] for c in fleet["cameras"].values() if c.get("latency_p95_s") is not None)
    result["sixteen_cameras"] = {
        "total_fps": round(fleet["total_frames"] / fleet["seconds"], 1),
        "latency_p95_s_median_camera": p95[len(p95) // 2] if p95 else None,
        "latency_p95_s_worst_camera": p95[-1] if p95 else None,
        "completed": sum(c["status"] == "completed" for c in fleet["cameras"].values()),
    }
    return write_result(out, "fleet", result)


HELP = "Ray's cost and gain: one camera against run, 2 CPUs against 1, 16 cameras"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench fleet`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    add_shared(parser)
    add_configs(parser)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench fleet` with the parsed arguments; returns the exit code."""
    bench_fleet(args.output, args.shared, args.configs)
    return 0
