"""`traffic3d inspect RUN_DIR [--json]`: what a run directory holds: status, frames, the frame
every log is committed through, each log's stage, records, size, config hash and schema (each
column with what it is, from the log's own metadata), and
what its source recorded: gaps, and the camera's moves away from its calibrated view and back."""

import argparse
import json
from pathlib import Path

HELP = "what a run directory holds"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d inspect`."""
    p.add_argument("run_dir", type=Path)
    p.add_argument("--json", action="store_true", help="print JSON")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d inspect` with the parsed arguments; returns the exit code."""
    from traffic3d.core.runtime.inspect import inspect_run

    info = inspect_run(args.run_dir)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(
        f"{info['run_dir']}: {info['status']}, {info['frames']} frames, committed through frame {info['committed_frame']}"
    )
    for log, entry in info["logs"].items():
        print(
            f"  {log}.arrow  stage {entry['stage']}  {entry['records']} records  {entry['bytes']} bytes  config {entry['config_hash']}"
        )
        width = max((len(line) for line in entry["schema"]), default=0)
        for line, name in zip(entry["schema"], (line.split(":")[0] for line in entry["schema"]), strict=True):
            described = entry["descriptions"].get(name)
            print(f"      {line:<{width}}  {described}" if described else f"      {line}")
    if info["stills"]:
        print(f"  {info['stills']} stills of the live source in stills/ (what its page draws)")
    if info["source_gaps"]:
        print(f"  the source skipped or lost frames {info['source_gaps']} times (manifest: stream_gaps)")
    for change in info["view_changes"]:
        if change.get("view_epoch") is not None and not change["camera_moved"]:
            print(f"  frame {change['frame']}: the camera's new view adopted as view {change['view_epoch']}")
        else:
            what = (
                "left its calibrated view" if change["camera_moved"] else "came back to its calibrated view"
            )
            print(f"  frame {change['frame']}: the camera {what}")
    return 0
