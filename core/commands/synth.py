"""`traffic3d synth OUT [--scenario NAME] [--size WxH]`: a synthetic scene rendered as a video,
with its camera and its exact truth (`core/synth/`)."""

import argparse
from pathlib import Path

from traffic3d.core.synth.scenario_names import SCENARIO_HELP

HELP = "render a synthetic scene with its camera and exact truth"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d synth`."""
    p.add_argument("output", type=Path)
    p.add_argument(
        "--scenario",
        default="intersection",
        help=SCENARIO_HELP,
    )
    p.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d synth` with the parsed arguments; returns the exit code."""
    from traffic3d.core.synth.world import parse_size, synthesize

    result = synthesize(args.scenario, args.output, parse_size(args.size))
    print(f"{result.out_dir}: {args.scenario}, {result.frames} frames, {result.events} true events")
    return 0
