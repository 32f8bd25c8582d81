"""Events carry media times: the frame clock keeps anchors only at gaps, and a run stamps every
event with the times of its first and last frames."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.runtime.frame_clock import FrameClock
from traffic3d.core.runtime.runner import run
from traffic3d.schemas import Event, FrameMeta

from .conftest import chain_config, write_yaml


@pytest.mark.parametrize(
    "seen, anchors, asked, expected",
    [
        ([(f, f / 10) for f in range(100)], 1, {0: 0.0, 55: 5.5, 99: 9.9}, None),
        (
            [(f, f / 10) for f in range(50)] + [(f, f / 10 + 3.0) for f in range(50, 100)],
            2,
            {49: 4.9, 50: 8.0},
            None,
        ),
        ([(f, f / 10 + 0.0001) for f in range(10)], 1, {5: 0.5001}, None),
        ([], 0, {7: 0.0}, None),
    ],
)
def test_the_clock_keeps_anchors_only_at_gaps(seen, anchors, asked, expected):
    clock = FrameClock(10.0)
    for frame, t in seen:
        clock.see(frame, t)
    assert len(clock.frames) == anchors
    for frame, t in asked.items():
        assert clock.time_s(frame) == pytest.approx(t)


@settings(max_examples=200, deadline=None)
@given(
    steps=st.lists(
        st.tuples(st.integers(0, 3), st.sampled_from([0.0, 0.0, 0.0, 0.013, -0.02, 1.5])), max_size=80
    )
)
def test_every_frame_seen_reads_back_its_own_time(steps):
    """Frames in order, some repeated or skipped, some off the constant rate by more or less than a
    quarter period: every one reads back the time it was seen with."""
    clock, frame, t, seen = FrameClock(25.0), 0, 0.0, {}
    for skip, jitter_s in steps:
        frame += skip
        t += skip / 25.0 + jitter_s
        clock.see(frame, t)
        seen[frame] = t  # a frame seen again takes its latest time
    for f, expected in seen.items():
        assert clock.time_s(f) == pytest.approx(max(expected, 0.0), abs=0.25 / 25.0 + 1e-9)


def test_a_runs_events_carry_the_media_times_of_their_frames(tmp_path):
    config = write_yaml(tmp_path / "run.yaml", chain_config(tmp_path / "run", frames=120))
    run(load_config(config), tmp_path / "run", quiet=True)
    times = {f.frame: f.timestamp_s for f in read_records(tmp_path / "run" / "frames.arrow", FrameMeta)}
    events = read_records(tmp_path / "run" / "events.arrow", Event)
    assert events
    for event in events:
        assert event.start_s == pytest.approx(times[event.start_frame])
        assert event.end_s == pytest.approx(times[event.end_frame])
