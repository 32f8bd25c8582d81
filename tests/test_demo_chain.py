"""The main job's whole chain (rendered video, background subtraction, Deep SORT, the ground
projector, the event rules) on the synthetic world's conflicts: the near miss warned between
the two vehicles that cross, before their blobs merge, and never a collision; the T-bone warned
half a second ahead and reported at its contact."""

import math

import pytest

from traffic3d.core.actev.names import COLLISION, NEAR_MISS
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.tools.demo import run_demo, unscored_events
from traffic3d.schemas import Event, GroundState


@pytest.fixture(scope="module")
def near_miss_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    data = run_demo(out, scenario="near_miss", render=False)
    run = out / "run"
    return read_records(run / "events.arrow", Event), read_records(run / "ground.arrow", GroundState), data


def test_the_crossing_pair_is_warned_while_both_are_seen_and_is_no_collision(near_miss_run):
    events, states, data = near_miss_run
    assert data["near_miss_warnings"] == 1  # what the demo prints beside the scores
    assert data["unscored_events"] == {}  # and no event of a kind the scene holds none of
    assert not [e for e in events if e.event_type == COLLISION]
    (warning,) = [e for e in events if e.event_type == NEAR_MISS]
    assert warning.attributes["gap_time_s"] <= 1.5
    at_warning = {s.track_id: s for s in states if s.frame == warning.frame and s.valid}
    a, b = (at_warning[i] for i in warning.track_ids)  # both tracks still seen
    # the two crossing vehicles (east and north), not one vehicle and its own broken track
    turn = abs(math.remainder(a.heading_rad - b.heading_rad, math.pi))
    assert turn > math.radians(60)
    last_seen = {i: max(s.frame for s in states if s.track_id == i) for i in warning.track_ids}
    assert min(last_seen.values()) > warning.frame, "warned before either track ends"


@pytest.fixture(scope="module")
def t_bone_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    run_demo(out, scenario="t_bone", render=False)
    return read_records(out / "run" / "events.arrow", Event), out / "world"


def test_the_t_bone_is_warned_half_a_second_ahead_and_reported_at_contact(t_bone_run):
    import json

    events, world = t_bone_run
    (collision,) = [e for e in events if e.event_type == COLLISION]
    warnings = [
        e for e in events if e.event_type == NEAR_MISS and set(e.track_ids) == set(collision.track_ids)
    ]
    assert warnings, "the pair that collides was warned"
    truth = json.loads((world / "scene.json").read_text())
    (contact,) = [e for e in truth["events"] if e["type"] == COLLISION]
    contact_frame = round(contact["end_s"] * truth["fps"])
    assert contact_frame - warnings[0].frame >= 0.5 * truth["fps"]
    assert abs(collision.end_frame - contact_frame) <= 0.2 * truth["fps"]  # the contact, within 0.2 s


def test_false_events_of_a_kind_the_scene_holds_none_of_are_counted_apart():
    """ActEV scores only the activities with a reference: the demo says the rest aloud."""

    def event(kind, frame):
        return Event(
            frame=frame, event_type=kind, start_frame=frame, end_frame=frame, track_ids=[1], score=1.0
        )

    events = [event("vehicle_stops", 1), event("vehicle_turns_right", 2), event("vehicle_turns_right", 3)]
    events += [event(NEAR_MISS, 4), event(COLLISION, 5)]
    activities = {"vehicle_stops": {"n_ref": 1, "n_sys": 1}, "vehicle_turns_right": {"n_ref": 0, "n_sys": 0}}
    assert unscored_events(events, activities) == {COLLISION: 1, "vehicle_turns_right": 2}
