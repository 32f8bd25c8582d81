"""The `traffic3d` subcommands, one module each: its `HELP` line (and `DESCRIPTION`, where it has
one), `add_arguments(parser)` and `main(args) -> int`. `core/cli.py` builds the command line
from them in the order of `COMMANDS`; a command's heavy imports wait inside its `main`."""

COMMANDS = (
    "run",
    "rerun",
    "plugins",
    "calibrate",
    "demo",
    "models",
    "render",
    "synth",
    "score",
    "serve",
    "fleet",
    "query",
    "inspect",
    "bench",
)
"""The subcommands in the order `traffic3d --help` lists them; each is `core/commands/<name>.py`."""
