"""Helpers for testing event plugins, ours and a plugin author's: feed one ground states frame
by frame, the way the runner does, and get its events back.

    from traffic3d.core.testing import feed_events, track_frames
    events = feed_events(MyEvents(MyConfig()), track_frames(xy, lead=60))
"""

from collections.abc import Callable, Iterable, Sequence

import pluggy

from traffic3d.core import hooks
from traffic3d.core.hooks import PROJECT, StreamInfo
from traffic3d.schemas import Event, FrameMeta, GroundState


def feed_events(
    plugins,
    frames: Iterable[list[GroundState]],
    fps: float = 30.0,
    size: tuple[int, int] = (1280, 720),
    source: str = "test",
    after_frame: Callable[[int], None] | None = None,
) -> list[Event]:
    """Stream start, one `traffic3d_detect_events` per frame (numbered from 0, timed at
    frame / fps), stream end: every event reported, in order. `plugins` is one event plugin or
    several side by side; they are called through pluggy as the runner calls them (a method
    without its `hookimpl` marker is never called), their events concatenated frame by frame.
    `after_frame(f)` is called after each frame's hook, to look into a plugin mid-stream."""
    pm = pluggy.PluginManager(PROJECT)
    pm.add_hookspecs(hooks)
    for plugin in plugins if isinstance(plugins, list | tuple) else [plugins]:
        pm.register(plugin)
    pm.check_pending()
    width, height = size
    pm.hook.traffic3d_stream_start(stream=StreamInfo(source, fps, width, height))
    events: list[Event] = []
    meta = None
    for f, states in enumerate(frames):
        meta = FrameMeta(frame=f, source=source, timestamp_s=f / fps, width_px=width, height_px=height)
        for part in pm.hook.traffic3d_detect_events(frame=meta, states=states):
            events += part
        if after_frame is not None:
            after_frame(f)
    for part in pm.hook.traffic3d_stream_end(last_frame=meta):
        events += part or []
    return events


def track_frames(
    xy: Sequence[Sequence[float]], track_id: int = 1, sigma_m: float = 0.02, lead: int = 0
) -> list[list[GroundState]]:
    """One track's ground positions as per-frame state lists, with `lead` empty frames before
    and after it (so that its ends are the track's, not the stream's)."""
    frames: list[list[GroundState]] = [[] for _ in range(lead)]
    for k, (x, y) in enumerate(xy):
        f = lead + k
        frames.append(
            [
                GroundState(
                    frame=f,
                    track_id=track_id,
                    valid=True,
                    x_m=float(x),
                    y_m=float(y),
                    position_sigma_m=sigma_m,
                )
            ]
        )
    return frames + [[] for _ in range(lead)]
