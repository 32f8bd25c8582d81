"""`traffic3d bench overhead`: the spine's own cost, with four no-op stages and persistence on.

Pushes small synthetic frames through detector, tracker, projector and events plugins that
each pass `records` records per frame, writes every log, and prints frames per second, records
written per second and the size of the logs. It runs twice: with every record built anew each
frame (as real plugins do), and with each stage handing on the same records, which isolates the
spine itself.
"""

import argparse
import json
import tempfile
import time
import tracemalloc
from pathlib import Path

from traffic3d.core.bench import noop_stages
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.runner import run


def overhead_config(frames: int, records: int, validate: bool, run_dir: Path) -> dict:
    """A run config of the synthetic source through the four no-op stages, `records` records a frame."""
    path = Path(noop_stages.__file__)
    settings = {"records": records, "fresh_records": validate}
    config: dict = {
        "source": {"kind": "synthetic", "frames": frames, "width_px": 32, "height_px": 24, "objects": 0},
        "output": {"dir": str(run_dir), "batch_frames": 64},
        "events": {"plugins": [f"{path}:NoopEvents"], "noop_events": settings},
    }
    for stage, cls, name in [
        ("detector", "NoopDetector", "noop_detector"),
        ("tracker", "NoopTracker", "noop_tracker"),
        ("projector", "NoopProjector", "noop_projector"),
    ]:
        config[stage] = {"plugin": f"{path}:{cls}", name: settings}
    return config


def _one(folder: Path, frames: int, records: int, validate: bool) -> dict:
    run_dir = folder / f"overhead-run-{'fresh' if validate else 'reused'}"
    loaded = validate_config(overhead_config(frames, records, validate, run_dir), "bench overhead", folder)
    start = time.perf_counter()
    manifest = run(loaded, run_dir, force=True)
    seconds = time.perf_counter() - start
    log_bytes = {p.stem: p.stat().st_size for p in sorted(run_dir.glob("*.arrow"))}
    written = sum(manifest.counts.values())
    return {
        "fresh_records": validate,
        "frames": manifest.frames,
        "records_per_frame_per_stage": records,
        "seconds": round(seconds, 4),
        "fps": round(manifest.frames / seconds, 1),
        "records_written": written,
        "records_per_s": round(written / seconds, 1),
        "log_bytes": log_bytes,
        "log_bytes_total": sum(log_bytes.values()),
    }


def bench_overhead(out: Path | None, frames: int = 20000, records: int = 20) -> dict:
    """`traffic3d bench overhead`: frames a second of the spine with the no-op stages, records built fresh
    each frame and reused, and the peak of Python's memory."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = out or Path(tmp)
        runs = [_one(folder, frames, records, validate) for validate in (True, False)]
        tracemalloc.start()
        _one(folder, min(frames, 2000), records, True)
        peak_mb = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
    for r in runs:
        label = "fresh records each frame" if r["fresh_records"] else "spine only, records reused"
        print(
            f"overhead ({label}): {r['frames']} frames in {r['seconds']:.2f} s = {r['fps']:.0f} frames/s; "
            f"{r['records_written']} records written = {r['records_per_s']:.0f} records/s; "
            f"logs {r['log_bytes_total'] / 1e6:.1f} MB"
        )
    print(f"overhead: peak traced Python memory over 2000 frames {peak_mb:.1f} MB")
    result = {"runs": runs, "peak_traced_mb_2000_frames": round(peak_mb, 2)}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "overhead.json").write_text(json.dumps(result, indent=2))
    return result


HELP = "frames/s of the spine with four no-op stages"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench overhead`."""
    parser.add_argument("-o", "--output", type=Path, help="folder for the run and overhead.json")
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--records", type=int, default=20, help="records per frame and stage")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench overhead` with the parsed arguments; returns the exit code."""
    bench_overhead(args.output, frames=args.frames, records=args.records)
    return 0
