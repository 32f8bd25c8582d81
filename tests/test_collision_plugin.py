"""The `collision` plugin on hand-made ground states: what it predicts, and which states it must
leave out because they do not describe one vehicle with measured motion."""

import math

import numpy as np
import pytest

from traffic3d.core.geometry.polygons import box_footprint
from traffic3d.core.hooks import StreamInfo
from traffic3d.plugins.collision import CollisionConfig, CollisionEvents
from traffic3d.schemas import FrameMeta, GroundState

FPS = 30.0


def _state(track_id, f, x, vx, length=4.5, footprint=True, velocity=True, vx_jump=0.0):
    """A vehicle on the x axis at frame f: x and vx at frame 0, constant velocity (plus `vx_jump`
    added to the reported velocity on odd frames)."""
    vx_reported = vx + (vx_jump if f % 2 else 0.0)
    centre = np.array([x + vx * f / FPS, 0.0])
    heading = 0.0 if vx >= 0 else math.pi
    return GroundState(
        frame=f,
        track_id=track_id,
        valid=True,
        x_m=float(centre[0]),
        y_m=0.0,
        vx_mps=vx_reported if velocity else None,
        vy_mps=0.0 if velocity else None,
        speed_mps=abs(vx_reported) if velocity else None,
        heading_rad=heading,
        position_sigma_m=0.1,
        footprint_m=[tuple(p) for p in box_footprint(centre, heading, length, 1.8).tolist()]
        if footprint
        else None,
    )


def _events(make_a, make_b, frames=60):
    plugin = CollisionEvents(CollisionConfig())
    plugin.traffic3d_stream_start(StreamInfo("t", FPS, 1280, 720))
    events = []
    for f in range(frames):
        meta = FrameMeta(frame=f, source="t", timestamp_s=f / FPS, width_px=1280, height_px=720)
        events += plugin.traffic3d_detect_events(meta, [make_a(f), make_b(f)])
    return events


# two cars 40 m apart driving at each other at 10 m/s each: contact after about 1.8 s
HEAD_ON = {"a": {"x": 0.0, "vx": 10.0}, "b": {"x": 40.0, "vx": -10.0}}


@pytest.mark.parametrize(
    ("case", "b_extra", "expected"),
    [
        ("both measured", {}, 1),
        ("b has no velocity yet: unknown motion, not at rest", {"velocity": False}, 0),
        ("b's footprint is 30 m long: merged vehicles", {"length": 30.0}, 0),
        ("b's velocity jumps 5 m/s between frames: a jumping box", {"vx_jump": 5.0}, 0),
        ("b is a 16 m articulated truck", {"length": 16.0}, 1),
    ],
)
def test_only_measured_single_vehicles_are_predicted(case, b_extra, expected):
    events = _events(
        lambda f: _state(1, f, **HEAD_ON["a"]),
        lambda f: _state(2, f, **HEAD_ON["b"], **b_extra),
    )
    assert len(events) == expected, case
    if expected:
        (event,) = events
        assert event.track_ids == [1, 2] and event.attributes["time_to_contact_s"] <= 1.5


def test_a_car_following_another_at_the_same_speed_is_not_a_collision():
    events = _events(lambda f: _state(1, f, 0.0, 25.0), lambda f: _state(2, f, 12.0, 25.0))
    assert events == []
