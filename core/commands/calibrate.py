"""`traffic3d calibrate LINES.yaml -o CAMERA.yaml` (hand-labelled lines, four points) or
`traffic3d calibrate --auto RUN_DIR|VIDEO -o CAMERA.yaml` (from the traffic); `--show` draws the
metre grid, the horizon and each segment with its residual (`core/tools/calibrate.py`);
`--label --frame IMG` opens a page to label the lines file on the frame by clicking, calibrated
as it is labelled (`core/serve/labeller_app.py`)."""

import argparse
import json
from pathlib import Path

from traffic3d.core.errors import ConfigError
from traffic3d.core.sources.still import frame_source

HELP = "a camera from hand-labelled lines, or from a run's traffic (--auto RUN_DIR)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d calibrate`."""
    p.add_argument("lines", type=Path, nargs="?", help="the labelled lines (YAML)")
    p.add_argument(
        "--auto",
        type=frame_source,
        metavar="RUN_DIR|VIDEO|URL",
        help="calibrate from a run's tracks (or a video's or a live stream's, tracked first for --minutes)",
    )
    p.add_argument("--minutes", type=float, help="--auto: minutes of the run's traffic to use (default 5)")
    p.add_argument("--level", action="store_true", help="--auto: the camera has no roll (horizon level)")
    p.add_argument(
        "--known",
        action="append",
        default=[],
        metavar="X1,Y1,X2,Y2=METRES",
        help="--auto: two road points of the frame and their distance, for the scale (repeatable; "
        "distances along and across the road fix the focal length too)",
    )
    p.add_argument(
        "--lane-width-m",
        type=float,
        help="--auto: the lane width that fixes the scale without --known or vehicle boxes (default 3.5)",
    )
    p.add_argument(
        "--fleet-width-m",
        type=float,
        help="--auto: the local fleet's car width (1.8 m in Europe, 1.9 m in the US) that fixes "
        "the scale from the vehicles' boxes without --known (default 1.8)",
    )
    p.add_argument(
        "--no-lens",
        action="store_true",
        help="--auto: take the lens as free of distortion (by default its radial distortion is "
        "fitted to the bend of the long trajectories, where they show one)",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="the camera file to write (YAML)")
    p.add_argument(
        "--frame",
        type=frame_source,
        help="an image, a video (with --frame-index), or a stream URL (rtsp://, http://: a live camera) to draw over",
    )
    p.add_argument("--frame-index", type=int, default=0, help="which frame of a --frame video (default 0)")
    p.add_argument(
        "--frame-median",
        type=int,
        default=0,
        metavar="N",
        help="the per-pixel median of N frames spread through the --frame video instead: the road "
        "without its moving vehicles (N >= 2)",
    )
    p.add_argument("--show", type=Path, help="write the grid and the segments over the frame to this PNG")
    p.add_argument(
        "--label",
        action="store_true",
        help="label the lines file on --frame in the browser (a new file, or the one named), "
        "calibrated as it is labelled; save writes it and the camera",
    )
    p.add_argument("--host", help="--label: bind here (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, help="--label: the page's port (default 8000)")
    p.add_argument("--token", help="--label: required of every request (made when --host is not local)")
    p.add_argument(
        "--range",
        dest="show_range_m",
        type=float,
        default=60.0,
        help="metres of road the grid covers, from the nearest road in view",
    )


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d calibrate` with the parsed arguments; returns the exit code."""
    from traffic3d.core.tools.calibrate import run_calibrate

    _check_flags(args)
    if args.label:
        _label(args)
        return 0
    if args.auto is not None:
        report = _auto(args)
    else:
        report = run_calibrate(
            args.lines,
            args.output,
            args.frame,
            args.frame_index,
            args.show,
            args.show_range_m,
            frame_median=args.frame_median,
        )
    print(json.dumps(report, indent=1))
    return 0


def _check_flags(args: argparse.Namespace) -> None:
    """Refuse, in one line, a flag that the chosen mode (a lines file, --auto, --label) does not take."""
    if (args.lines is None) == (args.auto is None) and not (args.label and args.lines is not None):
        raise ConfigError("calibrate needs either a lines file or --auto RUN_DIR")
    auto_only = {
        "--minutes": args.minutes is not None,
        "--level": args.level,
        "--known": bool(args.known),
        "--lane-width-m": args.lane_width_m is not None,
        "--fleet-width-m": args.fleet_width_m is not None,
        "--no-lens": args.no_lens,
    }
    if args.label and (given := [flag for flag, used in auto_only.items() if used and flag != "--minutes"]):
        raise ConfigError(f"calibrate --label: {given[0]} applies to --auto alone (the page labels its own)")
    if args.auto is None and (given := [flag for flag, used in auto_only.items() if used]):
        raise ConfigError(
            f"calibrate {args.lines}: {given[0]} applies to --auto only (a lines file holds its own "
            "level, distances and scale)"
        )
    label_only = {
        "--host": args.host is not None,
        "--port": args.port is not None,
        "--token": args.token is not None,
    }
    if not args.label and (given := [flag for flag, used in label_only.items() if used]):
        raise ConfigError(f"calibrate: {given[0]} applies to --label only")
    if args.frame_median and (args.frame is None or args.frame_median < 2):
        raise ConfigError(f"calibrate --frame-median {args.frame_median}: needs --frame VIDEO and N >= 2")
    if args.frame_median and args.frame_index:
        raise ConfigError("calibrate: --frame-index or --frame-median, not both")
    if args.label and (args.lines is None or (args.frame is None and args.auto is None)):
        raise ConfigError(
            "calibrate --label needs a lines file to write (new or not) and --frame IMG "
            "(or --auto RUN_DIR|VIDEO|URL)"
        )
    if args.label and args.show is not None:
        raise ConfigError("calibrate --label: the page shows the grid; --show is for a lines file run once")


def _label(args: argparse.Namespace) -> None:
    """`calibrate LINES --label`: the labelling page, until interrupted."""
    from traffic3d.core.tools.label import run_label

    run_label(
        args.lines,
        args.output,
        args.frame,
        args.frame_index,
        args.show_range_m,
        args.host or "127.0.0.1",
        8000 if args.port is None else args.port,
        args.token,
        frame_median=args.frame_median,
        traffic=args.auto,
        minutes=5.0 if args.minutes is None else args.minutes,
    )


def _auto(args: argparse.Namespace) -> dict:
    """`calibrate --auto`: the camera from a run's (or a video's) traffic, and its report."""
    from traffic3d.core.calibration.from_traffic import LANE_WIDTH_M
    from traffic3d.core.calibration.vehicle_size import CAR_WIDTH_M
    from traffic3d.core.tools.calibrate import run_calibrate_auto

    return run_calibrate_auto(
        args.auto,
        args.output,
        args.frame,
        args.frame_index,
        args.show,
        5.0 if args.minutes is None else args.minutes,
        args.level,
        args.known,
        LANE_WIDTH_M if args.lane_width_m is None else args.lane_width_m,
        args.show_range_m,
        fleet_width_m=CAR_WIDTH_M if args.fleet_width_m is None else args.fleet_width_m,
        fit_lens=not args.no_lens,
        frame_median=args.frame_median,
    )
