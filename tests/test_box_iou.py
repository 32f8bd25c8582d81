"""The two IoUs: the RoadTrack scorer's one pair at a time, and the trackers' matrix of every pair."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from traffic3d.core.roadtrack.scoring import box_iou
from traffic3d.core.tracking.boxes import iou_matrix

boxes = st.tuples(st.floats(0, 1000), st.floats(0, 1000), st.floats(0.5, 300), st.floats(0.5, 300)).map(
    lambda b: (b[0], b[1], b[0] + b[2], b[1] + b[3])
)


@given(boxes, boxes)
def test_the_scorer_s_iou_is_the_tracker_s_and_lies_between_0_and_1(a, b):
    one = box_iou(a, b)
    assert np.isclose(one, iou_matrix(np.array([a]), np.array([b]))[0, 0], rtol=1e-9, atol=1e-12)
    assert 0.0 <= one <= 1.0 + 1e-12
    assert np.isclose(one, box_iou(b, a), rtol=1e-12, atol=1e-15)


@given(boxes, st.floats(-500, 500), st.floats(-500, 500))
def test_a_box_overlaps_itself_wholly_and_a_shifted_copy_less(box, dx, dy):
    assert np.isclose(box_iou(box, box), 1.0)
    moved = (box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy)
    assert box_iou(box, moved) <= 1.0 + 1e-12
    if abs(dx) > box[2] - box[0] + 1e-6 or abs(dy) > box[3] - box[1] + 1e-6:  # apart
        assert box_iou(box, moved) == 0.0
