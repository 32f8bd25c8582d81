"""The `stationary` plugin on hand-made speed profiles along a road: what comes to rest, when it
is reported, and what must not be reported."""

import numpy as np
import pytest

from traffic3d.core.actev.names import STATIONARY
from traffic3d.core.hooks import StreamInfo
from traffic3d.plugins.stationary import StationaryConfig, StationaryEvents
from traffic3d.schemas import FrameMeta, GroundState

FPS = 10.0


def _profile(*legs: tuple[float, float, float]) -> np.ndarray:
    """Positions along the road, one per frame, from legs of (seconds, start speed, end speed)."""
    x, out = 0.0, []
    for seconds, v0, v1 in legs:
        n = round(seconds * FPS)
        for i in range(n):
            v = v0 + (v1 - v0) * i / n
            x += v / FPS
            out.append(x)
    return np.array(out)


def _run(positions, noise_m=0.0, sigma_m=0.1, seed=0, first_frame=0, **settings):
    plugin = StationaryEvents(StationaryConfig(**settings))
    plugin.traffic3d_stream_start(stream=StreamInfo("test", FPS, 640, 480))
    rng = np.random.default_rng(seed)
    events = []
    last = None
    for f in range(first_frame):  # the stream runs before the track appears
        meta = FrameMeta(frame=f, source="test", timestamp_s=f / FPS, width_px=640, height_px=480)
        events += plugin.traffic3d_detect_events(frame=meta, states=[])
    for i, x in enumerate(positions):
        f = first_frame + i
        last = FrameMeta(frame=f, source="test", timestamp_s=f / FPS, width_px=640, height_px=480)
        if np.isnan(x):  # not seen at this frame
            events += plugin.traffic3d_detect_events(frame=last, states=[])
            continue
        state = GroundState(
            frame=f,
            track_id=7,
            valid=True,
            x_m=float(x + rng.normal(0, noise_m)) if noise_m else float(x),
            y_m=float(rng.normal(0, noise_m)) if noise_m else 0.0,
            position_sigma_m=sigma_m,
        )
        events += plugin.traffic3d_detect_events(frame=last, states=[state])
    events += plugin.traffic3d_stream_end(last_frame=last)
    return events


BRAKE_REST_GO = ((3, 25, 25), (5, 25, 0), (10, 0, 0), (4, 0, 10), (3, 10, 10))


def test_a_vehicle_that_brakes_rests_10_s_and_leaves_is_reported_early_then_complete():
    early, complete = _run(_profile(*BRAKE_REST_GO))
    rest_starts = 80  # frame at which the 5 s of braking end
    assert early.event_type == complete.event_type == STATIONARY
    assert early.ongoing and not complete.ongoing
    assert rest_starts - 15 <= early.start_frame <= rest_starts + 5
    assert early.frame <= rest_starts + 20, "reported within 2 s of coming to rest"
    assert early.attributes["latency_s"] == pytest.approx((early.frame - early.start_frame) / FPS)
    assert complete.start_frame == early.start_frame
    assert complete.attributes["confirmed_frame"] == early.frame
    assert 175 <= complete.end_frame <= 195, "ends when it is under way again"


@pytest.mark.parametrize(
    "legs, settings",
    [
        (((20, 25, 25),), {}),
        (((5, 25, 5), (10, 5, 5), (5, 5, 25)), {}),
        (((5, 25, 2), (1, 2, 2), (4, 2, 20)), {}),
        (((20, 0, 0),), {"require_motion_before": True}),
    ],
    ids=[
        "cruising at 90 km/h",
        "crawling at 18 km/h",
        "slowing to 7 km/h and going on",
        "a box that never moved, when motion is required first",
    ],
)
def test_no_rest_is_reported_for(legs, settings):
    frames = _profile(*legs)
    assert _run(frames, first_frame=50, **settings) == []


@pytest.mark.parametrize(
    "born_s, reported",
    [(0.0, True), (2.5, True), (5.0, False)],  # confirmed a little late, or born at rest well into the video
)
def test_a_track_there_from_the_streams_start_may_rest_when_motion_is_required(born_s, reported):
    events = _run(
        _profile((20, 0, 0)), first_frame=round(born_s * FPS), require_motion_before=True, min_duration_s=3.0
    )
    assert [e.ongoing for e in events] == ([True, False] if reported else [])


def test_a_far_vehicle_with_metres_of_jitter_is_judged_over_a_longer_window():
    """Jitter of 2 m a frame: 1.5 s cannot tell rest from 10 km/h, a longer window can."""
    legs = ((3, 25, 25), (4, 25, 0), (20, 0, 0))
    events = _run(_profile(*legs), noise_m=2.0, sigma_m=2.0, speed_max_mps=2.8, speed_move_mps=4.2)
    early = [e for e in events if e.ongoing]
    assert len(early) == 1
    assert early[0].attributes["latency_s"] > 1.5 + 1e-9, "needed more than the shortest window"
    assert early[0].frame < 120


def test_fast_noisy_traffic_is_never_taken_for_rest():
    events = _run(_profile((30, 25, 25)), noise_m=2.0, sigma_m=2.0, speed_max_mps=2.8, speed_move_mps=4.2)
    assert events == []


def test_a_track_unseen_for_the_gap_closes_its_rest():
    plugin = StationaryEvents(StationaryConfig(track_gap_s=1.0))
    plugin.traffic3d_stream_start(stream=StreamInfo("test", FPS, 640, 480))
    events = []
    for f in range(60):
        meta = FrameMeta(frame=f, source="test", timestamp_s=f / FPS, width_px=640, height_px=480)
        seen = [GroundState(frame=f, track_id=1, valid=True, x_m=5.0, y_m=0.0)] if f < 40 else []
        events += plugin.traffic3d_detect_events(frame=meta, states=seen)
    assert [e.ongoing for e in events] == [True, False]
    assert events[-1].end_frame == 39 and events[-1].frame == 50
    assert plugin.tracks == {}


@pytest.mark.parametrize(
    "settings",
    [{"speed_move_mps": 0.5}, {"window_max_s": 1.0}, {"min_duration_s": float("inf")}],
    ids=["move speed under the rest speed", "window shorter than the rest", "an infinite duration"],
)
def test_inconsistent_settings_are_refused(settings):
    with pytest.raises(ValueError):
        StationaryConfig(**settings)


def test_a_box_that_halts_faster_than_tyres_allow_is_not_at_rest_until_the_halt_outlasts_it():
    """From 25 m/s to rest within 0.2 s (12 g): a box jumping onto something still, not braking."""
    jump = _profile((3, 25, 25), (0.2, 25, 0), (2, 0, 0), (3, 0, 25))
    assert _run(jump, first_frame=20) == []
    crash = _profile((3, 25, 25), (0.2, 25, 0), (20, 0, 0))
    early = [e for e in _run(crash, first_frame=20) if e.ongoing]
    assert len(early) == 1 and early[0].frame >= 20 + 32 + 25, "reported once the halt outlasts 25 / 9.81 s"


def test_state_stays_bounded_over_a_long_stream_of_passing_and_stopping_vehicles():
    """An hour at 10 fps: a new vehicle every 2 s, each driving 8 s, every fifth halting for 5 s."""
    plugin = StationaryEvents(StationaryConfig(handover_s=30.0))
    plugin.traffic3d_stream_start(stream=StreamInfo("test", FPS, 640, 480))
    profiles = {
        k: _profile((3, 20, 0), (5, 0, 0), (3, 0, 20)) if k % 5 == 0 else _profile((8, 20, 20))
        for k in (0, 1)
    }
    largest_tracks = largest_places = stops = 0
    for f in range(36_000):
        meta = FrameMeta(frame=f, source="test", timestamp_s=f / FPS, width_px=640, height_px=480)
        states = []
        for vehicle in range(max(0, (f - 110) // 20), f // 20 + 1):
            path = profiles[0 if vehicle % 5 == 0 else 1]
            i = f - vehicle * 20
            if 0 <= i < len(path):
                states.append(
                    GroundState(
                        frame=f, track_id=vehicle, valid=True, x_m=float(path[i]), y_m=vehicle % 3 * 3.5
                    )
                )
        stops += sum(not e.ongoing for e in plugin.traffic3d_detect_events(frame=meta, states=states))
        largest_tracks = max(largest_tracks, len(plugin.tracks))
        largest_places = max(largest_places, len(plugin.places))
    assert stops == 36_000 // 20 // 5, "every halting vehicle's stop, once"
    assert largest_tracks <= 12 and largest_places <= 30 / 2 + 2


def _track_lost_while_braking(gap_s: float, ahead_m: float) -> list:
    """Track 1 cruises at 25 m/s and begins to brake; the tracker loses it, and `gap_s` later a
    new track 2 begins at rest `ahead_m` beyond where track 1 was last seen."""
    from traffic3d.core.testing import feed_events

    frames = _handed_on(_profile((3, 25, 25), (1, 25, 18)), gap_s, ahead_m, 10.0)
    plugin = StationaryEvents(StationaryConfig(min_duration_s=3.0, track_gap_s=3.0))
    return [e for e in feed_events(plugin, frames, FPS, (640, 480)) if e.event_type == STATIONARY]


def _handed_on(first: np.ndarray, gap_s: float, ahead_m: float, rest_s: float) -> list[list[GroundState]]:
    """Track 1 along `first`, then nothing for `gap_s`, then track 2 at rest `ahead_m` beyond
    where track 1 was last seen, for `rest_s`."""
    frames = [
        [GroundState(frame=f, track_id=1, valid=True, x_m=float(x), y_m=0.0, position_sigma_m=0.1)]
        for f, x in enumerate(first)
    ]
    frames += [[] for _ in range(round(gap_s * FPS))]
    rest_x = float(first[-1]) + ahead_m
    start = len(frames)
    return frames + [
        [GroundState(frame=start + k, track_id=2, valid=True, x_m=rest_x, y_m=0.0, position_sigma_m=0.1)]
        for k in range(round(rest_s * FPS))
    ]


@pytest.mark.parametrize(
    "gap_s, ahead_m, reported",
    [
        (1.0, 15.0, True),  # lost while braking, found at rest 15 m on, before the tracker gave up
        (4.0, 15.0, True),  # the same after the lost track was closed
        (1.0, 80.0, False),  # farther than it could have gone: another object, which never moved
    ],
)
def test_a_vehicle_lost_while_braking_and_found_at_rest_farther_on_keeps_its_motion(gap_s, ahead_m, reported):
    events = _track_lost_while_braking(gap_s, ahead_m)
    assert bool(events) is reported
    assert all(e.track_ids == [2] for e in events)


@pytest.mark.parametrize(
    "gap_s, moved_m, same_vehicle",
    [
        (1.0, 0.5, True),  # the tracker lost the stopped vehicle and found it again under a new id
        (6.0, 0.5, True),  # the same after the first track was closed (within handover_s)
        (1.0, 60.0, False),  # another vehicle at rest farther on is another vehicle
    ],
)
def test_a_stopped_vehicle_whose_track_breaks_keeps_its_identity(gap_s, moved_m, same_vehicle):
    from traffic3d.core.actev.names import STATIONARY_VEHICLE
    from traffic3d.core.testing import feed_events

    frames = _handed_on(_profile((3, 20, 20), (4, 20, 0), (8, 0, 0)), gap_s, moved_m, 8.0)
    # every rest reported, even of a box never seen to move, so that both tracks report theirs
    plugin = StationaryEvents(
        StationaryConfig(min_duration_s=3.0, track_gap_s=3.0, require_motion_before=False)
    )
    stops = [e for e in feed_events(plugin, frames, FPS, (640, 480)) if not e.ongoing]
    by_track = {e.track_ids[0]: int(e.attributes[STATIONARY_VEHICLE]) for e in stops}
    assert by_track == ({1: 1, 2: 1} if same_vehicle else {1: 1, 2: 2})


@pytest.mark.parametrize("coverage_min, fitted", [(0.5, False), (0.1, True)])
def test_a_window_is_fitted_only_when_its_frames_hold_enough_samples(coverage_min, fitted):
    from traffic3d.plugins.stationary import window_speed

    # (frame, t, x, y, sigma): three samples at each end of a 3 s window, 24 frames unseen between
    frames = [0, 1, 2, 28, 29, 30]
    samples = np.array([(f, f / FPS, 0.0, 0.0, 0.1) for f in frames])
    measured = window_speed(samples, 3.0, 6.0, lambda speed, sigma: True, coverage_min)
    assert (measured is not None) is fitted
    if fitted:
        assert measured[0] == pytest.approx(0.0)


@pytest.mark.parametrize("coverage_min, reported", [(0.5, False), (0.0, True)])
def test_a_track_seen_only_before_and_after_a_long_gap_is_not_taken_for_rest(coverage_min, reported):
    """The tracker coasts a box unseen for 2.6 s and gives it a nearby detection: four positions
    at each end of the window are no evidence of a rest."""
    from traffic3d.core.testing import feed_events

    seen = [*range(4), *range(30, 34)]
    frames = [
        [GroundState(frame=f, track_id=1, valid=True, x_m=0.5 * (f >= 30), y_m=0.0, position_sigma_m=0.1)]
        if f in seen
        else []
        for f in range(34)
    ]
    plugin = StationaryEvents(
        StationaryConfig(min_duration_s=3.0, track_gap_s=3.0, window_coverage_min=coverage_min)
    )
    events = [e for e in feed_events(plugin, frames, FPS, (640, 480)) if e.event_type == STATIONARY]
    assert bool(events) is reported


def test_a_vehicle_seen_at_rest_needs_no_new_motion_to_be_at_rest_under_a_new_track():
    """Track 1 is at rest from the stream's start (exempt from `require_motion_before`); the
    tracker loses it for 6 s and finds it again, at rest, as track 2: the same vehicle, whose
    rest was accepted once, so track 2's is reported too, under the vehicle's identity."""
    from traffic3d.core.actev.names import STATIONARY_VEHICLE
    from traffic3d.core.testing import feed_events

    frames = _handed_on(_profile((8, 0, 0)), 6.0, 0.5, 8.0)
    plugin = StationaryEvents(
        StationaryConfig(min_duration_s=3.0, track_gap_s=3.0, require_motion_before=True)
    )
    stops = [e for e in feed_events(plugin, frames, FPS, (640, 480)) if not e.ongoing]
    assert {e.track_ids[0]: int(e.attributes[STATIONARY_VEHICLE]) for e in stops} == {1: 1, 2: 1}


@pytest.mark.parametrize("gap_s", [2.5, 4.0])  # the first track lost, or already closed
def test_a_vehicle_there_from_the_start_stays_exempt_when_its_track_breaks_before_its_rest_shows(gap_s):
    """Track 1 is at rest from the stream's start but lost after 1 s, before 3 s of rest could
    show; track 2, born where it was, well after the stream's start, is that vehicle."""
    from traffic3d.core.testing import feed_events

    frames = _handed_on(_profile((1, 0, 0)), gap_s, 0.3, 8.0)
    plugin = StationaryEvents(
        StationaryConfig(min_duration_s=3.0, track_gap_s=3.0, require_motion_before=True)
    )
    stops = [e for e in feed_events(plugin, frames, FPS, (640, 480)) if not e.ongoing]
    assert [e.track_ids for e in stops] == [[2]]


def test_the_jitter_of_a_box_that_never_moves_is_not_motion():
    """A box at rest with 2 m of jitter a frame, born well into the stream: tested at every frame,
    single positions would in time stray beyond three position errors of the first; the means
    of a second do not."""
    events = _run(
        _profile((30, 0, 0)),
        noise_m=2.0,
        sigma_m=2.0,
        first_frame=50,
        require_motion_before=True,
        speed_max_mps=2.8,
        speed_move_mps=4.2,
    )
    assert events == []


def test_a_vehicle_first_seen_already_slowing_down_has_moved():
    """Born at 8 m/s, at rest 2 s later: never under way over a whole window, but its first
    second and its last lie metres apart."""
    events = _run(
        _profile((2, 8, 0), (10, 0, 0)), first_frame=50, require_motion_before=True, min_duration_s=3.0
    )
    assert [e.ongoing for e in events] == [True, False]


@pytest.mark.parametrize("rest_s, reported", [(3.2, False), (10.0, True)])
def test_a_track_that_continues_a_fast_vehicle_at_rest_waits_for_its_braking(rest_s, reported):
    """Track 1 cruises at 25 m/s and is lost; 0.5 s later track 2 is at rest 10 m on. If it is
    that vehicle, it halted faster than tyres allow (25 / 9.81 = 2.5 s), so its rest counts only
    once it outlasts the braking it skipped: a box that stands 3.2 s and is gone is not reported."""
    from traffic3d.core.testing import feed_events

    frames = _handed_on(_profile((4, 25, 25)), 0.5, 10.0, rest_s)
    plugin = StationaryEvents(StationaryConfig(min_duration_s=3.0, track_gap_s=3.0))
    early = [e for e in feed_events(plugin, frames, FPS, (640, 480)) if e.ongoing]
    assert bool(early) is reported
    if reported:
        born = 45  # frames 0-39 cruising, 5 unseen
        assert early[0].frame > born + 33, "later than the 3 s of rest alone"


@pytest.mark.parametrize("rest_s, reported", [(3.2, False), (10.0, True)])
def test_where_two_vehicles_could_have_become_a_track_the_stricter_braking_holds(rest_s, reported):
    """Track 3 passed the spot at 25 m/s and was lost there 2.6 s ago; track 1, also at 25 m/s,
    was lost 10 m short of it 0.6 s ago. Track 2 then stands at the spot: were it track 3, its
    rest could count at once; were it track 1, only once it outlasts 25 / 9.81 s of braking. It
    may be either, so the stricter bound holds."""
    from traffic3d.core.testing import feed_events

    def state(f, track_id, x):
        return GroundState(frame=f, track_id=track_id, valid=True, x_m=x, y_m=0.0, position_sigma_m=0.1)

    frames = []
    for f in range(60 + round(rest_s * FPS)):
        seen = []
        if f <= 34:
            seen.append(state(f, 3, 100.0 - 2.5 * (34 - f)))
        if f <= 54:
            seen.append(state(f, 1, 90.0 - 2.5 * (54 - f)))
        if f >= 60:
            seen.append(state(f, 2, 100.0))
        frames.append(seen)
    plugin = StationaryEvents(StationaryConfig(min_duration_s=3.0, track_gap_s=3.0))
    early = [e for e in feed_events(plugin, frames, FPS, (640, 480)) if e.ongoing]
    assert [e.track_ids for e in early] == ([[2]] if reported else [])


def _swapped_back(
    speed_mps: float = 15.0, on_first_s: float = 1.3, unseen_s: float = 0.5, back_m: float = 25.0
):
    """A far box on one vehicle for `on_first_s`, unseen for `unseen_s`, then on the next vehicle
    of the column, found `back_m` behind where the first was last seen (2.3 s of headway), which
    drives on: a tracker swapping two far vehicles (as on RoadTrack's K221)."""
    first = 100.0 + speed_mps * np.arange(round(on_first_s * FPS)) / FPS
    second = first[-1] - back_m + speed_mps * np.arange(1, round(15 * FPS)) / FPS
    return np.concatenate([first, np.full(round(unseen_s * FPS), np.nan), second])


@pytest.mark.parametrize("robust_rest, reported", [(True, False), (False, True)])
def test_a_box_swapped_back_along_a_column_of_moving_vehicles_is_not_at_rest(robust_rest, reported):
    """The least-squares slope over the swap is near zero; the median slope is the drive's."""
    settings = {"speed_max_mps": 2.8, "speed_move_mps": 4.2, "min_duration_s": 3.0, "window_max_s": 6.0}
    events = _run(
        _swapped_back(), sigma_m=3.0, robust_rest=robust_rest, require_motion_before=False, **settings
    )
    assert bool([e for e in events if e.ongoing]) == reported


def test_the_median_slope_speed_reads_a_drive_through_a_jump():
    from traffic3d.plugins.stationary import median_slope_speed

    t = np.arange(30) / FPS
    x, y = 5.0 + 3.0 * t, 2.0 - 4.0 * t  # 5 m/s
    window = np.column_stack([np.arange(30), t, x, y, np.ones(30)])
    assert median_slope_speed(window) == pytest.approx(5.0)
    window[20:, 2] -= 12.0  # the box jumps 12 m back onto the vehicle behind
    assert median_slope_speed(window) == pytest.approx(5.0, rel=0.05)
    at_rest = window[:1].repeat(5, axis=0)  # five samples at one time and place
    assert median_slope_speed(at_rest) == 0.0
