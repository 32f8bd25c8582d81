"""Time to contact, post-encroachment time and gap time on footprints with known answers."""

import math

import numpy as np
import pytest

from traffic3d.core.geometry.polygons import box_footprint
from traffic3d.core.kinematics.conflicts import (
    crossing_angle_rad,
    gap_times,
    in_one_lane,
    post_encroachment_time,
    steered_clear,
    times_to_contact,
)


def _car(x, y=0.0, heading=0.0):
    return box_footprint(np.array([x, y]), heading, 4.0, 2.0)


@pytest.mark.parametrize(
    ("b_x", "va", "vb", "expected"),
    [
        (20.0, 10.0, -10.0, 0.8),  # 16 m of gap closed at 20 m/s
        (20.0, 10.0, 10.0, None),  # same speed: never
        (20.0, 0.0, 10.0, None),  # driving away
        (3.0, 0.0, 0.0, 0.0),  # already touching
        (60.0, 10.0, -10.0, None),  # 56 m apart: beyond a 2 s horizon
    ],
    ids=["head on", "following", "opening", "in contact", "out of reach"],
)
def test_times_to_contact(b_x, va, vb, expected):
    a, b = _car(0.0)[None], _car(b_x)[None]
    (ttc,) = times_to_contact(a, np.array([[va, 0.0]]), b, np.array([[vb, 0.0]]), 2.0, 0.05, 0.0)
    if expected is None:
        assert math.isnan(ttc)
    else:
        assert ttc == pytest.approx(expected, abs=0.05)


def test_many_pairs_at_once_give_what_each_gives_alone():
    rng = np.random.default_rng(0)
    a = np.array([_car(x) for x in rng.uniform(-5, 5, 12)])
    b = np.array([_car(x, y) for x, y in rng.uniform(5, 30, (12, 2))])
    va, vb = rng.uniform(-15, 15, (12, 2)), rng.uniform(-15, 15, (12, 2))
    together = times_to_contact(a, va, b, vb, 2.0, 0.05, 0.1)
    alone = [
        times_to_contact(a[k : k + 1], va[k : k + 1], b[k : k + 1], vb[k : k + 1], 2.0, 0.05, 0.1)[0]
        for k in range(12)
    ]
    assert np.array_equal(np.isnan(together), np.isnan(alone))
    assert np.allclose(together[~np.isnan(together)], np.array(alone)[~np.isnan(together)])


def test_post_encroachment_time_is_the_age_of_the_youngest_touched_footprint():
    now = _car(0.0, 0.0, math.pi / 2)
    past = np.array([_car(x) for x in (0.0, 5.0, 10.0)])  # the other car 1.0, 0.5 and 0 s ago
    ages = np.array([1.0, 0.5, 0.0])
    assert post_encroachment_time(now, past, ages, 0.0) == pytest.approx(1.0)
    assert post_encroachment_time(_car(40.0), past, ages, 0.0) is None


@pytest.mark.parametrize(
    ("a", "b", "expected_deg"),
    [(0, 90, 90), (0, 180, 0), (10, 200, 10), (45, -45, 90), (0, 30, 30)],
)
def test_crossing_angle_treats_paths_as_lines(a, b, expected_deg):
    assert math.degrees(crossing_angle_rad(math.radians(a), math.radians(b))) == pytest.approx(expected_deg)


# A (4 m x 2 m) drives east at 10 m/s, its centre 10 m west of the origin; B drives north on
# x = 0, its centre `b_back` m south: the area where the paths cross is the 2 m x 2 m square
# at the origin, which A occupies from 0.7 s to 1.3 s and B from (b_back - 3) / vb on
@pytest.mark.parametrize(
    ("b_back", "vb", "expected_gap", "expected_entry"),
    [
        (20.0, 10.0, 0.4, 1.7),  # enters 0.4 s after A clears
        (19.0, 5.0, None, None),  # slower: enters in 3.2 s, beyond a 3 s horizon
        (12.0, 10.0, None, None),  # in the square while A is: a contact, not a gap
        (-8.0, 10.0, None, None),  # north of the square and driving away
    ],
    ids=["just behind", "beyond the horizon", "overlapping", "gone"],
)
def test_gap_time_is_the_predicted_time_between_one_clearing_and_the_other_entering(
    b_back, vb, expected_gap, expected_entry
):
    a, b = _car(-10.0)[None], _car(0.0, -b_back, math.pi / 2)[None]
    (gap,), (entry,) = gap_times(a, np.array([[10.0, 0.0]]), b, np.array([[0.0, vb]]), 3.0)
    if expected_gap is None:
        assert math.isnan(gap) and math.isnan(entry)
    else:
        assert (gap, entry) == pytest.approx((expected_gap, expected_entry))


def test_gap_time_is_the_same_for_either_order_and_any_rotation_of_the_road():
    a, b = _car(-10.0), _car(0.0, -20.0, math.pi / 2)
    va, vb = np.array([10.0, 0.0]), np.array([0.0, 10.0])
    turn = np.array([[math.cos(0.7), -math.sin(0.7)], [math.sin(0.7), math.cos(0.7)]])
    cases = [(a, va, b, vb), (b, vb, a, va), (a @ turn.T, turn @ va, b @ turn.T, turn @ vb)]
    gaps = [gap_times(p[None], vp[None], q[None], vq[None], 3.0)[0][0] for p, vp, q, vq in cases]
    assert gaps == pytest.approx([0.4, 0.4, 0.4])


@pytest.mark.parametrize(
    ("stop_a_m", "expected"),
    [
        (None, 1.4),  # at constant speed it closes the 7 m gap in 1.4 s
        (5.0, None),  # stopping after 5 m, 2 m short of the car at rest ahead
        (8.0, 1.4),  # stopping after 8 m: it reaches the car ahead before it stops
    ],
    ids=["constant speed", "stops short", "stops too late"],
)
def test_a_vehicle_braking_to_rest_is_predicted_to_stop_where_its_braking_stops_it(stop_a_m, expected):
    """A car at 5 m/s, 7 m behind a car at rest (the tail of a queue)."""
    a, b = _car(0.0)[None], _car(11.0)[None]
    stop_a = None if stop_a_m is None else np.array([stop_a_m])
    (ttc,) = times_to_contact(
        a, np.array([[5.0, 0.0]]), b, np.zeros((1, 2)), 2.0, 0.05, 0.0, stop_a, np.array([np.inf])
    )
    if expected is None:
        assert math.isnan(ttc)
    else:
        assert ttc == pytest.approx(expected, abs=0.05)


def test_a_vehicle_stopping_before_the_crossing_has_no_gap_time():
    """B, 20 m short of A's road at 10 m/s, stops after 10 m (a stop line): it never enters."""
    a, b = _car(-10.0)[None], _car(0.0, -20.0, math.pi / 2)[None]
    va, vb = np.array([[10.0, 0.0]]), np.array([[0.0, 10.0]])
    (gap,), _ = gap_times(a, va, b, vb, 3.0)
    assert gap == pytest.approx(0.4)
    (gap,), (entry,) = gap_times(a, va, b, vb, 3.0, np.array([np.inf]), np.array([10.0]))
    assert math.isnan(gap) and math.isnan(entry)


def _moving(x, y, heading_deg, speed_mps):
    heading = math.radians(heading_deg)
    return _car(x, y, heading), speed_mps * np.array([math.cos(heading), math.sin(heading)])


@pytest.mark.parametrize(
    ("a", "b", "clear"),
    [
        ((0.0, -2.8, 12.0, 11.0), (40.0, 1.75, 180.0, 11.8), True),
        ((0.0, -1.5, 25.0, 11.0), (40.0, 1.75, 180.0, 11.8), False),
        ((0.0, 0.0, 0.0, 10.0), (10.0, 0.0, 0.0, 5.0), False),
        ((0.0, 0.0, 0.0, 10.0), (10.0, -10.0, 90.0, 10.0), False),
        ((0.0, 0.0, 8.0, 10.0), (10.0, 4.5, 0.0, 0.0), True),
        ((0.0, 0.0, 14.0, 10.0), (10.0, 4.5, 0.0, 0.0), False),
    ],
    ids=[
        "a lane change toward the centre line, oncoming traffic a lane beyond",
        "a swerve at 25 degrees, 0.5 m short of the oncoming lane",
        "nose to tail in one lane",
        "crossing at right angles",
        "drifting at 1.4 m/s toward a car at rest 0.8 m beyond its path",
        "headed into a car at rest beside the road",
    ],
)
def test_side_by_side_pairs_an_ordinary_steer_keeps_apart_are_clear(a, b, clear):
    """At 2 m/s^2 of steering, a drift of v m/s toward the other stops within v^2 / 4 m: the
    lane change's 2.3 m/s within 1.3 m of the 2.2 m across it to the oncoming car (which
    at constant velocity it reaches in 1.6 s), the swerve's 4.6 m/s not within 0.5 m."""
    (fa, va), (fb, vb) = _moving(*a), _moving(*b)
    held = b if b[3] > 0 else a  # the lane: the oncoming car's, the crossing car's, or the mover's
    lane = np.array([[math.cos(math.radians(held[2])), math.sin(math.radians(held[2]))]])
    (result,) = steered_clear(fa[None], va[None], fb[None], vb[None], lane, 2.0, math.radians(30.0), 1.0)
    assert bool(result) is clear
    if clear and b[3] > 0:
        (ttc,) = times_to_contact(fa[None], va[None], fb[None], vb[None], 2.0, 0.05, 0.0)
        assert ttc < 2.0  # at constant velocity they meet


@pytest.mark.parametrize(
    ("b", "expected"),
    [
        ((12.0, 0.0, 0.0, 8.0), True),
        ((12.0, 0.5, 20.0, 6.0), True),
        ((12.0, 3.5, 0.0, 8.0), False),
        ((12.0, 0.0, 180.0, 8.0), False),
        ((12.0, 0.0, 90.0, 8.0), False),
        ((12.0, 0.0, 0.0, 0.0), False),
    ],
    ids=[
        "the car ahead in the lane",
        "the car ahead turning off it",
        "the car ahead in the next lane",
        "an oncoming car in the lane",
        "a car crossing the lane ahead",
        "a car at rest ahead",
    ],
)
def test_a_vehicle_behind_another_in_its_lane_is_in_one_lane_with_it(b, expected):
    (fa, va), (fb, vb) = _moving(0.0, 0.0, 0.0, 10.0), _moving(*b)
    (result,) = in_one_lane(fa[None], va[None], fb[None], vb[None], math.radians(30.0), 1.0)
    assert bool(result) is expected
