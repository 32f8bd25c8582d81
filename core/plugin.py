"""Everything a plugin author needs, from one place: `from traffic3d.core.plugin import ...`.

A plugin imports from here and from nothing else of traffic3d, so the layout behind it may
change without breaking plugins. What is here is the contract:

* `hookimpl`, the marker of a hook implementation (the hooks themselves: `traffic3d.core.hooks`);
* `StreamInfo`, what `traffic3d_stream_start` is told about the stream;
* `ConfigPath`, a settings field holding a path relative to the config file;
* the records a stage receives and returns, and `SCHEMA_VERSION`;
* the errors a plugin raises for its user (one line each on the command line) and the warning
  it gives when something should be known but need not stop the run.
"""

from traffic3d.core.errors import (
    CalibrationError,
    ConfigError,
    FormatError,
    PluginError,
    SourceError,
    Traffic3dError,
    Traffic3dWarning,
)
from traffic3d.core.hooks import StreamInfo, hookimpl
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.schemas import (
    SCHEMA_VERSION,
    Detection,
    Event,
    FrameMeta,
    GroundState,
    Record,
    Track,
    TrackState,
)

__all__ = [
    "SCHEMA_VERSION",
    "CalibrationError",
    "ConfigError",
    "ConfigPath",
    "Detection",
    "Event",
    "FormatError",
    "FrameMeta",
    "GroundState",
    "PluginError",
    "Record",
    "SourceError",
    "StreamInfo",
    "Track",
    "TrackState",
    "Traffic3dError",
    "Traffic3dWarning",
    "hookimpl",
]
