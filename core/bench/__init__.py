"""Benchmarks: each prints its figures and writes them as JSON.

Every benchmark is one module here with `HELP`, `add_arguments(parser)` and `main(args)`;
`traffic3d bench NAME` imports only the one asked for. Data paths default to
`$TRAFFIC3D_SHARED` (else the `shared` folder beside the checkout) and to the checkout's
`configs/`, wherever the command is run from.
"""

import os
from pathlib import Path

BENCHES = {
    "overhead": "overhead",
    "geometry": "geometry",
    "detection": "detection",
    "tracking": "tracking",
    "speed": "speed",
    "speed-accuracy": "speed_accuracy",
    "calibration": "calibration",
    "archive": "archive",
    "fleet": "fleet",
    "page": "page",
    "clips": "clips",
    "meva": "meva",
    "roadtrack": "roadtrack",
    "fuzz": "fuzz",
    "kill": "kill",
    "junction": "junction",
    "soak": "soak",
}

CHECKOUT = Path(__file__).resolve().parents[2]


def shared_default() -> Path:
    """$TRAFFIC3D_SHARED, else the `shared` folder beside the checkout."""
    return Path(os.environ.get("TRAFFIC3D_SHARED") or CHECKOUT.parent / "shared")


def configs_default() -> Path:
    """The checkout's `configs/` folder."""
    return CHECKOUT / "configs"
