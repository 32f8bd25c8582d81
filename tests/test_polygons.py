"""Footprint quadrangles: their distances and the normal of the sides where two meet, with
known answers, and the same answers whichever way the road is turned."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from traffic3d.core.geometry.polygons import box_footprint, contact_normal, polygon_distance

CAR = box_footprint(np.zeros(2), 0.0, 4.5, 1.8)  # x in +-2.25, y in +-0.9


@pytest.mark.parametrize(
    ("centre", "heading_deg", "distance", "normal"),
    [
        ((6.0, 0.3), 0.0, 1.5, (1.0, 0.0)),  # ahead in its lane: nose to tail
        ((-5.0, -0.5), 0.0, 0.5, (-1.0, 0.0)),  # behind
        ((1.0, 3.0), 0.0, 1.2, (0.0, 1.0)),  # beside, in the next lane: side to side
        ((3.0, 2.0), 90.0, 0.0, (1.0, 0.0)),  # across its front corner, overlapping 0.15 m
    ],
    ids=["ahead", "behind", "beside", "T-bone overlap"],
)
def test_distance_and_contact_normal(centre, heading_deg, distance, normal):
    other = box_footprint(np.array(centre), math.radians(heading_deg), 4.5, 1.8)
    assert polygon_distance(CAR, other) == pytest.approx(distance)
    assert contact_normal(CAR, other) == pytest.approx(normal, abs=1e-9)


@given(
    st.floats(-20, 20),
    st.floats(-20, 20),
    st.floats(-math.pi, math.pi),
    st.floats(-math.pi, math.pi),
)
def test_the_normal_turns_with_the_road_and_flips_with_the_order(x, y, heading, turn):
    assume(math.hypot(x, y) > 6.0)  # apart (overlapping ones of the same centre have no one normal)
    other = box_footprint(np.array([x, y]), heading, 4.0, 2.0)
    rotation = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    normal = contact_normal(CAR, other)
    assert np.linalg.norm(normal) == pytest.approx(1.0)
    assert contact_normal(CAR @ rotation.T, other @ rotation.T) == pytest.approx(rotation @ normal, abs=1e-6)
    assert contact_normal(other, CAR) == pytest.approx(-normal, abs=1e-9)
