"""`traffic3d serve TARGET [--host H] [--port P] [--token T] [--alerts RULES.yaml]`: the
operator's web page over a run directory, a run config (run while served), an archive or a
fleet file (`core/serve/`)."""

import argparse
from pathlib import Path

HELP = "the operator's web page over a run (live or finished)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d serve`."""
    p.add_argument(
        "target",
        type=Path,
        help="a run directory, a run config (run while served), an archive or a fleet file",
    )
    p.add_argument("--host", default="127.0.0.1", help="bind here (default: this machine only)")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--token", help="required of every request; made and printed when --host is not local")
    p.add_argument("--alerts", type=Path, help="webhook rules per event type (YAML)")
    p.add_argument("--force", action="store_true", help="a config: replace a run already in its directory")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d serve` with the parsed arguments; returns the exit code."""
    from traffic3d.core.serve.extra import require_serve_extra

    require_serve_extra("traffic3d serve")
    from traffic3d.core.serve.server import serve

    serve(args.target, args.host, args.port, args.token, args.alerts, args.force)
    return 0
