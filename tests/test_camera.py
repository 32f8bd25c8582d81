"""The camera model: round trips, invalid points, horizon, Jacobian, rotation, camera files."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from traffic3d.core.errors import CalibrationError, FormatError
from traffic3d.core.formats.camera_yaml import load_camera, read_camera_yaml, write_camera_yaml
from traffic3d.core.formats.krtd import format_krtd, parse_krtd, read_krtd
from traffic3d.core.geometry.camera import Camera, Invalid
from traffic3d.core.geometry.synthetic_camera import look_at_camera

cameras = st.builds(
    lambda h, yaw, pitch, f, roll, aspect: look_at_camera(
        np.array([1.0, -2.0, h]), yaw, pitch, f, 1280, 720, roll_rad=roll, aspect=aspect
    ),
    st.floats(3, 40),
    st.floats(-np.pi, np.pi),
    st.floats(0.1, 1.3),
    st.floats(300, 3000),
    st.floats(-0.2, 0.2),
    st.floats(0.5, 2.0),
)


@settings(max_examples=60, deadline=None)
@given(cameras, st.lists(st.tuples(st.floats(0, 1279), st.floats(0, 719)), min_size=1, max_size=20))
def test_back_projection_then_projection_returns_the_pixel(camera, pixels):
    pixels = np.array(pixels)
    points, codes = camera.back_project(pixels)
    good = codes == Invalid.OK
    again, in_front = camera.project(points[good])
    assert in_front.all()
    assert np.abs(again - pixels[good]).max(initial=0) < 1e-6


@settings(max_examples=60, deadline=None)
@given(cameras, st.floats(-30, 30), st.floats(-30, 30))
def test_projection_then_back_projection_returns_the_ground_point_within_a_micrometre(camera, dx, dy):
    ahead = camera.centre_m[:2] + 20 * camera.R[2, :2] / max(np.linalg.norm(camera.R[2, :2]), 1e-9)
    point = np.array([[ahead[0] + dx, ahead[1] + dy, 0.0]])
    pixel, in_front = camera.project(point)
    if not in_front[0]:
        return
    back, codes = camera.back_project(pixel)
    if codes[0] == Invalid.OK:
        assert np.linalg.norm(back - point) < 1e-6


def meva_cameras(shared):
    return sorted((shared / "data" / "meva").glob("*/camera.krtd"))


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-0.4, 0.1),
    st.floats(-0.1, 0.15),
    st.lists(st.tuples(st.floats(0, 1279), st.floats(0, 719)), min_size=1, max_size=20),
)
def test_undistorting_then_distorting_returns_the_pixel(k1, k2, pixels):
    camera = look_at_camera(np.array([0, 0, 8.0]), 0.0, 0.4, 1000, 1280, 720, np.array([k1, k2, 0, 0, 0]))
    pixels = np.array(pixels)
    _, invertible = camera.normalised(pixels)  # a strong barrel lens folds back in the far corners
    ideal = camera.undistort_pixels(pixels[invertible])
    assert np.all(np.abs(camera.distort_pixels(ideal) - pixels[invertible]) < 1e-3)


def test_meva_cameras_round_trip_within_a_thousandth_of_a_pixel(shared):
    grid = np.stack(np.meshgrid(np.linspace(0, 1919, 25), np.linspace(0, 1071, 15)), -1).reshape(-1, 2)
    worst = 0.0
    for path in meva_cameras(shared)[::5]:
        camera = read_krtd(path)
        points, codes = camera.back_project(grid)
        good = codes == Invalid.OK
        again, _ = camera.project(points[good])
        worst = max(worst, np.abs(again - grid[good]).max())
    assert worst < 1e-3


def test_above_the_horizon_is_flagged_not_nan():
    camera = look_at_camera(np.array([0, 0, 10.0]), 0.0, 0.1, 1000, 1280, 720)
    points, codes = camera.back_project(np.array([[640, 0], [640, 719]]))
    assert list(codes) == [Invalid.ABOVE_HORIZON, Invalid.OK]
    assert np.isfinite(points).all()


def test_a_plane_above_the_camera_is_behind_it():
    camera = look_at_camera(np.array([0, 0, 10.0]), 0.0, 0.5, 1000, 1280, 720)
    _, codes = camera.back_project(np.array([[640, 700]]), height_m=20.0)
    assert codes[0] == Invalid.BEHIND_CAMERA


def test_the_horizon_passes_through_the_ground_vanishing_points():
    camera = look_at_camera(np.array([0, 0, 10.0]), 0.3, 0.2, 900, 1280, 720, roll_rad=0.05)
    line = camera.horizon()
    for direction in ([1, 0, 0], [0, 1, 0], [1, 1, 0]):
        vp = camera.vanishing_point(np.array(direction, float))
        assert abs(line @ (vp / vp[2])) < 1e-6
    below, _ = camera.project(np.array([[30.0 * np.cos(0.3), 30.0 * np.sin(0.3), 0.0]]))
    assert line @ np.append(below[0], 1) > 0


def test_the_ground_jacobian_maps_image_velocity_to_ground_velocity():
    camera = look_at_camera(np.array([0, 0, 8.0]), 0.0, 0.4, 1000, 1280, 720)
    start = np.array([[20.0, 1.0, 0.0]])
    velocity = np.array([3.0, -1.0])
    dt = 1e-4
    a, _ = camera.project(start)
    b, _ = camera.project(start + np.append(velocity * dt, 0))
    jac, codes = camera.ground_jacobian(a)
    assert codes[0] == Invalid.OK
    assert np.allclose(jac[0] @ ((b - a)[0] / dt), velocity, rtol=1e-4)


@pytest.mark.parametrize("turns", [1, 2, 3], ids=["a quarter turn", "a half turn", "three quarter turns"])
def test_a_rotated_image_sees_the_same_world(turns):
    camera = look_at_camera(
        np.array([0, 0, 8.0]), 0.7, 0.4, 1000, 1280, 720, distortion=np.array([-0.3, 0.1, 0.001, -0.002, 0.0])
    )
    rotated = camera.rotated(turns)
    points = np.array([[15.0, 12.0, 0.0], [25.0, 20.0, 1.5], [18.0, 8.0, 0.3]])
    pixels, _ = camera.project(points)
    expected = pixels
    width, height = 1280, 720
    for _ in range(turns):
        expected = np.column_stack([height - 1 - expected[:, 1], expected[:, 0]])
        width, height = height, width
    got, _ = rotated.project(points)
    assert np.abs(got - expected).max() < 1e-9
    assert (rotated.width_px, rotated.height_px) == (width, height)
    assert np.allclose(rotated.centre_m, camera.centre_m)


def test_krtd_round_trip_and_padding(shared):
    path = meva_cameras(shared)[0]
    camera = read_krtd(path)
    again = parse_krtd(format_krtd(camera))
    for name in ("K", "R", "t", "distortion"):
        assert np.array_equal(getattr(camera, name), getattr(again, name))
    short = parse_krtd("1000 0 640\n0 1000 360\n0 0 1\n1 0 0\n0 -1 0\n0 0 -1\n0 0 10\n-0.1 0.01\n")
    assert list(short.distortion) == [-0.1, 0.01, 0, 0, 0]


KRTD_ERRORS = [
    pytest.param("1 2\n", "expected 7 or 8 rows", id="too few rows"),
    pytest.param(
        "1000 0 640\n0 1000 360\n0 0 1\n1 0 0\n0 -1 0\n0 0 -1\n0 0\n",
        "line 7: expected 3 numbers",
        id="a short translation row",
    ),
    pytest.param(
        "1000 0 640\n0 1000 x\n0 0 1\n1 0 0\n0 -1 0\n0 0 -1\n0 0 1\n",
        "line 2: not a row of numbers",
        id="a word among the numbers",
    ),
    pytest.param(
        "1000 0 640\n0 1000 360\n0 0 1\n1 0 0\n0 1 0\n0 0 1\n0 0 1\n0 0 0 0 0 0\n",
        "at most 5 distortion values",
        id="six distortion values",
    ),
    pytest.param(
        "1000 0 640\n0 1000 360\n0 0 1\n2 0 0\n0 1 0\n0 0 1\n0 0 1\n",
        "R is not a rotation",
        id="a matrix that is not a rotation",
    ),
]


@pytest.mark.parametrize(("text", "message"), KRTD_ERRORS)
def test_a_malformed_krtd_names_the_problem(text, message):
    with pytest.raises((FormatError, CalibrationError), match=message):
        parse_krtd(text, "cam.krtd")


def test_camera_yaml_round_trip(tmp_path):
    camera = look_at_camera(
        np.array([0, 0, 8.0]), 0.7, 0.4, 1000, 1280, 720, distortion=np.array([-0.3, 0.1, 0, 0, 0])
    )
    path = tmp_path / "camera.yaml"
    write_camera_yaml(path, camera, "synthetic", notes="test")
    again, data = read_camera_yaml(path)
    assert data.obtained.method == "synthetic"
    assert np.allclose(again.K, camera.K) and np.allclose(again.R, camera.R) and again.width_px == 1280
    assert np.allclose(load_camera(path, quarter_turns=1).K, camera.rotated(1).K)


def test_a_camera_with_a_non_finite_entry_is_refused():
    with pytest.raises(CalibrationError, match="non-finite"):
        Camera(np.eye(3), np.eye(3), np.array([0, 0, np.nan]))
