"""`traffic3d score --ref R --sys S --file-index F --activity-index A -o OUT`: the NIST ActEV
metrics of a system output against a reference (`core/actev/`)."""

import argparse
from pathlib import Path

HELP = "ActEV metrics of a system output against a reference"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d score`."""
    p.add_argument("--ref", type=Path, required=True)
    p.add_argument("--sys", type=Path, required=True)
    p.add_argument("--file-index", type=Path, required=True)
    p.add_argument("--activity-index", type=Path, required=True)
    p.add_argument("--protocol", default="ActEV19_AD_V2", choices=["ActEV19_AD_V2", "ActEV_SDL_V2"])
    p.add_argument("-o", "--output", type=Path, required=True)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d score` with the parsed arguments; returns the exit code."""
    from traffic3d.core.actev.files import read_activity_index, read_file_index, read_instances
    from traffic3d.core.actev.report import format_summary, summary, write_report
    from traffic3d.core.actev.scoring import score

    refs, _ = read_instances(args.ref, system=False)
    systems, files = read_instances(args.sys, system=True)
    result = score(
        refs,
        systems,
        read_file_index(args.file_index),
        read_activity_index(args.activity_index),
        args.protocol,
        files,
    )
    write_report(result, args.output)
    print(format_summary(summary(result)))
    return 0
