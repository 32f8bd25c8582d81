"""`traffic3d fleet FLEET.yaml [--address RAY]`: many cameras at once, each camera's chain a Ray
actor (`core/fleet/`); exits 1 when a camera failed."""

import argparse
from pathlib import Path

HELP = "many cameras at once, each camera's chain a Ray actor"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d fleet`."""
    p.add_argument("fleet", type=Path, help="the fleet file (YAML): archive, base config, cameras, engine")
    p.add_argument("--address", help="join this Ray cluster instead of starting a local one")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d fleet` with the parsed arguments; returns the exit code."""
    from traffic3d.core.fleet.runner import run_fleet

    result = run_fleet(args.fleet, args.address, args.quiet)
    for name, camera in result["cameras"].items():
        detail = camera.get("error") or f"{camera['frames']} frames at {camera['fps']} fps"
        print(f"{name}: {camera['status']}, {detail}")
    print(
        f"fleet: {len(result['cameras'])} cameras, {result['total_frames']} frames in {result['seconds']} s; {args.fleet}"
    )
    failed = [c for c in result["cameras"].values() if c["status"] == "failed"]
    return 1 if failed else 0
