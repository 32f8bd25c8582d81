"""`traffic3d bench kill`: runs killed with SIGKILL at random moments, then resumed, against the
run that was never interrupted.

For each shipped detector (bgsub, yolox, replay), in one process and with two workers, on the
motorway CCTV clip through the full chain of its shipped config (Deep SORT, the ground
projector, kinematic, stationary and collision events): an uninterrupted reference run, then
`kills` runs each killed at a random moment (half of them killed a second time while they
resume), each resumed with `traffic3d run --resume` until complete. Every log must equal the
reference's, row for row, and so must the JSON lines of events; no process the killed run
started may outlive it, and no shared-memory segment may be left behind. As a user would, every
run is a `traffic3d` process; the kill goes to its main process only, as the kernel's OOM
killer's does.
"""

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from traffic3d.core.bench import add_shared
from traffic3d.core.runtime.eventlog import read_table
from traffic3d.core.runtime.process_tree import alive, descendants, shared_memory_segments
from traffic3d.core.runtime.run_logs import LATENCY_LOG, LATENCY_RECORD
from traffic3d.core.runtime.stages import FRAME_RECORD, FRAMES_LOG, STAGES
from traffic3d.schemas import Record

LOGS: list[tuple[str, type[Record]]] = [(FRAMES_LOG, FRAME_RECORD), *((s.log, s.record) for s in STAGES)]


def _config(shared: Path, repo: Path, detector: dict) -> dict:
    config = yaml.safe_load((repo / "configs" / "motorway-cctv.yaml").read_text())
    config["source"]["path"] = str(shared / "data" / "videos" / "motorway_cctv_320x240.avi")
    config["projector"]["ground"]["camera"] = str(repo / "configs" / "cameras" / "motorway-cctv.yaml")
    config["events"]["plugins"] = ["kinematic", "stationary", "collision"]
    config["detector"] = detector
    config["output"] = {"batch_frames": 16}
    return config


def _cases(shared: Path, repo: Path, replay_log: Path) -> dict[str, dict]:
    model = str(shared / "models" / "yolox_nano" / "yolox_nano.onnx")
    cases: dict[str, dict[str, object]] = {}
    for workers in (1, 2):
        cases[f"bgsub x{workers}"] = {
            "plugin": "bgsub",
            "workers": workers,
            "bgsub": {"min_area_px": 80, "warmup_frames": 50},
        }
        cases[f"yolox x{workers}"] = {
            "plugin": "yolox",
            "workers": workers,
            "yolox": {"model": model},
        }
        cases[f"replay x{workers}"] = {
            "plugin": "replay",
            "workers": workers,
            "replay": {"path": str(replay_log)},
        }
    return {name: _config(shared, repo, detector) for name, detector in cases.items()}


def _cli(*args: object) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "traffic3d.core.cli", *map(str, args)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _kill_after(process: subprocess.Popen, delay_s: float) -> tuple[bool, set[int]]:
    """SIGKILL the process after `delay_s` unless it ended first; whether it was killed, and
    the processes it had started."""
    deadline = time.monotonic() + delay_s
    children: set[int] = set()
    while time.monotonic() < deadline and process.poll() is None:
        children |= descendants(process.pid)
        time.sleep(0.02)
    if process.poll() is not None:
        process.communicate()
        return False, children
    children |= descendants(process.pid)
    process.send_signal(signal.SIGKILL)
    process.communicate()
    return True, children


def _logs(run_dir: Path) -> dict[str, list]:
    logs = {name: read_table(run_dir / f"{name}.arrow", model).to_pylist() for name, model in LOGS}
    logs["latency frames"] = (
        read_table(run_dir / f"{LATENCY_LOG}.arrow", LATENCY_RECORD).column("frame").to_pylist()
    )
    logs["events.jsonl"] = (run_dir / "events.jsonl").read_text().splitlines()
    return logs


def bench_kill(shared: Path, out: Path, kills: int = 6, seed: int = 0) -> dict:
    """`traffic3d bench kill`: runs of each detector with 1 and 2 workers killed by SIGKILL at random frames
    (`kills` times, some while resuming), each resumed to the end and compared with the uninterrupted run;
    orphan processes and shared-memory segments left are counted."""
    repo = Path(__file__).resolve().parents[2]
    shared, out = shared.resolve(), out.resolve()
    rng = np.random.default_rng(seed)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    segments_before = shared_memory_segments()
    report: dict = {"kills_per_case": kills, "seed": seed, "cases": {}}
    # the replay detector reads the detections of a bgsub run
    seed_config = _config(
        shared, repo, {"plugin": "bgsub", "bgsub": {"min_area_px": 80, "warmup_frames": 50}}
    )
    seed_run = out / "replay-source"
    (out / "replay-source.yaml").write_text(yaml.safe_dump(seed_config))
    if _cli("run", out / "replay-source.yaml", "-o", seed_run, "-q", "--force").wait() != 0:
        raise RuntimeError("bench kill: the run that feeds the replay detector failed")
    failures: list[str] = []
    for name, config in _cases(shared, repo, seed_run / "detections.arrow").items():
        slug = name.replace(" ", "-")
        path = out / f"{slug}.yaml"
        path.write_text(yaml.safe_dump(config))
        begun_s, reference_s = _reference_run(path, out / f"{slug}-reference", name)
        reference = _logs(out / f"{slug}-reference")
        case = {
            "reference_s": round(reference_s, 2),
            "begun_s": round(begun_s, 2),
            "kills": 0,
            "resumes": 0,
            "identical": 0,
            "orphans": 0,
            "before_manifest": 0,
        }
        for k in range(kills):
            run_dir = out / f"{slug}-killed-{k}"
            # most kills land while frames flow, one in eight while the run is still starting
            early = rng.random() < 0.125
            delay_s = rng.uniform(0.1, begun_s) if early else rng.uniform(begun_s, 0.97 * reference_s)
            killed, children = _kill_after(_cli("run", path, "-o", run_dir, "-q", "--force"), float(delay_s))
            case["kills"] += killed
            if rng.random() < 0.5 and (run_dir / "manifest.json").exists() and killed:
                again, more = _kill_after(
                    _cli("run", "--resume", run_dir, "-q"), float(rng.uniform(begun_s, 0.97 * reference_s))
                )
                case["kills"] += again
                children |= more
            orphans = _orphans(children)
            case["orphans"] += len(orphans)
            if orphans:
                failures.append(f"{name} kill {k}: processes {sorted(orphans)} outlived the killed run")
            if not (run_dir / "manifest.json").exists():  # killed before the run had begun
                case["before_manifest"] += 1
                finish = _cli("run", path, "-o", run_dir, "-q", "--force")
            else:
                finish = _cli("run", "--resume", run_dir, "-q")
                case["resumes"] += 1
            _, stderr = finish.communicate()
            if "nothing to resume" in stderr:  # the run had ended before the kill came
                case["resumes"] -= 1
            elif finish.returncode != 0:
                failures.append(f"{name} kill {k}: finishing the run failed: {stderr.strip()[:200]}")
                continue
            differing = [log for log, rows in _logs(run_dir).items() if rows != reference[log]]
            if differing:
                failures.append(f"{name} kill {k}: {', '.join(differing)} differ from the uninterrupted run")
            else:
                case["identical"] += 1
        report["cases"][name] = case
    time.sleep(1.0)
    left = shared_memory_segments() - segments_before
    if left:
        failures.append(f"shared-memory segments left behind: {sorted(p.name for p in left)}")
    report["kills"] = sum(c["kills"] for c in report["cases"].values())
    report["runs"] = len(report["cases"]) * kills
    report["identical"] = sum(c["identical"] for c in report["cases"].values())
    report["orphans"] = sum(c["orphans"] for c in report["cases"].values())
    report["segments_left"] = len(left)
    report["failures"] = failures
    report["seconds"] = round(time.perf_counter() - started, 1)
    (out / "kill.json").write_text(json.dumps(report, indent=2))
    return report


def _reference_run(config: Path, run_dir: Path, name: str) -> tuple[float, float]:
    """Run once uninterrupted; the seconds until its manifest appeared (the run has begun) and
    until it ended."""
    t0 = time.perf_counter()
    process = _cli("run", config, "-o", run_dir, "-q", "--force")
    begun_s = None
    while process.poll() is None:
        if begun_s is None and (run_dir / "manifest.json").exists():
            begun_s = time.perf_counter() - t0
        time.sleep(0.01)
    _, stderr = process.communicate()
    if process.returncode != 0:
        raise RuntimeError(f"bench kill: the reference run of {name} failed: {stderr.strip()}")
    ended_s = time.perf_counter() - t0
    return begun_s or 0.5 * ended_s, ended_s


def _orphans(children: set[int], wait_s: float = 10.0) -> set[int]:
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline and any(alive(c) for c in children):
        time.sleep(0.05)
    left = {c for c in children if alive(c)}
    for pid in left:  # leave the machine clean for what runs next
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    return left


HELP = "SIGKILL runs at random points, resume: identical logs, nothing left"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench kill`."""
    add_shared(parser, "the shared data folder (the clips)")
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--kills", type=int, default=6, help="kills per detector and worker count")
    parser.add_argument("--seed", type=int, default=0)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench kill` with the parsed arguments; returns the exit code."""
    print(json.dumps(bench_kill(args.shared, args.output, args.kills, args.seed), indent=2))
    return 0
