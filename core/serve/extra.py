"""Whether the `serve` extra (FastAPI, uvicorn) is installed, asked before anything imports it,
so that a command that needs it says so in one line instead of a traceback."""

import importlib.util

from traffic3d.core.errors import ConfigError

PACKAGES = ("fastapi", "uvicorn")


def require_serve_extra(command: str) -> None:
    """A ConfigError naming the missing packages when `command` cannot serve its page."""
    missing = [name for name in PACKAGES if importlib.util.find_spec(name) is None]
    if missing:
        raise ConfigError(
            f"{command} needs FastAPI and uvicorn ({', '.join(missing)} missing): pip install -e '.[serve]'"
        )
