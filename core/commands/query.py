"""`traffic3d query ARCHIVE "SQL" [--format table|csv|json]`: DuckDB SQL over every run of an
archive folder (`core/archive/`)."""

import argparse
from pathlib import Path

HELP = "SQL (DuckDB) over every run of an archive folder"
DESCRIPTION = "Views: runs, frames, detections, tracks, ground, events (each with run_id and camera)."


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d query`."""
    p.add_argument("archive", type=Path, help="a folder of run directories, at any depth")
    p.add_argument("sql", help='e.g. "SELECT camera, event_type, count(*) FROM events GROUP BY ALL"')
    p.add_argument("--format", choices=["table", "csv", "json"], default="table")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d query` with the parsed arguments; returns the exit code."""
    from traffic3d.core.archive.printing import print_rows
    from traffic3d.core.archive.query import query

    columns, rows = query(args.archive, args.sql)
    print_rows(columns, rows, args.format)
    return 0
