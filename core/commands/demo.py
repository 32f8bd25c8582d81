"""`traffic3d demo [-o OUT]`: the whole chain on the synthetic intersection, scored against its
exact truth, with a rendered video; no network, no weights, no data."""

import argparse
from pathlib import Path

from traffic3d.core.synth.scenario_names import SCENARIO_HELP

HELP = "the whole chain on the synthetic intersection, scored (no network, weights or data)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d demo`."""
    p.add_argument("-o", "--output", type=Path, default=Path("runs/demo"))
    p.add_argument("--scenario", default="intersection", help=SCENARIO_HELP)
    p.add_argument("--size", default="1280x720")
    p.add_argument("--no-render", action="store_true", help="skip the rendered video")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d demo` with the parsed arguments; returns the exit code."""
    from traffic3d.core.actev.report import format_summary
    from traffic3d.core.synth.world import parse_size
    from traffic3d.core.tools.demo import run_demo

    data = run_demo(args.output, args.scenario, parse_size(args.size), render=not args.no_render)
    print(format_summary(data))
    activities = data["activities"].values()
    true = sum(int(a.get("n_ref") or 0) for a in activities)
    found = sum(round(int(a.get("n_ref") or 0) * (1 - (a.get("p_miss") or 0))) for a in activities)
    unscored = data["unscored_events"]
    reported = sum(int(a.get("n_sys") or 0) for a in activities if a.get("n_ref")) + sum(unscored.values())
    warnings = data["near_miss_warnings"]
    false_kinds = ", ".join(f"{n} {kind}" for kind, n in unscored.items())
    print(
        f"demo: {found} of the {true} true events found; {reported} events reported in all"
        + (
            f" (false, of kinds the scene holds none of, so not in the table: {false_kinds})"
            if unscored
            else ""
        )
        + f", and {warnings} near-miss warning{'' if warnings == 1 else 's'} (not scored)"
    )
    print(
        f"demo: {data['scenario']}, {data['frames']} frames, chain at {data['chain_fps']} fps, {data['seconds']} s in all"
    )
    print(f"demo: run, scores and demo.mp4 (video with bird's-eye view) in {data['out']}")
    return 0
