"""SampleBuffer against a plain list of rows: appends, drops by time, compaction and growth."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from traffic3d.core.kinematics.sample_buffer import SampleBuffer


@settings(max_examples=200, deadline=None)
@given(steps=st.lists(st.tuples(st.floats(0, 2), st.floats(0, 5)), min_size=1, max_size=300))
def test_the_buffer_holds_exactly_the_rows_a_list_would(steps):
    buffer, reference, t = SampleBuffer(3, time_column=0, capacity=4), [], 0.0
    for dt, keep_s in steps:
        t += dt
        row = (t, 2 * t, -t)
        buffer.append(row)
        reference.append(row)
        buffer.drop_before(t - keep_s)
        reference = [r for r in reference if r[0] >= t - keep_s]
        assert len(buffer) == len(reference)
        np.testing.assert_array_equal(buffer.rows, np.array(reference).reshape(-1, 3))
        assert tuple(buffer.last) == reference[-1]


def test_an_empty_buffer_has_no_last_row():
    with pytest.raises(IndexError):
        _ = SampleBuffer(2, time_column=0).last


@pytest.mark.parametrize("t, kept", [(-1.0, 4), (1.0, 3), (1.5, 2), (3.0, 1), (9.0, 0)])
def test_the_rows_since_a_time_are_those_from_it_on(t, kept):
    buffer = SampleBuffer(2, time_column=0)
    for row in [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0), (3.0, 3.0)]:
        buffer.append(row)
    assert buffer.since(t).tolist() == [[v, v] for v in (0.0, 1.0, 2.0, 3.0)][4 - kept :]
