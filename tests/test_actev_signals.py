"""The frame-segment algebra the ActEV scorer is built on, against the sets of frames it stands for."""

from itertools import pairwise

from hypothesis import given
from hypothesis import strategies as st

from traffic3d.core.actev.signals import duration, inside, intersect, subtract, union

# raw spans that may overlap, touch or repeat, as references of one activity do
spans = st.lists(st.tuples(st.integers(0, 300), st.integers(1, 60)), max_size=8).map(
    lambda pairs: [(s, s + d) for s, d in pairs]
)
# what the scorer keeps of them: sorted, disjoint segments
segments = spans.map(lambda raw: union([raw]))


def frames(segs) -> set[int]:
    return {f for start, end in segs for f in range(start, end)}


@given(st.lists(spans, max_size=4))
def test_a_union_covers_every_frame_of_its_spans_in_sorted_disjoint_segments(many):
    merged = union(many)
    assert frames(merged) == set().union(*(frames(s) for s in many))
    assert all(start < end for start, end in merged)
    assert all(a_end < b_start for (_, a_end), (b_start, _) in pairwise(merged))


@given(segments, segments)
def test_an_intersection_covers_the_frames_both_cover(a, b):
    assert frames(intersect(a, b)) == frames(a) & frames(b)
    assert intersect(a, b) == intersect(b, a)


@given(segments, segments)
def test_a_difference_covers_the_frames_of_the_first_not_in_the_second(a, b):
    assert frames(subtract(a, b)) == frames(a) - frames(b)


@given(segments, segments)
def test_one_set_of_segments_is_inside_another_when_its_frames_are(a, b):
    assert inside(a, b) == (frames(a) <= frames(b))


@given(segments, segments)
def test_durations_count_frames_and_the_parts_of_a_union_add_up(a, b):
    assert duration(a) == len(frames(a))
    both = duration(intersect(a, b))
    assert duration(union([a, b])) == duration(a) + duration(b) - both
    assert duration(subtract(a, b)) == duration(a) - both
