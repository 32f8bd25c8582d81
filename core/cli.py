"""The `traffic3d` command line: one subcommand per module of `core/commands/`.

    traffic3d run CONFIG [-o RUN_DIR] [--set k=v ...] [--force]
    traffic3d run --resume RUN_DIR
    traffic3d rerun RUN_DIR --from {tracker,projector,events} -o NEW_RUN_DIR [--set k=v ...]
    traffic3d plugins
    traffic3d inspect RUN_DIR
    traffic3d score --ref R --sys S --file-index F --activity-index A [--protocol P] -o OUT
    traffic3d bench overhead [-o OUT]

User errors print one line on stderr and exit with code 2; a run stopped by a signal exits
with 128 + the signal's number after closing its logs.
"""

import argparse
import importlib
import os
import sys
import warnings
from pathlib import Path
from types import ModuleType

from traffic3d.core import __version__
from traffic3d.core.commands import COMMANDS
from traffic3d.core.errors import Traffic3dError
from traffic3d.core.runtime.interrupts import RunInterrupted


def _command(name: str) -> ModuleType:
    return importlib.import_module(f"traffic3d.core.commands.{name}")


def _parser(argv: list[str]) -> argparse.ArgumentParser:
    """The command line; with a command named in `argv`, only that command's module is
    imported (each module's own imports are what a command costs to start), else every one, for
    the list of them."""
    named = next((a for a in argv if not a.startswith("-")), None)
    names = [named] if named in COMMANDS else COMMANDS
    parser = argparse.ArgumentParser(
        prog="traffic3d",
        description="Traffic events (turns, U-turns, starts, stops, stopped vehicles, near misses, "
        "collisions) from fixed-camera video, by kinematic rules on the road plane: run a config, "
        "resume or rerun a run, inspect it, render it, score it, calibrate a camera, benchmark.",
    )
    parser.add_argument("--version", action="version", version=f"traffic3d {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    for name in names:
        module = _command(name)
        sub = commands.add_parser(name, help=module.HELP, description=getattr(module, "DESCRIPTION", None))
        module.add_arguments(sub)
    return parser


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"traffic3d: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    """The `traffic3d` command: parse `argv`, run the command, and turn a user error into one line on stderr
    and exit code 2 (an interrupt into 128 + its signal)."""
    argv = sys.argv[1:] if argv is None else argv
    args = _parser(argv).parse_args(argv)
    if getattr(args, "overrides", None):  # a path typed on the command line means the working directory
        from traffic3d.core.runtime.config import paths_from

        args.overrides = paths_from(args.overrides, Path.cwd())
    warnings.formatwarning = _one_line_warning
    try:
        return _command(args.command).main(args)
    except BrokenPipeError:
        # the reader went away (`inspect --json | head`): stop quietly, as Unix tools do
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except RunInterrupted as exc:
        print(f"traffic3d: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except Traffic3dError as exc:
        print(f"traffic3d: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("traffic3d: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # an output that cannot be written: read-only, a file, a full disk
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"traffic3d: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
