"""`traffic3d run CONFIG [-o RUN_DIR] [--set KEY=VALUE ...] [--force]`: a config through the whole
chain; `--resume RUN_DIR` continues a killed run, `--inputs GLOB ...` makes one run per file."""

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from traffic3d.core.errors import ConfigError

if TYPE_CHECKING:
    from traffic3d.core.runtime.manifest import Manifest

HELP = "run a config through the whole chain"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d run`."""
    p.add_argument("config", nargs="?", type=Path, help="the run config (YAML)")
    p.add_argument("-o", "--output", type=Path, help="the run directory (default: output.dir)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--force", action="store_true", help="replace a run already in the directory")
    p.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue a killed run")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    p.add_argument("--inputs", nargs="+", metavar="GLOB", help="one run per matching file, in OUTPUT/<stem>")
    p.add_argument(
        "--engine", choices=["local", "ray"], default="local", help="--inputs: in turn, or as Ray tasks"
    )
    p.add_argument("--workers", type=int, help="--engine ray: the local Ray's CPUs (default: all)")


def summary(manifest: "Manifest", run_dir: Path) -> str:
    """The one line a finished run prints: status, frames and speed, records per log, latency,
    and any gaps, camera moves, dropped or failed frames."""
    counts = ", ".join(f"{k} {v}" for k, v in manifest.counts.items())
    fps = manifest.frames / manifest.seconds if manifest.seconds else 0.0
    text = f"{run_dir}: {manifest.status.value}, {manifest.frames} frames in {manifest.seconds:.2f} s ({fps:.0f} fps); {counts}"
    r = manifest.runtime
    if "latency_p50_s" in r:
        text += f"; latency p50 {r['latency_p50_s']:.3f} s, p95 {r['latency_p95_s']:.3f} s, max {r['latency_max_s']:.3f} s"
    if r.get("stream_gap_count"):
        text += f"; {r['stream_gap_count']} gaps in the source (see the manifest)"
    if r.get("view_change_count"):
        text += f"; the camera left or regained its calibrated view {r['view_change_count']} times (see the manifest)"
    if r.get("dropped_frames") or r.get("failed_frames"):
        text += f"; dropped {r.get('dropped_frames', 0)}, failed {r.get('failed_frames', 0)} frames"
    return text


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d run` with the parsed arguments; returns the exit code."""
    from traffic3d.core.runtime.config import load_config
    from traffic3d.core.runtime.runner import resume, run

    if not args.inputs and (args.engine != "local" or args.workers is not None):
        flag = "--engine" if args.engine != "local" else "--workers"
        raise ConfigError(
            f"{flag} applies to --inputs (one run per input file); a single run's parallelism is "
            "its config's detector.workers"
        )
    if args.resume is not None:
        if args.config is not None or args.overrides or args.inputs or args.output is not None:
            raise ConfigError("--resume takes only the run directory (its config is in the manifest)")
        manifest = resume(args.resume)
        print(summary(manifest, args.resume))
        return 0
    if args.config is None:
        raise ConfigError("run needs a CONFIG (or --resume RUN_DIR)")
    if args.inputs:
        from traffic3d.core.fleet.batch import report, run_inputs

        if args.output is None:
            raise ConfigError("run --inputs needs -o OUTPUT (one run directory per input inside it)")
        return report(
            run_inputs(
                args.config, args.inputs, args.output, args.overrides, args.engine, args.workers, args.force
            )
        )
    loaded = load_config(args.config, args.overrides)
    run_dir = args.output or loaded.config.output.dir
    if run_dir is None:
        raise ConfigError(f"{args.config}: no output.dir in the config; give -o RUN_DIR")
    manifest = run(loaded, run_dir, force=args.force, quiet=args.quiet)
    print(summary(manifest, run_dir))
    return 0
