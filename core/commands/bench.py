"""`traffic3d bench NAME [OPTIONS]`: a benchmark, with its own parser and entry point from its
module (`core/bench/<name>.py`); `traffic3d bench NAME --help` lists its options."""

import argparse
import importlib
import sys
from pathlib import Path

from traffic3d.core.bench import BENCHES

HELP = "benchmarks that print their figures"
DESCRIPTION = "Each benchmark has its own options: traffic3d bench NAME --help."


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench`."""
    p.add_argument(
        "name", nargs="?", choices=sorted(BENCHES), metavar="NAME", help=", ".join(sorted(BENCHES))
    )
    p.add_argument("options", nargs=argparse.REMAINDER, metavar="OPTIONS", help="the benchmark's own options")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench` with the parsed arguments; returns the exit code."""
    from traffic3d.core.runtime.config import paths_from

    if args.name is None:  # no benchmark named: say which there are, and what each measures
        width = max(map(len, BENCHES))
        lines = [f"  {name:<{width}}  {_help(name)}" for name in sorted(BENCHES)]
        print("traffic3d bench NAME [OPTIONS], NAME one of:\n" + "\n".join(lines), file=sys.stderr)
        return 2
    module = importlib.import_module(f"traffic3d.core.bench.{BENCHES[args.name]}")
    parser = argparse.ArgumentParser(prog=f"traffic3d bench {args.name}", description=module.HELP)
    module.add_arguments(parser)
    options = parser.parse_args(args.options)
    if getattr(options, "overrides", None):
        options.overrides = paths_from(options.overrides, Path.cwd())
    return module.main(options)


def _help(name: str) -> str:
    """A benchmark's one line, read from its module without importing what its `main` needs."""
    return str(getattr(importlib.import_module(f"traffic3d.core.bench.{BENCHES[name]}"), "HELP", ""))
