"""`traffic3d rerun RUN_DIR --from {tracker,projector,events} [-o NEW_RUN_DIR] [--set KEY=VALUE ...]`:
the stages from one on recomputed from a run's logs; given an archive, every run in it."""

import argparse
from pathlib import Path

from traffic3d.core.commands.run import summary
from traffic3d.core.errors import ConfigError

HELP = "recompute the stages from one on, from a run's logs"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d rerun`."""
    p.add_argument("run_dir", type=Path)
    p.add_argument("--from", dest="from_stage", required=True, choices=["tracker", "projector", "events"])
    p.add_argument("-o", "--output", type=Path, help="the new run directory (default: RUN_DIR-<stage>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--force", action="store_true")
    p.add_argument(
        "--engine",
        choices=["local", "ray"],
        default="local",
        help="an archive's runs: in turn, or as Ray tasks",
    )
    p.add_argument("--workers", type=int, help="--engine ray: the local Ray's CPUs (default: all)")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d rerun` with the parsed arguments; returns the exit code."""
    from traffic3d.core.runtime.runner import rerun

    holds_runs = args.run_dir.is_dir() and any(args.run_dir.rglob("manifest.json"))
    if not (args.run_dir / "manifest.json").is_file() and holds_runs:
        from traffic3d.core.fleet.batch import report, rerun_archive

        if args.output is None:
            raise ConfigError("rerun of an archive needs -o OUTPUT (one run directory per run inside it)")
        return report(
            rerun_archive(
                args.run_dir,
                args.from_stage,
                args.output,
                args.overrides,
                args.engine,
                args.workers,
                args.force,
            )
        )
    if args.engine != "local" or args.workers is not None:
        flag = "--engine" if args.engine != "local" else "--workers"
        raise ConfigError(f"{args.run_dir}: {flag} applies to an archive of runs, not to one run")
    out = args.output or args.run_dir.with_name(f"{args.run_dir.name}-{args.from_stage}")
    manifest = rerun(args.run_dir, args.from_stage, out, args.overrides, force=args.force)
    print(summary(manifest, out))
    return 0
