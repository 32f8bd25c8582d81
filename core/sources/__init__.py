"""Frame sources: a video file, a folder of images, a camera, a stream URL, a synthetic pattern,
and a timeline without pixels (for annotation-driven runs).

Each yields `(FrameMeta, image)` in frame order. `SourceConfig` is the `source:` block of a run
config, told apart by its `kind`.
"""

import os

# FFmpeg's and OpenCV's own complaints ("moov atom not found", "can't open by name") would
# precede our one-line errors; ours say what failed. Set before the first capture opens; a
# user's own setting wins.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")

from pathlib import Path
from typing import Annotated

from pydantic import Field

from traffic3d.core.sources.base import Source
from traffic3d.core.sources.capture import CameraSourceConfig, LiveCaptureSource, UrlSourceConfig
from traffic3d.core.sources.images import ImageFolderSource, ImagesSourceConfig
from traffic3d.core.sources.synthetic import SyntheticSource, SyntheticSourceConfig
from traffic3d.core.sources.timeline import TimelineSource, TimelineSourceConfig
from traffic3d.core.sources.video import VideoFileSource, VideoSourceConfig
from traffic3d.core.sources.view_guard import GuardedSourceConfig, ViewGuard

SourceConfig = Annotated[
    VideoSourceConfig
    | ImagesSourceConfig
    | CameraSourceConfig
    | UrlSourceConfig
    | SyntheticSourceConfig
    | TimelineSourceConfig,
    Field(discriminator="kind"),
]


def open_source(config: SourceConfig) -> Source:
    """Open the source a config describes, with its view guard where it has pixels and the
    guard is on; raises SourceError naming it when it cannot."""
    source = _opened(config)
    if isinstance(config, GuardedSourceConfig) and config.view_guard.enabled:
        source.view_guard = ViewGuard(config.view_guard, source.description)
    return source


def _opened(config: SourceConfig) -> Source:
    match config:
        case VideoSourceConfig():
            return VideoFileSource(config)
        case ImagesSourceConfig():
            return ImageFolderSource(config)
        case CameraSourceConfig() | UrlSourceConfig():
            return LiveCaptureSource(config)
        case SyntheticSourceConfig():
            return SyntheticSource(config)
        case TimelineSourceConfig():
            return TimelineSource(config)
    raise TypeError(f"no source for {config!r}")


__all__ = ["Path", "Source", "SourceConfig", "open_source"]
