"""The kinematic plugin as a stream: on a long stop-and-go track every event comes out soon
after its end, and what the plugin keeps per track stays bounded by its windows."""

import numpy as np

from traffic3d.core.actev.names import STARTS, STOPS
from traffic3d.core.testing import feed_events, track_frames
from traffic3d.plugins.kinematic import KinematicEvents

from .test_linear_rules import _profile
from .test_synthetic_events import pinned_kinematic

FPS = 30.0
CYCLES = 25
# at rest 3 s, pull away at 1.5 m/s^2 to 6 m/s, cruise 3 s, brake at 1.5 m/s^2 to rest
CYCLE = [(3.0, 0.0), (4.0, 1.5), (3.0, 0.0), (4.0, -1.5)]


def _buffers(plugin: KinematicEvents) -> int:
    """Samples, runs and held candidates the plugin holds for its one track."""
    (track,) = plugin.tracks.values()
    kinematics = track.kinematics
    held = 0
    for runs in (track.turn.runs, track.linear.runs):
        held += len(runs.history) + sum(len(r.before) + len(r.after) for r in runs.pending)
        if runs.run is not None:
            held += len(runs.run.before)
    return kinematics.held_samples + held + len(track.linear.held) + len(track.linear.held_starts)


def test_a_long_stop_and_go_track_streams_with_bounded_memory():
    config = pinned_kinematic()
    plugin = KinematicEvents(config)
    x = np.cumsum(_profile(*(CYCLE * CYCLES))) / FPS
    sizes: list[int] = []

    def look(f: int) -> None:
        if f % 50 == 0:
            sizes.append(_buffers(plugin))

    events = feed_events(plugin, track_frames([(xf, 0.0) for xf in x]), FPS, after_frame=look)
    kinds = [e.event_type for e in events]
    assert kinds.count(STARTS) == CYCLES and kinds.count(STOPS) == CYCLES
    # out as soon as the end is known: a stop needs settle_s after it, plus the windows' lag
    lag_frames = (config.settle_s + config.velocity_span_max_s / 2 + config.window_s) * FPS + 2
    assert all(e.frame - e.end_frame <= lag_frames for e in events)
    # bounded: the buffers of the last cycles are no larger than those of the first ones
    assert max(sizes[len(sizes) // 2 :]) <= max(sizes[: len(sizes) // 2])
    assert max(sizes) < 4 * (256 + 2 * config.settle_s * FPS + config.velocity_span_max_s * FPS)
