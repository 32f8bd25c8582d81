"""Benchmarks: each prints its figures and writes them as JSON.

Every benchmark is one module here with `HELP`, `add_arguments(parser)` and `main(args)`;
`traffic3d bench NAME` imports only the one asked for. Data paths default to
`$TRAFFIC3D_SHARED` (else the `shared` folder beside the checkout) and to the checkout's
`configs/`, wherever the command is run from.
"""

import argparse
import json
import os
from pathlib import Path

BENCHES = {
    "overhead": "overhead",
    "geometry": "geometry",
    "detection": "detection",
    "tracking": "tracking",
    "perception-noise": "perception_noise",
    "speed": "speed",
    "speed-accuracy": "speed_accuracy",
    "calibration": "calibration",
    "archive": "archive",
    "fleet": "fleet",
    "page": "page",
    "labeller": "labeller",
    "clips": "clips",
    "meva": "meva",
    "roadtrack": "roadtrack",
    "fuzz": "fuzz",
    "kill": "kill",
    "junction": "junction",
    "soak": "soak",
    "view-guard": "view_guard",
}

CHECKOUT = Path(__file__).resolve().parents[2]


def shared_default() -> Path:
    """$TRAFFIC3D_SHARED, else the `shared` folder beside the checkout."""
    return Path(os.environ.get("TRAFFIC3D_SHARED") or CHECKOUT.parent / "shared")


def configs_default() -> Path:
    """The checkout's `configs/` folder."""
    return CHECKOUT / "configs"


def add_shared(parser: argparse.ArgumentParser, what: str = "the shared data folder") -> None:
    """`--shared`: the shared data folder (default: `../shared` beside the checkout, or $TRAFFIC3D_SHARED)."""
    parser.add_argument("--shared", type=Path, default=shared_default(), help=what)


def add_configs(parser: argparse.ArgumentParser) -> None:
    """`--configs`: the repository's configs folder."""
    parser.add_argument(
        "--configs", type=Path, default=configs_default(), help="the repository's configs folder"
    )


def add_dataset(parser: argparse.ArgumentParser, flag: str, folder: str) -> None:
    """`--<flag>`: a folder laid out like shared/data/<folder> (default: that one)."""
    parser.add_argument(
        f"--{flag}",
        type=Path,
        default=shared_default() / "data" / folder,
        help=f"a folder laid out like shared/data/{folder}",
    )


def _run_setting(text: str) -> str:
    """A template override names a key under the template's `run`, with or without `run.`."""
    return text.removeprefix("run.")


def add_template(parser: argparse.ArgumentParser, name: str) -> None:
    """`--config` (a run template, default: configs/<name>) and `--set KEY=VALUE` overrides."""
    parser.add_argument("--config", type=Path, default=configs_default() / name, help="the run template")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        type=_run_setting,
        metavar="KEY=VALUE",
        help="a setting of the template's run, as tracker.iou.max_age=20 (or run.tracker.iou.max_age=20)",
    )


def write_result(out: Path, name: str, result: dict) -> dict:
    """A benchmark's figures: written to OUT/<name>.json and printed."""
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))
    return result
