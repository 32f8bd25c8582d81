"""The `collision` plugin on hand-made ground states: near misses from predictions, collisions
only from contact with evidence (both at rest, an impulse, two boxes merging), the states it
must leave out, and the paper's rule as a setting."""

import math

import numpy as np
import pytest

from traffic3d.core.actev.names import COLLISION, NEAR_MISS
from traffic3d.core.geometry.polygons import box_footprint
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.testing import feed_events
from traffic3d.plugins.collision import IMPULSE, MERGE, REST, CollisionConfig, CollisionEvents
from traffic3d.schemas import FrameMeta, GroundState

FPS = 30.0


def _state(track_id, f, x, vx, length=4.5, footprint=True, velocity=True, vx_jump=0.0, y=0.0):
    """A vehicle on a line y at frame f: x and vx at frame 0, constant velocity (plus `vx_jump`
    added to the reported velocity on odd frames)."""
    vx_reported = vx + (vx_jump if f % 2 else 0.0)
    centre = np.array([x + vx * f / FPS, y])
    heading = 0.0 if vx >= 0 else math.pi
    return _at(
        track_id, f, centre, np.array([vx_reported, 0.0]) if velocity else None, heading, length, footprint
    )


def _at(track_id, f, centre, velocity, heading, length=4.5, footprint=True):
    return GroundState(
        frame=f,
        track_id=track_id,
        valid=True,
        x_m=float(centre[0]),
        y_m=float(centre[1]),
        vx_mps=None if velocity is None else float(velocity[0]),
        vy_mps=None if velocity is None else float(velocity[1]),
        speed_mps=None if velocity is None else float(np.hypot(*velocity)),
        heading_rad=heading,
        position_sigma_m=0.05,
        footprint_m=[tuple(p) for p in box_footprint(centre, heading, length, 1.8).tolist()]
        if footprint and heading is not None
        else None,
    )


def _events(make_states, frames=90, **settings):
    plugin = CollisionEvents(CollisionConfig(**settings))
    return feed_events(plugin, ([s for s in make_states(f) if s is not None] for f in range(frames)), FPS)


def _of(events, kind):
    return [e for e in events if e.event_type == kind]


# two cars 40 m apart driving at each other at 10 m/s each: contact after about 1.8 s
HEAD_ON = {"a": {"x": 0.0, "vx": 10.0}, "b": {"x": 40.0, "vx": -10.0}}


@pytest.mark.parametrize(
    ("case", "b_extra", "warned"),
    [
        ("both measured", {}, 1),
        ("b has no velocity yet: unknown motion, not at rest", {"velocity": False}, 0),
        ("b's footprint is 30 m long: merged vehicles", {"length": 30.0}, 0),
        ("b's velocity jumps 5 m/s between frames: a jumping box", {"vx_jump": 5.0}, 0),
        ("b is a 16 m articulated truck", {"length": 16.0}, 1),
    ],
)
def test_only_measured_single_vehicles_are_predicted(case, b_extra, warned):
    events = _events(
        lambda f: [_state(1, f, **HEAD_ON["a"]), _state(2, f, **HEAD_ON["b"], **b_extra)], frames=60
    )
    near = _of(events, NEAR_MISS)
    assert len(near) == warned, case
    if warned:
        assert near[0].track_ids == [1, 2] and near[0].attributes["time_to_contact_s"] <= 1.5
    # the boxes drive through each other unchanged: no impulse, no rest, no merge: no collision
    assert _of(events, COLLISION) == [], case


def test_the_papers_rule_reports_the_prediction_as_a_collision():
    events = _events(
        lambda f: [_state(1, f, **HEAD_ON["a"]), _state(2, f, **HEAD_ON["b"])], frames=60, rule="paper"
    )
    (event,) = events
    assert event.event_type == COLLISION and event.attributes["time_to_contact_s"] <= 1.5


def test_a_car_following_another_at_the_same_speed_is_nothing():
    assert _events(lambda f: [_state(1, f, 0.0, 25.0), _state(2, f, 12.0, 25.0)]) == []


def _rear_end(follower_after, leader_after=None, contact_frame=30):
    """A follower at 10 m/s reaching a car at rest 9 m ahead; after contact each vehicle moves
    as `*_after(frames since contact)` says: (x, vx)."""

    def states(f):
        if f <= contact_frame:
            follower = (-5.0 + 10.0 * (f - contact_frame) / FPS, 10.0)
            leader = (-0.5, 0.0)  # its rear at -2.75: the follower's front (x + 2.25) meets it at f = 30
        else:
            follower = follower_after(f - contact_frame)
            leader = leader_after(f - contact_frame) if leader_after else (-0.5, 0.0)
        out = []
        if follower is not None:
            out.append(_at(1, f, np.array([follower[0], 0.0]), np.array([follower[1], 0.0]), 0.0))
        if leader is not None:
            out.append(_at(2, f, np.array([leader[0], 0.0]), np.array([leader[1], 0.0]), 0.0))
        return out

    return states


def test_a_car_at_rest_struck_and_both_at_rest_is_a_collision():
    stopped = _rear_end(lambda k: (-5.0, 0.0))
    (event,) = _of(_events(stopped), COLLISION)
    assert event.track_ids == [1, 2] and event.attributes["evidence"] in (REST, IMPULSE)
    assert event.end_frame == 30 - 1 or event.end_frame == 30


def test_an_impulse_is_a_collision_although_both_drive_on():
    # the follower loses 6 m/s at once and the struck car is pushed to 5 m/s: both drive on
    events = _events(_rear_end(lambda k: (-5.0 + 4.0 * k / FPS, 4.0), lambda k: (-0.5 + 5.0 * k / FPS, 5.0)))
    (event,) = _of(events, COLLISION)
    assert event.attributes["evidence"] == IMPULSE and event.attributes["decision_latency_s"] <= 0.2


def test_two_boxes_merging_at_the_contact_is_a_collision():
    # after contact the follower's track ends (its box merged into the struck car's), and the
    # struck car is pushed off at 3 m/s
    events = _events(_rear_end(lambda k: None, lambda k: (-0.5 + 3.0 * k / FPS, 3.0)))
    (event,) = _of(events, COLLISION)
    assert event.attributes["evidence"] == MERGE


def test_a_touch_in_a_queue_is_not_a_collision():
    # closing at 1 m/s onto a car at rest, footprints touch, both at rest: a queue closing up
    def states(f):
        x = min(-5.6 + 1.0 * f / FPS, -5.0)
        v = 1.0 if x < -5.0 else 0.0
        return [
            _at(1, f, np.array([x, 0.0]), np.array([v, 0.0]), 0.0),
            _at(2, f, np.array([-0.5, 0.0]), np.zeros(2), 0.0),
        ]

    assert _of(_events(states), COLLISION) == []


def test_boxes_merging_as_vehicles_pass_close_is_not_a_collision():
    # the follower's box is swallowed by the other's at contact, and that one drives on unchanged
    events = _events(_rear_end(lambda k: None, lambda k: (-0.5 + 0.0 * k, 0.0)))
    assert _of(events, COLLISION) == []


def test_a_contact_with_nothing_after_it_is_not_a_collision():
    # two boxes touch while passing (a footprint error), both drive on unchanged
    def states(f):
        return [_state(1, f, 0.0, 10.0, y=0.0), _state(2, f, 10.0, 6.0, y=1.7)]

    assert _of(_events(states), COLLISION) == []


def test_a_parked_car_without_heading_takes_part_with_a_default_square():
    def states(f):
        x = -12.0 + 10.0 * f / FPS
        follower = (x, 10.0) if x < -3.2 else (-3.2, 0.0)  # its front stops at the square's edge
        parked = GroundState(
            frame=f, track_id=2, valid=True, x_m=0.0, y_m=0.0, vx_mps=0.0, vy_mps=0.0, speed_mps=0.0
        )
        return [_at(1, f, np.array([follower[0], 0.0]), np.array([follower[1], 0.0]), 0.0), parked]

    events = _events(states)
    assert _of(events, NEAR_MISS) and _of(events, COLLISION)


def _crossing_behind(f, b_from_m=36.0):
    """A drives east through the origin at 10 m/s; B drives north to reach A's path 0.97 s
    after A's rear has left B's lane: (0.9 + 2.25 + 20) / 10 = 2.315 s, (36 - 0.9 - 2.25) / 10
    = 3.285 s."""
    t = f / FPS
    a = _at(1, f, np.array([-20.0 + 10.0 * t, 0.0]), np.array([10.0, 0.0]), 0.0)
    b = _at(2, f, np.array([0.0, -b_from_m + 10.0 * t]), np.array([0.0, 10.0]), math.pi / 2)
    return [a, b]


def test_crossing_just_behind_another_vehicle_is_warned_by_gap_time_before_either_arrives():
    events = _events(_crossing_behind, frames=120)
    (near,) = _of(events, NEAR_MISS)
    assert near.attributes["gap_time_s"] == pytest.approx(0.97, abs=0.01)
    # warned as soon as B's entry comes within the 2 s horizon and has held three frames
    assert near.frame / FPS == pytest.approx(3.285 - 2.0 + 2 / FPS, abs=1.5 / FPS)
    assert near.frame / FPS < 2.315, "before A has even cleared the crossing"
    assert _of(events, COLLISION) == []


def test_crossing_just_behind_another_vehicle_is_a_near_miss_by_post_encroachment_time():
    events = _events(_crossing_behind, frames=120, gap_time_max_s=0)
    (near,) = _of(events, NEAR_MISS)
    assert 0.9 <= near.attributes["post_encroachment_s"] <= 1.05
    assert _of(events, COLLISION) == []


def _handed_over_behind(f):
    """A drives east through the origin at 10 m/s; B follows 1 s behind in its lane, but B's
    track reads a steady velocity to the north and a box turned that way (an identity handed
    over between merging boxes in busy traffic): its velocity crosses A's path, its path
    does not."""
    t = f / FPS
    a = _at(1, f, np.array([-20.0 + 10.0 * t, 0.0]), np.array([10.0, 0.0]), 0.0)
    b = _at(2, f, np.array([-30.0 + 10.0 * t, 0.0]), np.array([0.0, 10.0]), math.pi / 2)
    return [a, b]


def test_a_velocity_across_the_road_on_a_path_along_it_is_no_crossing():
    events = _events(_handed_over_behind, frames=120, gap_time_max_s=0)
    assert _of(events, NEAR_MISS) == []
    # B entering where A was 1 s before is a conflict only where their paths cross
    events = _events(_crossing_behind, frames=120, gap_time_max_s=0)
    assert len(_of(events, NEAR_MISS)) == 1


@pytest.mark.parametrize(("delay_s", "warned"), [(1.4, 1), (1.7, 0)], ids=["1.4 s behind", "1.7 s behind"])
def test_gap_time_warns_under_its_threshold_only(delay_s, warned):
    """B starting further back, so that it enters A's path `delay_s` - 0.03 s after A's rear
    clears B's lane."""
    b_from_m = 36.0 + (delay_s - 1.0) * 10.0
    events = _events(lambda f: _crossing_behind(f, b_from_m), frames=150, pet_max_s=0)
    assert len(_of(events, NEAR_MISS)) == warned


def test_pair_state_is_forgotten_with_its_tracks():
    plugin = CollisionEvents(CollisionConfig())
    plugin.traffic3d_stream_start(StreamInfo("t", FPS, 1280, 720))
    for f in range(30 * 60):
        k = f // 60  # a new pair every 2 s
        meta = FrameMeta(frame=f, source="t", timestamp_s=f / FPS, width_px=1280, height_px=720)
        plugin.traffic3d_detect_events(
            meta, [_state(2 * k, f % 60, 0.0, 10.0), _state(2 * k + 1, f % 60, 8.0, 10.0)]
        )
    assert len(plugin.road.vehicles) <= 6 and len(plugin.first_gap) <= 3 and len(plugin.pairs) <= 3


def _new_far_track(f, born=30, first_mps=60.0, true_mps=37.0, settle_s=1.5):
    """A car in the leader's lane whose track is born at frame `born`, 26 m behind a leader at
    37 m/s: its first velocities read `first_mps` and converge to the truth over `settle_s`
    (15 m/s^2: a far box growing as the car nears), its positions those of the true drive."""
    if f < born:
        return None
    age_s = (f - born) / FPS
    reported = true_mps + (first_mps - true_mps) * max(0.0, 1.0 - age_s / settle_s)
    centre = np.array([-26.0 + true_mps * f / FPS, 0.0])
    return _at(2, f, centre, np.array([reported, 0.0]), 0.0)


@pytest.mark.parametrize(
    ("first_mps", "warned"),
    [(60.0, 0), (37.0, 0)],
    ids=["its first velocities 23 m/s too fast, converging", "its velocity right from the start"],
)
def test_a_new_tracks_velocity_is_not_predicted_from_before_it_can_be_checked(first_mps, warned):
    events = _events(lambda f: [_state(1, f, 0.0, 37.0), _new_far_track(f, first_mps=first_mps)], frames=90)
    assert len(_of(events, NEAR_MISS)) == warned


def test_a_conflict_seen_by_a_new_track_is_warned_once_its_velocity_has_held():
    """Head-on traffic (contact after 1.8 s) whose second track is born 0.3 s in: warned once
    its velocity has held for accel_span_s, still before the contact."""
    events = _events(
        lambda f: [_state(1, f, **HEAD_ON["a"]), _state(2, f, **HEAD_ON["b"]) if f >= 9 else None], frames=60
    )
    near = _of(events, NEAR_MISS)
    assert len(near) == 1
    assert near[0].frame >= 9 + round(0.25 * FPS), "not before the velocity was seen for 0.25 s"


def test_a_crossing_is_not_judged_on_a_velocity_not_yet_checked():
    """Post-encroachment time needs both paths' directions: a car entering at the image's side
    whose new track's first velocity points 60 degrees off the street, just behind a car that
    passed, is no crossing until that velocity has held for accel_span_s (by when it points
    along the street)."""

    def states(f):
        passer = _state(1, f, 0.0, 10.0)  # along the street at 10 m/s
        if f < 20:
            return [passer]
        age = (f - 20) / FPS
        skew = math.radians(60.0) * max(0.0, 1.0 - age / 0.2)  # settles within 0.2 s
        centre = np.array([0.0 + 10.0 * 20 / FPS - 6.0, 0.0])  # entering where the passer was
        velocity = 8.0 * np.array([math.cos(skew), -math.sin(skew)])
        return [passer, _at(2, f, centre + 8.0 * age * np.array([1.0, 0.0]), velocity, -skew)]

    assert _of(_events(states, frames=60), NEAR_MISS) == []


@pytest.mark.parametrize(
    ("born_at_m", "warned"), [(-4.0, 1), (0.0, 0)], ids=["drives in", "born in the wake"]
)
def test_a_track_born_where_another_just_drove_encroached_on_nothing(born_at_m, warned):
    """A drives east at 10 m/s; from 1 s on, a second track drives north at 5 m/s across A's
    path at x = 4 m, which A's rear left at 0.7 s: either entering it from 4 m south (an
    encroachment: a near miss), or born on the road A has just left (a blob split off A, or a
    vehicle's new track after a crash: it entered nothing)."""

    def states(f):
        a = _state(1, f, 0.0, 10.0)
        if f < 30:
            return [a]
        t = (f - 30) / FPS
        return [a, _at(2, f, np.array([4.0, born_at_m + 5.0 * t]), np.array([0.0, 5.0]), math.pi / 2)]

    events = _events(states, frames=90, gap_time_max_s=0)
    assert len(_of(events, NEAR_MISS)) == warned


@pytest.mark.parametrize(
    ("lane_y_m", "drift_mps", "warned"),
    [(0.0, 0.0, 1), (3.2, 0.7, 0)],
    ids=["from behind in its lane", "drawing level in the next lane, drifting toward it"],
)
def test_the_closing_speed_is_taken_against_the_sides_that_would_meet(lane_y_m, drift_mps, warned):
    """A car at 4 m/s with one 6 m behind at 7 m/s: in the same lane they meet nose to tail at
    3 m/s (a near miss); in the next lane, 3.2 m over and drifting toward it at 0.7 m/s (a box
    growing sideways), they would meet side to side at 0.7 m/s after 1.6 s, under the 2.5 m/s a
    conflict needs, however fast the one draws level (the first 1.3 s are fed: no contact)."""

    def states(f):
        t = f / FPS
        ahead = _at(1, f, np.array([6.0 + 4.0 * t, 0.0]), np.array([4.0, 0.0]), 0.0)
        centre = np.array([7.0 * t, lane_y_m - drift_mps * t])
        velocity = np.array([7.0, -drift_mps])
        return [ahead, _at(2, f, centre, velocity, float(np.arctan2(velocity[1], velocity[0])))]

    assert len(_of(_events(states, frames=40), NEAR_MISS)) == warned


def _braking_behind_a_car_at_rest(f, decel_mps2, short_m, braking=True, lag_s=0.0):
    """A car at rest with its rear at x = 30; B drives up at 10 m/s for 1 s, then brakes at
    `decel_mps2` to stop `short_m` behind it (or, with `braking` false, drives on); B's
    velocity is reported as it was `lag_s` before (a velocity fitted over a window)."""

    def drive(t):
        stop_x = 30.0 - short_m - 2.25  # B's centre at rest
        brake_x = stop_x - 10.0**2 / (2 * decel_mps2)
        if t < 1.0 or not braking:
            return brake_x - 10.0 * (1.0 - t), 10.0
        v = max(0.0, 10.0 - decel_mps2 * (t - 1.0))
        return stop_x - v * v / (2 * decel_mps2), v

    t = f / FPS
    leader = _at(1, f, np.array([32.25, 0.0]), np.zeros(2), 0.0)
    (x, _), (_, v) = drive(t), drive(t - lag_s)
    return [leader, _at(2, f, np.array([x, 0.0]), np.array([v, 0.0]), 0.0)]


@pytest.mark.parametrize(
    ("decel_mps2", "short_m", "settings", "warned"),
    [
        (2.5, 2.0, {}, 0),
        (2.5, 2.0, {"comfortable_braking_mps2": 0}, 1),
        (6.0, 1.0, {}, 1),
    ],
    ids=[
        "a comfortable stop at a queue's tail is ordinary driving",
        "predicted at constant velocity it is a conflict",
        "braking beyond comfort to stop short is the evasive action of a near miss",
    ],
)
def test_braking_under_way_that_stops_a_vehicle_short_is_no_near_miss(decel_mps2, short_m, settings, warned):
    events = _events(lambda f: _braking_behind_a_car_at_rest(f, decel_mps2, short_m), frames=200, **settings)
    assert len(_of(events, NEAR_MISS)) == warned
    assert _of(events, COLLISION) == []


def test_a_braking_vehicles_speed_now_is_read_from_its_path_not_from_a_lagging_velocity():
    """B's velocity a quarter second old (0.6 m/s too fast, braking at 2.5 m/s^2) would put its
    stop 1.8 m farther on, into the car ahead; its path says how fast it goes now."""
    events = _events(lambda f: _braking_behind_a_car_at_rest(f, 2.5, 1.5, lag_s=0.25), frames=200)
    assert _of(events, NEAR_MISS) == []


def test_a_vehicle_that_does_not_brake_for_the_car_at_rest_is_warned_of():
    events = _events(lambda f: _braking_behind_a_car_at_rest(f, 2.5, 2.0, braking=False), frames=75)
    (near,) = _of(events, NEAR_MISS)
    assert near.attributes["time_to_contact_s"] <= 1.5


def _changing_lanes_beside_oncoming_traffic(f, lateral_m):
    """A car in the right-hand lane at 12 m/s moves `lateral_m` to its left over 2.5 s from
    0.5 s on (3.5 m: into the lane by the centre line; 6 m: most of the way into the oncoming
    lane); an oncoming car at 12 m/s in the lane beyond the centre line."""
    from traffic3d.core.synth.trajectory import Script

    tr = Script(-20.0, -5.25, 0.0, 12.0, fps=FPS).straight(0.5).lane_change(lateral_m, 2.5).straight(3.0)
    tr = tr.trajectory()
    i = min(f, len(tr.t) - 1)
    velocity = tr.speed[i] * np.array([math.cos(tr.heading[i]), math.sin(tr.heading[i])])
    a = _at(1, f, np.array([tr.x[i], tr.y[i]]), velocity, float(tr.heading[i]))
    return [a, _at(2, f, np.array([60.0 - 12.0 * f / FPS, 1.75]), np.array([-12.0, 0.0]), math.pi)]


@pytest.mark.parametrize(
    ("lateral_m", "settings", "warned"),
    [(3.5, {}, 0), (3.5, {"comfortable_steering_mps2": 0}, 1), (6.0, {}, 1)],
    ids=[
        "a lane change toward the centre line is ordinary driving",
        "predicted at constant velocity it is a head-on conflict",
        "a swerve into the oncoming lane is warned of",
    ],
)
def test_a_drift_an_ordinary_steer_stops_short_of_the_oncoming_car_is_no_near_miss(
    lateral_m, settings, warned
):
    """At its steepest (13 degrees), the lane change drifts 2.8 m/s toward the lane beyond the
    centre line: at constant velocity it meets the oncoming car head on 1.45 s later, at 24 m/s;
    steering at 2 m/s^2 stops that drift within 1.9 m of the 3.0 m it has to spare."""

    def warnings(**settings):
        return _of(
            _events(lambda f: _changing_lanes_beside_oncoming_traffic(f, lateral_m), 150, **settings),
            NEAR_MISS,
        )

    near = warnings(**settings)
    assert len(near) == warned
    if warned and not settings:  # the swerve: warned as soon as at constant velocity
        assert near[0].frame == warnings(comfortable_steering_mps2=0)[0].frame
