"""The homography geometry, its file, and the `homography` projector on tracks with known motion."""

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from traffic3d.core.errors import CalibrationError, FormatError
from traffic3d.core.formats.homography_yaml import load_homography
from traffic3d.core.geometry.homography import Homography
from traffic3d.core.hooks import StreamInfo
from traffic3d.plugins.homography import HomographyConfig, HomographyProjector
from traffic3d.schemas import FrameMeta, Track, TrackState

W, H = 640, 540
# a road seen from above and ahead: rows further up the image are further away (RoadTrack K204's matrix)
MATRIX = [
    [-1.5300661060391503, -4.349911127825287, 842.7339796885417],
    [-1.4046107834096255, -46.171610180800414, 5303.801856342663],
    [-0.0003922084436943181, -0.011565703473023539, 1.0],
]
UNITS_PER_M = 9.2


def _homography() -> Homography:
    return Homography(np.array(MATRIX), UNITS_PER_M, W, H)


@settings(max_examples=200, deadline=None)
@given(st.floats(0, W), st.floats(120, H))
def test_road_points_map_back_to_their_pixels(u, v):
    h = _homography()
    road, ok = h.to_road(np.array([[u, v]]))
    assert ok[0]
    assert np.allclose(h.to_image(road), [[u, v]], atol=1e-6)


@settings(max_examples=200, deadline=None)
@given(st.floats(0, W), st.floats(120, H))
def test_jacobian_matches_finite_differences(u, v):
    h = _homography()
    points, jac, ok = h.to_road_with_jacobian(np.array([[u, v]]))
    step = 1e-4
    du = (h.to_road(np.array([[u + step, v]]))[0] - h.to_road(np.array([[u - step, v]]))[0]) / (2 * step)
    dv = (h.to_road(np.array([[u, v + step]]))[0] - h.to_road(np.array([[u, v - step]]))[0]) / (2 * step)
    assert ok[0]
    assert np.allclose(jac[0], np.column_stack([du[0], dv[0]]), rtol=1e-5, atol=1e-9)
    assert np.array_equal(points, h.to_road(np.array([[u, v]]))[0])


def test_points_beyond_the_horizon_are_flagged_not_nan():
    h = _homography()
    horizon_v = -1.0 / MATRIX[2][1]  # W = 0 on this row at u = 0 (the h20 term is small)
    road, ok = h.to_road(np.array([[0.0, horizon_v - 50], [W / 2, H]]))
    assert ok.tolist() == [False, True]
    assert np.isfinite(road).all() and (road[0] == 0).all()


@pytest.mark.parametrize(
    "matrix, units, message",
    [
        ([[1, 0, 0], [0, 1, 0], [0, 0, 0]], 1.0, "singular"),
        ([[1, 0, 0], [0, 1, 0], [0, 0, float("nan")]], 1.0, "finite 3x3"),
        ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], 0.0, "units_per_m"),
    ],
    ids=["a singular matrix", "a NaN entry", "a zero scale"],
)
def test_degenerate_homographies_are_refused(matrix, units, message):
    with pytest.raises(CalibrationError, match=message):
        Homography(np.array(matrix, float), units, W, H)


def _file(tmp_path, **content):
    data = {"image_to_road": MATRIX, "units_per_m": UNITS_PER_M, "image": {"width_px": W, "height_px": H}}
    data.update(content)
    path = tmp_path / "road.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    "content, message",
    [
        ({"units_per_m": -1}, "units_per_m"),
        ({"image_to_road": [[1, 0], [0, 1]]}, "image_to_road"),
        ({"ignore_regions_px": [[10, 10, 5, 20]]}, "ignore_regions_px"),
        ({"extra": 1}, "extra"),
    ],
    ids=["a negative scale", "a 2x2 matrix", "an inside-out region", "an unknown key"],
)
def test_a_bad_homography_file_is_one_line_naming_file_and_key(tmp_path, content, message):
    path = _file(tmp_path, **content)
    with pytest.raises(FormatError, match=message) as error:
        load_homography(path)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def _projector(tmp_path, **settings_):
    projector = HomographyProjector(
        HomographyConfig(homography=_file(tmp_path, **settings_.pop("file", {})), **settings_)
    )
    projector.traffic3d_stream_start(stream=StreamInfo("test", 10.0, W, H))
    return projector


def _track_at(frame, road_xy, h, track_id=1, height_px=20.0):
    """A confirmed track whose box bottom centre lies over the road point `road_xy`."""
    ((u, v),) = h.to_image(np.array([road_xy]))
    box = (u - height_px / 2, v - height_px, u + height_px / 2, v)
    return Track(frame=frame, track_id=track_id, box_px=box, state=TrackState.CONFIRMED, class_name="car")


def _meta(frame):
    return FrameMeta(frame=frame, source="test", timestamp_s=frame / 10.0, width_px=W, height_px=H)


def test_a_vehicle_driving_at_20_mps_along_the_road_reads_20_mps(tmp_path):
    projector = _projector(tmp_path, velocity="positions", velocity_window_s=1.0)
    h = _homography()
    start = h.to_road(np.array([[W / 2, 450.0]]))[0][0]
    direction = h.to_road(np.array([[W / 2, 300.0]]))[0][0] - start
    direction /= np.linalg.norm(direction)
    states = []
    for f in range(20):
        xy = start + direction * 20.0 * f / 10.0
        states += projector.traffic3d_project(frame=_meta(f), tracks=[_track_at(f, xy, h)])
    last = states[-1]
    assert last.valid and last.speed_mps == pytest.approx(20.0, rel=1e-6)
    assert last.heading_rad == pytest.approx(math.atan2(direction[1], direction[0]), abs=1e-6)
    assert last.position_sigma_m > 0


@pytest.mark.parametrize(
    "box, file, reason",
    [
        ((300, 100, 320, 120), {"ignore_regions_px": [[290, 90, 330, 130]]}, "in an ignore region"),
        ((300, 520, 320, 539.5), {}, "box cut by the image border"),
        ((300, 0, 320, 10), {}, "at or above the horizon"),
        ((0.5, 300, 40, 330), {}, "box cut by the image border"),
    ],
    ids=[
        "a box centred in an ignore region",
        "a box cut by the bottom border",
        "a box above the horizon",
        "a box cut at the side (its bottom centre slides with the cut)",
    ],
)
def test_states_that_cannot_be_placed_on_the_road_are_invalid_with_the_reason(tmp_path, box, file, reason):
    projector = _projector(tmp_path, file=file)
    track = Track(frame=0, track_id=3, box_px=box, state=TrackState.CONFIRMED, class_name="car")
    (state,) = projector.traffic3d_project(frame=_meta(0), tracks=[track])
    assert not state.valid and state.invalid_reason == reason


def test_a_stream_of_another_size_is_a_config_error(tmp_path):
    projector = HomographyProjector(HomographyConfig(homography=_file(tmp_path)))
    with pytest.raises(Exception, match="640x540"):
        projector.traffic3d_stream_start(stream=StreamInfo("test", 10.0, 1280, 720))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-50, 50), min_size=4, max_size=4))
def test_closed_form_spectral_norm_matches_the_svd(entries):
    from traffic3d.core.kinematics.position_history import spectral_norms

    matrix = np.array(entries).reshape(1, 2, 2)
    assert spectral_norms(matrix)[0] == pytest.approx(np.linalg.norm(matrix[0], ord=2), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize(
    ("box_point", "box", "valid"),
    [
        ("bottom_centre", (300, 1, 340, 200), True),  # a top cut does not move the bottom edge
        ("centre", (300, 1, 340, 200), False),  # it moves the centre: invalid
        ("centre", (300, 150, 340, 250), True),
    ],
    ids=["bottom centre, top cut", "centre, top cut", "centre, whole box"],
)
def test_a_box_seen_from_straight_above_is_placed_by_its_centre(tmp_path, box_point, box, valid):
    """`box_point: centre`: the road point is the box's centre (a camera looking straight down
    sees each vehicle's outline), and a box the border cuts on any edge is invalid."""
    projector = _projector(tmp_path, box_point=box_point, velocity="positions")
    track = Track(frame=0, track_id=3, box_px=box, state=TrackState.CONFIRMED, class_name="car")
    (state,) = projector.traffic3d_project(frame=_meta(0), tracks=[track])
    assert state.valid == valid
    if valid:
        row = box[3] if box_point == "bottom_centre" else (box[1] + box[3]) / 2
        expected = _homography().to_road(np.array([[(box[0] + box[2]) / 2, row]]))[0][0]
        assert (state.x_m, state.y_m) == pytest.approx(tuple(expected))


def test_the_centre_with_the_trackers_velocity_is_refused(tmp_path):
    with pytest.raises(ValueError, match="box_point: centre needs velocity: positions"):
        HomographyConfig(homography=_file(tmp_path), box_point="centre", velocity="tracker")
