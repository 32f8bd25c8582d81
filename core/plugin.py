"""Everything a plugin author needs, from one place: `from traffic3d.core.plugin import ...`.

A plugin imports from here and from nothing else of traffic3d, so the layout behind it may
change without breaking plugins. What is here is the contract:

* `hookimpl`, the marker of a hook implementation (the hooks themselves: `traffic3d.core.hooks`);
* `StreamInfo`, what `traffic3d_stream_start` is told about the stream;
* `ConfigPath`, a settings field holding a path relative to the config file;
* the records a stage receives and returns, and `SCHEMA_VERSION`;
* the errors a plugin raises for its user (one line each on the command line) and the warning
  it gives when something should be known but need not stop the run;
* a typing Protocol per stage (`DetectorPlugin`, `TrackerPlugin`, `ProjectorPlugin`,
  `EventPlugin`): a plugin class type-checks against its stage's, and the loader refuses a hook
  that asks for an argument its stage does not give, naming the file.
"""

from typing import TYPE_CHECKING, Protocol, runtime_checkable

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

if TYPE_CHECKING:
    import numpy as np


@runtime_checkable
class DetectorPlugin(Protocol):
    """A detector: objects in each frame's image (see `traffic3d.core.hooks.traffic3d_detect`)."""

    name: str

    def traffic3d_detect(self, frame: FrameMeta, image: "np.ndarray | None") -> list[Detection]:
        """This frame's vehicles (`traffic3d.core.hooks.traffic3d_detect`)."""


@runtime_checkable
class TrackerPlugin(Protocol):
    """A tracker: tracks from each frame's detections (`traffic3d_track`)."""

    name: str

    def traffic3d_track(self, frame: FrameMeta, detections: list[Detection]) -> list[Track]:
        """Every track alive after this frame (`traffic3d.core.hooks.traffic3d_track`)."""


@runtime_checkable
class ProjectorPlugin(Protocol):
    """A projector: each confirmed track on the road plane (`traffic3d_project`)."""

    name: str

    def traffic3d_project(self, frame: FrameMeta, tracks: list[Track]) -> list[GroundState]:
        """Each confirmed track on the road (`traffic3d.core.hooks.traffic3d_project`)."""


@runtime_checkable
class EventPlugin(Protocol):
    """An event detector: the events whose end became known at this frame
    (`traffic3d_detect_events`); at the stream's end, those still open (`traffic3d_stream_end`)."""

    name: str

    def traffic3d_detect_events(self, frame: FrameMeta, states: list[GroundState]) -> list[Event]:
        """The events decided at this frame (`traffic3d.core.hooks.traffic3d_detect_events`)."""


STAGE_PROTOCOLS: dict[str, type] = {
    "detector": DetectorPlugin,
    "tracker": TrackerPlugin,
    "projector": ProjectorPlugin,
    "events": EventPlugin,
}
"""The Protocol of each stage, by the stage's name in a run config."""

__all__ = [
    "SCHEMA_VERSION",
    "STAGE_PROTOCOLS",
    "CalibrationError",
    "ConfigError",
    "ConfigPath",
    "Detection",
    "DetectorPlugin",
    "Event",
    "EventPlugin",
    "FormatError",
    "FrameMeta",
    "GroundState",
    "PluginError",
    "ProjectorPlugin",
    "Record",
    "SourceError",
    "StreamInfo",
    "Track",
    "TrackState",
    "TrackerPlugin",
    "Traffic3dError",
    "Traffic3dWarning",
    "hookimpl",
]
