"""traffic3d core: the runtime (hooks, loader, config, event log, sources, runner, CLI,
benchmarks) and the libraries the plugins share."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("traffic3d")
except PackageNotFoundError:  # running from a checkout that is not installed
    __version__ = "0+unknown"
