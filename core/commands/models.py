"""`traffic3d models list` / `traffic3d models fetch NAME`: the known model files, where they are
looked for, and a download checked against its SHA-256 (`core/models/store.py`)."""

import argparse
from pathlib import Path

HELP = "model files: list them, fetch one"
DESCRIPTION = (
    "Model files live in $TRAFFIC3D_MODELS, else ~/.cache/traffic3d/models "
    "($XDG_CACHE_HOME/traffic3d/models); a plugin's model setting names any other file."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d models`."""
    models = p.add_subparsers(dest="models_command", required=True)
    models.add_parser("list", help="the known models and where they are looked for")
    m = models.add_parser("fetch", help="download a known model with its SHA-256 checked")
    m.add_argument("name")
    m.add_argument("--dir", type=Path, help="where to put it (default: the models directory)")
    m.add_argument("--url", help="download from here instead (the checksum is still checked)")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d models` with the parsed arguments; returns the exit code."""
    from traffic3d.core.models.store import MODELS, fetch, models_dir

    if args.models_command == "list":
        for m in MODELS.values():
            path = models_dir() / m.filename
            print(
                f"{m.name}: {m.filename}, {m.size_bytes} bytes, sha256 {m.sha256[:16]}..., {m.licence}; {'present' if path.is_file() else 'absent'} at {path}"
            )
        return 0
    path = fetch(args.name, args.dir, args.url)
    print(f"{args.name}: {path}")
    return 0
