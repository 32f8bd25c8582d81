"""The linear model (starts, stops) on hand-made speed profiles: a start that is still short of
move_speed_min is decided by what follows it (the vehicle reaching that speed, the track ending
with it under way, or the vehicle back at rest)."""

import numpy as np
import pytest

from traffic3d.core.actev.names import STARTS, STOPS
from traffic3d.core.testing import feed_events, track_frames
from traffic3d.plugins.kinematic import KinematicEvents

from .test_synthetic_events import pinned_kinematic

FPS = 30.0


def _profile(*phases: tuple[float, float], v0: float = 0.0) -> np.ndarray:
    """Speeds per frame from (duration_s, acceleration_mps2) phases, starting at v0."""
    speeds, v = [], v0
    for duration, accel in phases:
        for _ in range(round(duration * FPS)):
            v = max(0.0, v + accel / FPS)
            speeds.append(v)
    return np.array(speeds)


LEAD = round(2 * FPS)  # the stream runs 2 s before the track begins and after it ends


def _events(speeds: np.ndarray, within_stream: bool = True, **settings) -> list:
    """The events of one track with these speeds, frames numbered from the track's first. The
    track begins and ends inside the stream, unless `within_stream` is False: then the stream
    begins and ends with it (its ends are the video's, not the track's)."""
    plugin = KinematicEvents(pinned_kinematic().model_copy(update=settings))
    x = np.cumsum(speeds) / FPS
    lead = LEAD if within_stream else 0
    frames = track_frames(np.column_stack([x, np.zeros_like(x)]), track_id=3, lead=lead)
    events = feed_events(plugin, frames, FPS)
    return [
        e.model_copy(
            update={
                "start_frame": e.start_frame - lead,
                "end_frame": e.end_frame - lead,
                "frame": e.frame - lead,
            }
        )
        for e in events
    ]


REST, PULL_AWAY = (1.5, 0.0), (1.5, 1.0)  # 1.5 s at rest; 1.5 s at 1 m/s^2, to 1.5 m/s


@pytest.mark.parametrize(
    ("case", "phases", "starts", "inferred"),
    [
        ("reaches 1.5 m/s, the track ends under way", [REST, PULL_AWAY, (1.0, 0.0)], 1, True),
        ("reaches 1.5 m/s, then gently on to 2.5 m/s", [REST, PULL_AWAY, (1.0, 0.0), (4.0, 0.25)], 1, False),
        (
            "reaches 1.5 m/s, then back at rest",
            [REST, PULL_AWAY, (1.0, 0.0), (2.0, -0.75), (2.0, 0.0)],
            0,
            None,
        ),
        ("pulls away to 3 m/s", [REST, (3.0, 1.0), (1.0, 0.0)], 1, False),
    ],
)
def test_a_start_short_of_moving_speed_waits_for_what_follows(case, phases, starts, inferred):
    found = [e for e in _events(_profile(*phases)) if e.event_type == STARTS]
    assert len(found) == starts, case
    if starts:
        (start,) = found
        assert bool(start.attributes["inferred_from_track_end"]) is inferred, case
        assert 30 <= start.start_frame <= 60  # the pull-away begins at 1.5 s
        assert (start.score <= 0.5) is inferred  # inferred events rank below observed ones


def test_the_papers_rule_needs_moving_speed():
    found = _events(_profile(REST, PULL_AWAY, (1.0, 0.0)), track_ends="missing")
    assert [e for e in found if e.event_type == STARTS] == []


@pytest.mark.parametrize(
    ("case", "v0", "phases", "stops"),
    [
        ("seen from 1.5 m/s braking to rest", 1.5, [(0.5, 0.0), (1.5, -1.0), (1.5, 0.0)], 1),
        ("creeping at 1.5 m/s throughout", 1.5, [(4.0, 0.0)], 0),
        ("at rest, creeping to 1.5 m/s and back to rest", 0.0, [REST, PULL_AWAY, (1.5, -1.0), (1.5, 0.0)], 0),
    ],
)
def test_a_track_that_begins_under_way_and_brakes_to_rest_is_a_stop(case, v0, phases, stops):
    found = [e for e in _events(_profile(*phases, v0=v0)) if e.event_type == STOPS]
    assert len(found) == stops, case
    if stops:
        (stop,) = found
        assert stop.start_frame == 0 and stop.attributes["inferred_from_track_end"] == 1.0
        assert _events(_profile(*phases, v0=v0), track_ends="missing") == []  # the paper's rule


@pytest.mark.parametrize(
    ("case", "v0", "phases", "kind"),
    [
        ("pulling away to 1.5 m/s when the video ends", 0.0, [REST, PULL_AWAY, (1.0, 0.0)], STARTS),
        (
            "braking from 1.5 m/s to rest when the video begins",
            1.5,
            [(0.5, 0.0), (1.5, -1.0), (1.5, 0.0)],
            STOPS,
        ),
    ],
)
def test_the_videos_first_and_last_frames_are_not_track_ends(case, v0, phases, kind):
    inside = [e for e in _events(_profile(*phases, v0=v0)) if e.event_type == kind]
    assert len(inside) == 1 and inside[0].attributes["inferred_from_track_end"] == 1.0, case
    # the same track, there from the stream's first frame to its last: nothing to infer from
    assert [e for e in _events(_profile(*phases, v0=v0), within_stream=False) if e.event_type == kind] == []


def test_a_braking_straight_into_a_pull_away_is_a_stop_then_a_start():
    # |a| dips under the border for a moment only, well within border_gap_s: one run by
    # magnitude, whose end speeds (6 m/s both) make it neither; runs keep their sign
    phases = [(1.0, 0.0), (3.0, -2.0), (3.0, 2.0), (1.5, 0.0)]
    found = _events(_profile(*phases, v0=6.0))
    kinds = [e.event_type for e in sorted(found, key=lambda e: e.start_frame)]
    assert kinds == [STOPS, STARTS]
    stop, start = sorted(found, key=lambda e: e.start_frame)
    assert stop.end_frame <= start.start_frame
    assert stop.attributes["inferred_from_track_end"] == start.attributes["inferred_from_track_end"] == 0.0


@pytest.mark.parametrize("slow_ends", [True, False])
def test_a_slowing_to_a_crawl_and_on_again_counts_only_with_slow_ends(slow_ends):
    # 6 m/s down to 1 m/s (never at rest) and back up to 6 m/s
    phases = [(1.0, 0.0), (2.5, -2.0), (1.5, 0.0), (2.5, 2.0), (1.5, 0.0)]
    found = sorted(_events(_profile(*phases, v0=6.0), slow_ends=slow_ends), key=lambda e: e.start_frame)
    if not slow_ends:
        assert found == []
        return
    assert [e.event_type for e in found] == [STOPS, STARTS]
    for event in found:
        assert event.attributes["slow_end"] == 1.0
        assert 0.0 < event.score <= 0.25  # below every start or stop from or to rest
    assert found[0].attributes["speed_end_mps"] == pytest.approx(1.0, abs=0.2)


@pytest.mark.parametrize(("track_ends", "starts"), [("evidence", 1), ("missing", 0)])
def test_a_start_the_tracks_start_stands_in_for_is_timed_from_the_tracks_start(track_ends, starts):
    # seen first at 0.8 m/s, a short sharp pull-away to 2.8 m/s: its run alone is shorter than
    # linear_duration_min_s, but the vehicle was pulling away since before its track began
    sharp = {"window_s": 0.1, "velocity_span_min_s": 0.1, "velocity_span_max_s": 0.1}
    profile = _profile((0.7, 0.0), (0.4, 5.0), (1.5, 0.0), v0=0.8)
    found = [e for e in _events(profile, track_ends=track_ends, **sharp) if e.event_type == STARTS]
    assert len(found) == starts
    if starts:
        (start,) = found
        assert start.start_frame == 0 and start.attributes["inferred_from_track_end"] == 1.0
        assert start.attributes["duration_s"] < 1.0  # the run itself


@pytest.mark.parametrize("gentle", [True, False])
def test_a_gentle_pull_away_from_rest_is_a_start_only_with_gentle_starts_stops(gentle):
    # 0.4 m/s^2 from rest to 2.4 m/s: under the 0.8 m/s^2 trigger all the way
    phases = [REST, (6.0, 0.4), (1.5, 0.0)]
    found = [e for e in _events(_profile(*phases), gentle_starts_stops=gentle) if e.event_type == STARTS]
    assert len(found) == int(gentle)
    if gentle:
        (start,) = found
        assert 30 <= start.start_frame <= 60 and start.attributes["inferred_from_track_end"] == 0.0
        assert start.score <= 0.5  # below a start the trigger saw
        assert [
            e for e in _events(_profile(REST, (6.0, 1.0), (1.5, 0.0))) if e.score > 0.5
        ]  # which rank higher
