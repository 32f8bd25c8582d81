"""The road vehicles the collision rules watch: each frame's shape of a track (footprint,
velocity, whether a prediction may use it) and what is remembered of it."""

import math

import numpy as np
import pytest

from traffic3d.core.geometry.polygons import box_footprint
from traffic3d.core.kinematics.road_vehicles import RoadVehicles, VehicleLimits
from traffic3d.schemas import GroundState

FPS = 30.0
LIMITS = VehicleLimits(
    max_speed_mps=60.0,
    max_length_m=25.0,
    max_width_m=3.0,
    max_accel_mps2=9.81,
    accel_span_s=0.25,
    heading_min_speed_mps=1.0,
    default_length_m=4.5,
    default_width_m=1.8,
    footprints_s=1.5,
    velocities_s=3.0,
)


def _state(f, vx, vy=0.0, footprint=None, x=0.0):
    return GroundState(
        frame=f,
        track_id=1,
        valid=True,
        x_m=x,
        y_m=0.0,
        vx_mps=vx,
        vy_mps=vy,
        speed_mps=None if vx is None else math.hypot(vx, vy),
        footprint_m=footprint,
    )


def _shapes(velocities, footprint=None):
    road = RoadVehicles(LIMITS)
    return [road.shape(_state(f, *v, footprint=footprint), f / FPS) for f, v in enumerate(velocities)]


def test_a_velocity_is_predictable_once_it_has_held_for_the_span():
    shapes = _shapes([(10.0,)] * 12)
    first = next(k for k, s in enumerate(shapes) if s.predictable)
    assert first == round(0.25 * FPS)
    assert all(s.predictable for s in shapes[first:])


def test_a_velocity_swinging_faster_than_tyres_allow_is_not_predictable():
    shapes = _shapes([(10.0,) if f % 2 else (16.0,) for f in range(20)])  # 6 m/s in a frame
    assert not any(s.predictable for s in shapes)


@pytest.mark.parametrize(
    ("velocity", "footprint", "shaped"),
    [
        ((70.0,), None, False),  # 252 km/h: a tracking artefact
        ((10.0,), box_footprint(np.zeros(2), 0.0, 30.0, 2.0).tolist(), False),  # a merged blob
        ((10.0,), box_footprint(np.zeros(2), 0.0, 4.5, 1.8).tolist(), True),
        ((None,), None, True),  # no velocity yet: a default square
    ],
    ids=["too fast", "too long", "a car", "unmeasured"],
)
def test_what_has_a_shape(velocity, footprint, shaped):
    road = RoadVehicles(LIMITS)
    vx = velocity[0]
    state = _state(0, vx, None if vx is None else 0.0, footprint=footprint)
    assert (road.shape(state, 0.0) is not None) == shaped


def test_a_vehicle_at_rest_keeps_the_heading_of_its_last_motion():
    road = RoadVehicles(LIMITS)
    road.shape(_state(0, 0.0, 5.0), 0.0)  # driving north
    shape = road.shape(_state(1, 0.0, 0.0), 1 / FPS)  # at rest
    assert shape.heading_rad == pytest.approx(math.pi / 2)
    sides = np.ptp(shape.footprint, axis=0)
    assert sides == pytest.approx([1.8, 4.5])  # its default rectangle lies along y


def test_the_past_and_the_settled_velocity():
    road = RoadVehicles(LIMITS)
    for f in range(60):
        road.shape(_state(f, 10.0, x=10.0 * f / FPS), f / FPS)
    vehicle = road.vehicles[1]
    past = vehicle.past()
    assert past.ages_s.max() == pytest.approx(1.5, abs=1 / FPS) and past.ages_s.min() == 0.0
    assert vehicle.settled_velocity(59 / FPS, 0.5, 1.0) == pytest.approx([10.0, 0.0])
    assert [t for t, _ in vehicle.velocities_after(57 / FPS, 3)] == pytest.approx([58 / FPS, 59 / FPS])
    assert road.forget(10.0, 1.0) and not road.vehicles
