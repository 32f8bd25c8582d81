"""The kinematic plugin's robustness policies on hand-made tracks: `split_on_artefacts` cuts a
track where its motion is no vehicle's (an identity handed to another vehicle, a static false
box handed to a passing car), and `speed_sigma_max_mps` keeps a track's first and last,
badly known speeds from counting as motion. Each case is run with the policy off (the false
event it exists for) and on (none), and real events survive it."""

import numpy as np
import pytest

from traffic3d.core.actev.names import STARTS, STOPS, TURNS_LEFT
from traffic3d.core.testing import feed_events, track_frames
from traffic3d.plugins.kinematic import KinematicConfig, KinematicEvents

FPS = 30.0
# the settings the shipped video configs use
VIDEO = {
    "full_windows": False,
    "turn_angle": "settled",
    "end_speeds": "settled",
    "border_gap_s": 0.5,
    "turn_radius_min_m": 3.0,
    "lateral_accel_max_mps2": 8.0,
    "track_ends": "evidence",
    "velocity_span_min_s": 0.5,
    "velocity_span_max_s": 3.0,
}
SPLIT = {"split_on_artefacts": True}
BIRTH = {"speed_sigma_max_mps": 0.5}
T = np.arange(0, 4, 1 / FPS)


def events(xy: np.ndarray, sigma_m: float = 0.1, **settings) -> list[str]:
    """The event types of one track with these ground positions, inside a longer stream."""
    plugin = KinematicEvents(KinematicConfig(**{**VIDEO, **settings}))
    return [e.event_type for e in feed_events(plugin, track_frames(xy, sigma_m=sigma_m, lead=60), FPS)]


def _line(x0, y0, vx, vy, t=T) -> np.ndarray:
    return np.column_stack([x0 + vx * t, y0 + vy * t])


def _rest(seconds: float, noise_m: float, seed: int, at=(0.0, 0.0)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.array(at) + rng.normal(0, noise_m, (round(seconds * FPS), 2))


def _birth_noise(seed: int) -> np.ndarray:
    """A car at rest seen with 0.3 m of noise, whose first five boxes slide 1 m in."""
    xy = _rest(10, 0.3, seed)
    xy[:5, 0] += np.linspace(-1.0, 0, 5)
    return xy


CASES = {
    # east at 10 m/s, then the track jumps to a car 3.5 m to its north heading north
    "identity jumps to the next lane": (
        np.vstack([_line(0, 0, 10, 0), _line(40, 3.5, 0, 10)]),
        0.1,
        SPLIT,
        [TURNS_LEFT],
    ),
    # two cars cross at right angles; the track leaves one for the other where they meet
    "identity handed over at a crossing": (
        np.vstack([_line(0, 0, 10, 0), _line(40, 0, 0, 10)[1:]]),
        0.1,
        SPLIT,
        [TURNS_LEFT],
    ),
    # a static false box (20 s, half a metre of uncertainty) handed to a car passing 4 m from it
    "static box taken over by a passing car": (
        np.vstack([_rest(20, 0.25, 1), _line(4, 0, 12, 0)]),
        0.5,
        SPLIT,
        [STARTS],
    ),
    "speed noise at a track's birth": (_birth_noise(7), 0.3, BIRTH, [STOPS]),
    "speed noise at a track's end": (_birth_noise(22), 0.3, BIRTH, [STARTS]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_an_artefact_gives_its_false_event_with_the_policy_off_and_none_with_it_on(case):
    xy, sigma, policy, false_events = CASES[case]
    assert events(xy, sigma) == false_events
    assert events(xy, sigma, **policy) == []


def _turn() -> np.ndarray:
    """40 m east at 8 m/s, a quarter circle of 12 m radius, then north."""
    approach = np.arange(-40, 0, 8 / FPS)
    angle = np.linspace(0, np.pi / 2, round(12 * np.pi / 2 / 8 * FPS))
    return np.vstack(
        [
            np.column_stack([approach, 0 * approach]),
            np.column_stack([12 * np.sin(angle), 12 - 12 * np.cos(angle)]),
            _line(12, 12, 0, 8),
        ]
    )


def _profile(v: np.ndarray, before_s: float = 0.0, v_before: float = 0.0) -> np.ndarray:
    lead = np.full(round(before_s * FPS), v_before)
    x = np.cumsum(np.concatenate([lead, v])) / FPS
    return np.column_stack([x, 0 * x])


REAL = {
    "a 90-degree turn": (_turn(), [TURNS_LEFT]),
    "a start after 20 s at rest": (_profile(np.minimum(2.0 * T, 10.0), before_s=20), [STARTS]),
    "a hard start at 5 m/s^2 after 20 s at rest": (
        _profile(np.minimum(5.0 * T, 14.0), before_s=20),
        [STARTS],
    ),
    "braking at 8 m/s^2 from 54 km/h": (
        _profile(np.concatenate([np.maximum(15 - 8 * T, 0), np.zeros(90)]), 2, 15),
        [STOPS],
    ),
}


@pytest.mark.parametrize("case", list(REAL))
def test_real_events_survive_both_policies(case):
    xy, expected = REAL[case]
    assert events(xy) == expected
    assert events(xy, **SPLIT, **BIRTH) == expected


def test_a_preset_names_its_switches_once_and_a_config_s_own_keys_override_it():
    from traffic3d.core.kinematics.presets import PRESETS

    video = KinematicConfig(preset="video")
    assert video.split_on_artefacts and video.speed_sigma_max_mps == 0.5 and video.track_ends == "evidence"
    assert KinematicConfig(preset="video", split_on_artefacts=False).split_on_artefacts is False
    assert KinematicConfig(preset="paper") == KinematicConfig(preset="paper", **PRESETS["paper"])
    assert KinematicConfig(preset="meva-annotations").cut_turns and not KinematicConfig().cut_turns
    with pytest.raises(ValueError, match="preset"):
        KinematicConfig(preset="fast")
