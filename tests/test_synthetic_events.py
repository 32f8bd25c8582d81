"""The event plugins on the synthetic world's true ground states: every scripted event found
with the right type, collisions warned before contact as near misses and reported at contact,
the near miss warned and never a collision, no event where there is none."""

import math

import pytest

from traffic3d.core.actev.names import COLLISION, NEAR_MISS, STARTS, STOPS, TURNS_LEFT, TURNS_RIGHT
from traffic3d.core.runtime.config import read_yaml
from traffic3d.core.synth.scenarios import SCENARIOS
from traffic3d.core.synth.world import ground_truth, true_events
from traffic3d.core.testing import feed_events
from traffic3d.plugins.collision import CollisionConfig, CollisionEvents
from traffic3d.plugins.kinematic import KinematicConfig, KinematicEvents

from .conftest import REPO

FPS = 30


# the rule tests' own settings (not a shipped config's): the paper's eleven parameters and the
# extensions annotated tracks need
RULE_SETTINGS = {
    "preset": "meva-annotations",
    "turn_rate_trigger_degps": 15,
    "turn_rate_border_degps": 5,
    "turn_speed_min_mps": 1.0,
    "turn_duration_min_s": 1.0,
    "turn_angle_min_deg": 30,
    "turn_angle_max_deg": 135,
    "accel_trigger_mps2": 0.8,
    "accel_border_mps2": 0.3,
    "linear_duration_min_s": 1.0,
    "stop_speed_max_mps": 0.5,
    "move_speed_min_mps": 2.0,
    "window_s": 0.5,
    "speed_sigma_mps": 0.25,
    "settle_s": 1.0,
    "track_end_reach_s": 5.0,
    "track_gap_s": 1.0,
}


def pinned_kinematic() -> KinematicConfig:
    return KinematicConfig(**RULE_SETTINGS)


def detect(scenario: str, kinematic: KinematicConfig | None = None):
    scene = SCENARIOS[scenario]()
    plugins = [KinematicEvents(kinematic or pinned_kinematic()), CollisionEvents(CollisionConfig())]
    frames = [states for _, states in ground_truth(scene)]
    return feed_events(plugins, frames, FPS), true_events(scene)


def _overlaps(a, b) -> bool:
    return a.start_frame <= b.end_frame and b.start_frame <= a.end_frame


def _matched(truth, found) -> bool:
    return any(
        f.event_type == truth.event_type and set(f.track_ids) == set(truth.track_ids) and _overlaps(f, truth)
        for f in found
    )


@pytest.mark.parametrize(
    "scenario", ["left_turn", "right_turn", "u_turn", "stop", "start", "rear_end", "t_bone", "intersection"]
)
def test_every_scripted_event_is_found_with_its_type(scenario):
    found, truth = detect(scenario)
    missing = [t for t in truth if not _matched(t, found)]
    assert not missing


@pytest.mark.parametrize(
    "scenario",
    [
        "left_turn",
        "right_turn",
        "u_turn",
        "stop",
        "start",
        "straight",
        "near_miss",
        "intersection",
        "traffic",
    ],
)
def test_no_event_is_reported_that_did_not_happen(scenario):
    found, truth = detect(scenario)
    scored = [f for f in found if f.event_type != NEAR_MISS]  # warnings: tested on their own below
    extra = [f for f in scored if not any(_overlaps(f, t) and f.event_type == t.event_type for t in truth)]
    assert not extra


@pytest.mark.parametrize("scenario", ["rear_end", "t_bone"])
def test_a_collision_is_warned_half_a_second_ahead_and_reported_at_contact(scenario):
    found, truth = detect(scenario)
    (contact,) = [t for t in truth if t.event_type == COLLISION]
    (warning,) = [f for f in found if f.event_type == NEAR_MISS]
    (collision,) = [f for f in found if f.event_type == COLLISION]
    assert set(warning.track_ids) == set(contact.track_ids) == set(collision.track_ids)
    assert contact.end_frame - warning.frame >= 0.5 * FPS
    assert abs(collision.end_frame - contact.end_frame) <= 2  # the contact, to within two frames
    assert collision.start_frame <= warning.frame  # the event runs from the first warning


def test_a_near_miss_is_warned_and_is_no_collision():
    found, _ = detect("near_miss")
    (warning,) = [f for f in found if f.event_type == NEAR_MISS]
    (measure,) = set(warning.attributes) & {"gap_time_s", "post_encroachment_s", "time_to_contact_s"}
    assert warning.attributes[measure] <= 1.5
    assert not [f for f in found if f.event_type == COLLISION]


def test_vehicles_side_by_side_in_adjacent_lanes_are_nothing():
    found, _ = detect("straight")
    assert not [f for f in found if f.event_type in (COLLISION, NEAR_MISS)]


def test_the_papers_literal_rules_still_find_clean_turns():
    literal = KinematicConfig(
        **read_yaml(REPO / "configs" / "meva-literal.yaml")["run"]["events"]["kinematic"]
    )
    found, truth = detect("left_turn", literal)
    assert [f.event_type for f in found] == [t.event_type for t in truth]


def test_a_stop_after_an_impact_counts_as_a_stop():
    found, truth = detect("t_bone")
    assert [t for t in truth if t.event_type == STOPS]
    assert all(_matched(t, found) for t in truth if t.event_type == STOPS)


def _laid(states, turn_rad: float, shift_m: tuple[float, float], mirrored: bool):
    """The ground states in a road frame turned by `turn_rad`, moved by `shift_m`, and mirrored
    (x to -x first) when asked: what another survey of the same road would hold."""
    c, s = math.cos(turn_rad), math.sin(turn_rad)
    flip = -1.0 if mirrored else 1.0

    def point(x, y):
        x = flip * x
        return (c * x - s * y + shift_m[0], s * x + c * y + shift_m[1])

    def vector(x, y):
        x = flip * x
        return (c * x - s * y, s * x + c * y)

    out = []
    for st in states:
        if not st.valid:
            out.append(st)
            continue
        changes = {}
        changes["x_m"], changes["y_m"] = point(st.x_m, st.y_m)
        if st.vx_mps is not None:
            changes["vx_mps"], changes["vy_mps"] = vector(st.vx_mps, st.vy_mps)
        if st.heading_rad is not None:
            heading = math.pi - st.heading_rad if mirrored else st.heading_rad
            changes["heading_rad"] = math.remainder(heading + turn_rad, math.tau)
        if st.footprint_m is not None:
            changes["footprint_m"] = [point(x, y) for x, y in st.footprint_m]
        out.append(st.model_copy(update=changes))
    return out


@pytest.mark.parametrize("mirrored", [False, True], ids=["turned and moved", "mirrored too"])
@pytest.mark.parametrize("scenario", ["left_turn", "u_turn", "stop", "start", "t_bone", "intersection"])
def test_how_the_road_frame_is_laid_changes_no_event_and_a_mirror_swaps_left_and_right(scenario, mirrored):
    """A camera's road frame is its survey's: any orientation, origin or handedness. Turned by
    123° and moved 1 km, the same traffic gives the same events, frame for frame; mirrored,
    left turns become right turns and nothing else changes."""
    scene = SCENARIOS[scenario]()
    frames = [states for _, states in ground_truth(scene)]
    plugins = lambda: [KinematicEvents(pinned_kinematic()), CollisionEvents(CollisionConfig())]  # noqa: E731
    given = feed_events(plugins(), frames, FPS)
    laid = feed_events(
        plugins(), [_laid(f, math.radians(123), (1000.0, -400.0), mirrored) for f in frames], FPS
    )
    swap = {TURNS_LEFT: TURNS_RIGHT, TURNS_RIGHT: TURNS_LEFT} if mirrored else {}

    def summary(events, rename=None):
        rename = rename or {}
        return sorted(
            (rename.get(e.event_type, e.event_type), tuple(e.track_ids), e.start_frame, e.end_frame)
            for e in events
        )

    assert given, "the scenario has events"
    assert summary(laid) == summary(given, swap)


def test_a_signal_queue_is_a_stop_and_a_start_for_each_queued_vehicle_and_no_near_miss():
    """Vehicles braking at 2.5 m/s^2 to rest behind each other at a red light, crossing traffic
    beyond the stop line, then pulling away in a start-up wave: every stop and start found, no
    other event, and no near miss (at constant velocity, each queued vehicle's approach to the
    one at rest ahead was one: its time to contact falls to 1.3 s as it stops)."""
    from traffic3d.core.synth.scenarios import signal_queue

    scene = signal_queue(cycles=1)
    plugins = [KinematicEvents(pinned_kinematic()), CollisionEvents(CollisionConfig())]
    found = feed_events(plugins, [states for _, states in ground_truth(scene)], FPS)
    truth = true_events(scene)
    assert len(truth) == 20
    assert not [t for t in truth if not _matched(t, found)]
    assert [f for f in found if not _matched(f, truth)] == []


def test_overtaking_and_a_breakdown_are_one_stop_one_start_and_no_near_miss():
    """Overtakes (pulling out 20 m behind a van, drawing level 1.4 m beside it, pulling in 8 m
    ahead), lane changes toward the centre line with oncoming traffic a lane beyond, and a car
    broken down in the right-hand lane that the traffic behind passes: its stop and start, no
    other event, no near miss; and `stationary` reports it within a second of its rest, where
    it stands."""
    from traffic3d.core.actev.names import STATIONARY
    from traffic3d.core.synth.scenarios import lane_changes
    from traffic3d.plugins.stationary import StationaryConfig, StationaryEvents

    scene = lane_changes()
    plugins = [
        KinematicEvents(pinned_kinematic()),
        CollisionEvents(CollisionConfig()),
        StationaryEvents(StationaryConfig()),
    ]
    found = feed_events(plugins, [states for _, states in ground_truth(scene)], FPS)
    truth = true_events(scene)
    assert [t.event_type for t in truth] == [STOPS, STARTS]
    scored = [f for f in found if f.event_type != STATIONARY]
    assert all(_matched(t, scored) for t in truth)
    assert [f for f in scored if not _matched(f, truth)] == []
    early = [f for f in found if f.event_type == STATIONARY and f.attributes.get("ongoing")]
    assert len(early) == 1 and early[0].track_ids == truth[0].track_ids
    at_rest_frame = truth[0].end_frame  # the stop's end: the car's first frame at rest
    assert at_rest_frame <= early[0].frame <= at_rest_frame + FPS
    assert early[0].attributes["x_m"] == pytest.approx(30.0 - 2.25, abs=0.5)


def test_turning_traffic_is_every_turn_and_no_near_miss_between_a_vehicle_and_its_follower():
    """Split-phased turning traffic: each approach's lefts and rights (and, in the second cycle,
    its through traffic), 2.5-3.5 s apart in a lane. Every turn found with its type, no other
    event (the slowing for a turn is no stop), and no near miss: a vehicle turning off ahead of
    the one following it points its velocity across the follower's lane, which at constant
    velocity the follower enters a fraction of a second after it clears (a gap time under
    0.3 s, 8 times over), though the follower turns after it."""
    from traffic3d.core.synth.scenarios import turning_traffic

    scene = turning_traffic()
    plugins = [KinematicEvents(pinned_kinematic()), CollisionEvents(CollisionConfig())]
    found = feed_events(plugins, [states for _, states in ground_truth(scene)], FPS)
    truth = true_events(scene)
    assert len(truth) == 26 and {t.event_type for t in truth} == {TURNS_LEFT, TURNS_RIGHT}
    assert not [t for t in truth if not _matched(t, found)]
    assert [f for f in found if not _matched(f, truth)] == []
