"""The turning model on hand-made paths: a turn cut short by its track's start or end turned at
least as far as seen (`cut_turns`), so its class is open upwards; or a turn already under way at
the track's first sample is none (`turn_start_seen`)."""

import math

import numpy as np
import pytest

from traffic3d.core.actev.names import TURNS_LEFT, U_TURN
from traffic3d.core.testing import feed_events, track_frames
from traffic3d.plugins.kinematic import KinematicEvents

from .test_synthetic_events import pinned_kinematic

FPS = 30.0
SPEED_MPS = 6.0


def _path(*phases: tuple[float, float]) -> np.ndarray:
    """Ground positions per frame at SPEED_MPS from (duration_s, turn_rate_degps) phases."""
    points, x, y, heading = [], 0.0, 0.0, 0.0
    for duration, rate in phases:
        for _ in range(round(duration * FPS)):
            heading += math.radians(rate) / FPS
            x += SPEED_MPS * math.cos(heading) / FPS
            y += SPEED_MPS * math.sin(heading) / FPS
            points.append((x, y))
    return np.array(points)


def _events(path: np.ndarray, **settings) -> list:
    plugin = KinematicEvents(pinned_kinematic().model_copy(update=settings))
    return feed_events(plugin, track_frames(path, track_id=5), FPS)


STRAIGHT = (2.0, 0.0)


@pytest.mark.parametrize(
    ("case", "phases", "cut_turns", "expected"),
    [
        # (event type, whether inferred from the track's end) for each event found
        ("120 deg, the track ends mid-turn", [STRAIGHT, (4.0, 30.0)], True, {(TURNS_LEFT, 1), (U_TURN, 1)}),
        ("the same, the paper's rule", [STRAIGHT, (4.0, 30.0)], False, {(TURNS_LEFT, 0)}),
        ("120 deg seen whole", [STRAIGHT, (4.0, 30.0), STRAIGHT], True, {(TURNS_LEFT, 0)}),
        ("50 deg, the track ends mid-turn", [STRAIGHT, (2.5, 20.0)], True, {(TURNS_LEFT, 1)}),
        ("20 deg, the track ends mid-turn", [STRAIGHT, (1.2, 20.0)], True, {(TURNS_LEFT, 1)}),
        ("the same, the paper's rule", [STRAIGHT, (1.2, 20.0)], False, set()),
        ("a 20 deg bend seen whole", [STRAIGHT, (1.2, 20.0), STRAIGHT], True, set()),
        ("20 deg, the track begins mid-turn", [(1.2, 20.0), STRAIGHT], True, {(TURNS_LEFT, 1)}),
    ],
)
def test_a_turn_cut_short_is_a_lower_bound(case, phases, cut_turns, expected):
    found = _events(_path(*phases), cut_turns=cut_turns)
    assert {(e.event_type, int(e.attributes["inferred_from_track_end"])) for e in found} == expected, case
    for event in found:
        angle = abs(event.attributes["turn_angle_deg"])
        if event.event_type == U_TURN:
            assert angle >= 90 and event.score <= 0.5  # ranked below every U-turn seen whole
        elif angle <= 30:
            assert event.score <= 0.5 * 30 / 90  # below every turn seen whole


@pytest.mark.parametrize(
    ("case", "phases", "turn_start_seen", "expected"),
    [
        ("40 deg under way at the track's first sample", [(1.0, 40.0), (3.0, 0.0)], True, set()),
        ("the same, turns from any start", [(1.0, 40.0), (3.0, 0.0)], False, {TURNS_LEFT}),
        (
            "40 deg begun 1 s after the track's start",
            [(1.0, 0.0), (1.0, 40.0), (3.0, 0.0)],
            True,
            {TURNS_LEFT},
        ),
        ("60 deg begun after 2 s", [STRAIGHT, (2.0, 30.0), STRAIGHT], True, {TURNS_LEFT}),
    ],
)
def test_a_turn_must_be_seen_to_begin(case, phases, turn_start_seen, expected):
    found = _events(_path(*phases), turn_start_seen=turn_start_seen)
    assert {e.event_type for e in found} == expected, case


def test_a_turn_seen_to_begin_and_one_cut_short_are_not_both_asked_for():
    from traffic3d.plugins.kinematic import KinematicConfig

    with pytest.raises(ValueError, match="cut_turns and turn_start_seen contradict each other"):
        KinematicConfig(cut_turns=True, turn_start_seen=True)
