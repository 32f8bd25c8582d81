"""`traffic3d render RUN_DIR -o VIDEO.mp4 [--frames A:B]`: a run drawn over its video, with a
bird's-eye view of the road (`core/tools/render.py`)."""

import argparse
from pathlib import Path

HELP = "draw a run over its video, with a bird's-eye view"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d render`."""
    p.add_argument("run_dir", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True, help="the video to write (.mp4)")
    p.add_argument("--frames", help="A:B, the span to draw (B exclusive)")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d render` with the parsed arguments; returns the exit code."""
    from traffic3d.core.tools.render import render_run

    frames = render_run(args.run_dir, args.output, args.frames)
    print(f"{args.output}: {frames} frames")
    return 0
