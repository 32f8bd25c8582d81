"""People's heights through a camera, and the road plane that makes them adults'."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.stature import road_height_m, standing, statures_m
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.synth.people import walking_people

WIDTH, HEIGHT = 1920, 1080


def _camera(height_m=6.0, road_m=0.0, roll_rad=0.0, distortion=None):
    return look_at_camera(
        np.array([0.0, 0.0, road_m + height_m]), 0.3, 0.45, 1400, WIDTH, HEIGHT, distortion, roll_rad
    )


def _people(camera, stature_sd_m=0.07, road_m=0.0, seed=0):
    """Boxes of people walking in front of the camera (`core/synth/people.py`), and each box's
    person's stature."""
    people, statures = walking_people(
        camera, np.random.default_rng(seed), 60, 5, stature_sd_m, road_height_m=road_m
    )
    return np.vstack(people), np.repeat(statures, [len(b) for b in people])


@pytest.mark.parametrize(
    ("camera", "rtol"),
    [
        (_camera(), 1e-9),
        (_camera(height_m=3.5), 1e-9),
        (_camera(roll_rad=0.05), 1e-9),
        # a box bounds the person in the distorted image, where the axis bends: within 3.5 % at the
        # corners
        (_camera(distortion=np.array([-0.3, 0.1, 0, 0, 0])), 0.035),
    ],
    ids=["6 m up", "3.5 m up", "rolled 3 degrees", "a wide lens"],
)
def test_people_come_out_at_their_statures(camera, rtol):
    """Exactly, though a person's axis leans away from the image centre (its box's middle is
    not above its feet)."""
    boxes, statures = _people(camera)
    measured = statures_m(camera, boxes)
    assert len(measured) == len(statures)
    np.testing.assert_allclose(measured, statures, rtol=rtol)


@settings(max_examples=25, deadline=None)
@given(road=st.floats(-10.0, 10.0), height=st.floats(2.5, 15.0))
def test_the_road_plane_that_makes_them_adults_is_found(road, height):
    camera = _camera(height_m=height, road_m=road)
    boxes, _ = _people(camera, stature_sd_m=0.0, road_m=road)
    assert road_height_m(camera, boxes) == pytest.approx(road, abs=0.02 * height)
    if camera.centre_m[2] > 1.0:
        # through the same camera with the road taken at z = 0, they are all taller or shorter
        taken = np.median(statures_m(camera, boxes, 0.0))
        assert taken == pytest.approx(1.70 * (camera.centre_m[2] / height), rel=0.02)


def test_people_no_plane_makes_adults_are_refused():
    camera = _camera()
    with pytest.raises(CalibrationError, match="median of 0 people"):
        road_height_m(camera, np.zeros((0, 4)))


@pytest.mark.parametrize(
    ("box", "kept"),
    [
        ((100, 100, 140, 200), True),  # 40 x 100 px: a person standing
        ((100, 100, 200, 200), False),  # as wide as tall: sitting, bending, a trolley
        ((100, 100, 108, 120), False),  # 20 px tall: the head's top is a pixel or two
        ((0, 100, 40, 200), False),  # cut by the left border
        ((100, 980, 140, 1080), False),  # cut by the bottom: the feet are not in the frame
    ],
)
def test_standing_people_are_whole_tall_and_narrow(box, kept):
    assert standing(np.array([box], float), WIDTH, HEIGHT)[0] == kept
