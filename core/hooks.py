"""The hook chain: one hookspec per stage, plus the stream's start and end.

A run's plugin manager holds exactly the plugins its config names. Stages run in this order,
each called once per frame, in frame order:

    traffic3d_detect -> traffic3d_track -> traffic3d_project -> traffic3d_detect_events

The detector, tracker and projector hooks take exactly one implementation (`firstresult`);
several event detectors may run side by side and their events are concatenated.
Hooks receive records and must return new records; they must not mutate what they are given.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    import numpy as np

    from traffic3d.schemas import Detection, Event, FrameMeta, GroundState, Track

PROJECT = "traffic3d"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


class StreamInfo:
    """What a plugin is told about the stream at its start.

    `run_dir` is the run's folder, where a plugin may leave a file that says how to read its
    output (a projector leaves the camera it used, `camera.yaml`); None outside a run (a
    detector's worker process, a test).
    """

    def __init__(self, source: str, fps: float, width_px: int, height_px: int, run_dir: Path | None = None):
        self.source = source
        self.fps = fps
        self.width_px = width_px
        self.height_px = height_px
        self.run_dir = run_dir

    def in_run(self, run_dir: Path) -> StreamInfo:
        """The same stream, told to the plugins of the run in `run_dir`."""
        return StreamInfo(self.source, self.fps, self.width_px, self.height_px, run_dir)

    def __repr__(self) -> str:
        return f"StreamInfo({self.source!r}, fps={self.fps}, {self.width_px}x{self.height_px})"


@hookspec
def traffic3d_stream_start(stream: StreamInfo) -> None:
    """Called once for every plugin of the run, before its stage sees the first frame; returns
    nothing. A plugin that cannot work on this stream (a camera of another image size) raises
    ConfigError here, before any frame is read.

    Stateful plugins reset here. A resumed run starts each stage again: the tracker and later
    stages are replayed from the logged frames. The detector starts fresh, and is shown again the
    frames before the resume point that its class attribute `resume_warmup_frames` asks for
    (absent: none; None: every frame from the stream's start, for a model such as a background
    that remembers all it saw; or a function of the plugin's settings giving either), in the
    worker layout of the first part, its output dropped.
    """


@hookspec(firstresult=True)
def traffic3d_detect(frame: FrameMeta, image: np.ndarray | None) -> list[Detection]:
    """Called once per frame, in frame order, with the decoded BGR image (H x W x 3, uint8),
    or None when the source has no pixels (a `timeline` for annotation-driven runs).

    Return every object found in this frame (an empty list for none), each with
    `frame == frame.frame`. Must not keep references to `image` past the call.
    """


@hookspec(firstresult=True)
def traffic3d_track(frame: FrameMeta, detections: list[Detection]) -> list[Track]:
    """Called once per frame, in frame order, after detection.

    Return every track alive after this frame, tentative, confirmed or lost; the projector
    keeps the confirmed ones. Must not keep references to `detections` past the call.
    """


@hookspec(firstresult=True)
def traffic3d_project(frame: FrameMeta, tracks: list[Track]) -> list[GroundState]:
    """Called once per frame, in frame order, after tracking.

    Return one ground state per confirmed track: valid with a position in metres, or invalid
    with a reason (never a NaN).
    """


@hookspec
def traffic3d_detect_events(frame: FrameMeta, states: list[GroundState]) -> list[Event]:
    """Called once per frame, in frame order, for every event-detector plugin of the run.

    Return the events whose end became known at this frame (usually none), with
    `event.frame == frame.frame`. The lists of all event detectors are concatenated.
    """


@hookspec
def traffic3d_stream_end(last_frame: FrameMeta | None) -> list[Event] | None:
    """Called once for every plugin of the run after the last frame (None for an empty stream).

    Event detectors return the events still open at the end of the stream, stamped with
    `last_frame.frame`; every other plugin returns None after releasing what it holds.
    """
