"""Calibration from vanishing points, vanishing points from segments, 3D boxes from contours."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from traffic3d.core.calibration.robust_vanishing import robust_vanishing_point
from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.box3d import Box3D, fit_box, fit_boxes
from traffic3d.core.geometry.calibration import KnownDistance, camera_from_vanishing_points
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.geometry.vanishing import vanishing_point

poses = st.tuples(
    st.floats(4, 30),
    st.floats(-np.pi, np.pi),
    st.floats(0.15, 1.0),
    st.floats(500, 3000),
    st.floats(-0.1, 0.1),
)


def _camera(pose):
    height, yaw, pitch, focal, roll = pose
    return look_at_camera(np.array([2.0, -3.0, height]), yaw, pitch, focal, 1280, 720, roll_rad=roll)


def _pixel(vp):
    return vp[:2] / vp[2]


def _orthogonal_vps(camera, yaw):
    along = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    across = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    return camera.vanishing_point(along), camera.vanishing_point(across)


@settings(max_examples=80, deadline=None)
@given(poses, st.floats(0.2, 1.3))
def test_exact_vanishing_points_give_the_camera_back(pose, road_yaw):
    truth = _camera(pose)
    u, v = _orthogonal_vps(truth, pose[1] + road_yaw)
    if min(abs(u[2]), abs(v[2])) < 1e-3:  # one of them at infinity: not this method's case
        return
    camera = camera_from_vanishing_points(_pixel(u), _pixel(v), 1280, 720, camera_height_m=pose[0])
    assert abs(camera.K[0, 0] - truth.K[0, 0]) / truth.K[0, 0] < 1e-6
    # same pixels, same ground distances (the world frame differs by a rigid motion only)
    pixels = np.array([[200.0, 700.0], [1100.0, 650.0], [640.0, 500.0]])
    a, ca = truth.back_project(pixels)
    b, cb = camera.back_project(pixels)
    good = (ca == 0) & (cb == 0)
    if good.sum() >= 2:
        da = np.linalg.norm(a[good][0] - a[good][1])
        db = np.linalg.norm(b[good][0] - b[good][1])
        assert abs(da - db) < 1e-6 * max(da, 1)


def test_a_known_distance_fixes_the_scale():
    truth = look_at_camera(np.array([0, 0, 9.0]), 0.3, 0.35, 1100, 1280, 720)
    u, v = _orthogonal_vps(truth, 0.9)
    a, _ = truth.project(np.array([[20.0, 10.0, 0], [26.0, 14.0, 0]]))
    known = KnownDistance(tuple(a[0]), tuple(a[1]), float(np.hypot(6, 4)))
    camera = camera_from_vanishing_points(_pixel(u), _pixel(v), 1280, 720, known_distance=known)
    assert camera.centre_m[2] == pytest.approx(9.0, rel=1e-9)


def test_vanishing_points_that_cannot_be_orthogonal_are_refused():
    with pytest.raises(CalibrationError, match="cannot be orthogonal"):
        camera_from_vanishing_points(
            np.array([2000.0, 300]), np.array([1500.0, 320]), 1280, 720, camera_height_m=5
        )


def test_exactly_one_scale_fact_is_needed():
    with pytest.raises(CalibrationError, match="exactly one scale fact"):
        camera_from_vanishing_points(np.array([2000.0, 300]), np.array([-800.0, 320]), 1280, 720)


def _segments_towards(vp_px, starts, length=80.0):
    segs = []
    for s in starts:
        d = (vp_px - s) / np.linalg.norm(vp_px - s)
        segs.append([*s, *(s + length * d)])
    return np.array(segs)


def test_segments_through_one_point_give_it_with_zero_residuals():
    vp = np.array([900.0, -250.0])
    starts = np.array([[100.0, 700], [400, 690], [700, 710], [1000, 680], [1200, 650]])
    found = vanishing_point(_segments_towards(vp, starts))
    assert np.allclose(found.pixel, vp, atol=1e-6)
    assert found.residuals_deg.max() < 1e-6


def test_parallel_segments_give_a_point_at_infinity():
    segs = np.array([[0, 0, 100, 50], [0, 100, 100, 150], [10, 300, 210, 400]], float)
    found = vanishing_point(segs)
    assert not found.finite
    with pytest.raises(CalibrationError, match="infinity"):
        _ = found.pixel


def test_one_pixel_noise_gives_a_ground_distance_error_we_can_state():
    """Calibrate from noisy segments and measure the error of a 50 m distance on the road."""
    rng = np.random.default_rng(7)
    truth = look_at_camera(np.array([0, 0, 10.0]), 0.2, 0.3, 1200, 1280, 720)
    u, v = _orthogonal_vps(truth, 0.2 + 0.6)
    errors = []
    for _ in range(50):
        sets = []
        for vp in (u, v):
            starts = rng.uniform([100, 450], [1180, 710], size=(6, 2))
            segs = _segments_towards(_pixel(vp), starts, length=150.0)
            sets.append(segs + rng.normal(0, 1.0, segs.shape))
        cam = camera_from_vanishing_points(
            vanishing_point(sets[0]).pixel, vanishing_point(sets[1]).pixel, 1280, 720, camera_height_m=10.0
        )
        ground = np.array([[15.0, 0.0, 0.0], [65.0, 0.0, 0.0]])
        rotated = ground.copy()
        pix, _ = truth.project(rotated)
        back, codes = cam.back_project(pix)
        assert not codes.any()
        errors.append(abs(np.linalg.norm(back[0] - back[1]) - 50.0))
    assert np.median(errors) < 5.0  # metres; the figure itself is printed by bench geometry


@settings(max_examples=150, deadline=None)
@given(
    st.floats(-np.pi, np.pi),
    st.floats(8, 45),
    st.floats(-12, 12),
    st.floats(3.5, 12),
    st.floats(1.6, 2.6),
    st.floats(1.3, 3.5),
)
def test_a_boxs_exact_silhouette_gives_its_footprint_back(heading, x, y, length, width, height):
    camera = look_at_camera(
        np.array([0, 0, 9.0]), 0.0, 0.35, 1000, 1280, 720, distortion=np.array([-0.25, 0.06, 0.0, 0.0, 0.0])
    )
    box = Box3D(np.array([x, y]), heading, length, width, height)
    pixels, in_front = camera.project(box.corners())
    assert in_front.all()
    fit = fit_box(camera, pixels, heading)
    assert fit is not None
    assert np.abs(fit.footprint() - box.footprint()).max() < 0.05
    assert fit.height_m == pytest.approx(height, abs=0.05)


@settings(max_examples=60, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(10, 40), st.floats(-10, 10), st.floats(-25, 25))
def test_boxes_fitted_along_many_headings_at_once_are_the_boxes_fitted_one_by_one(heading, x, y, off_deg):
    camera = look_at_camera(np.array([0, 0, 9.0]), 0.0, 0.35, 1000, 1280, 720)
    pixels, _ = camera.project(Box3D(np.array([x, y]), heading, 4.5, 1.8, 1.5).corners())
    headings = heading + np.radians([off_deg, 0.0, -off_deg / 2])
    boxes, residuals = fit_boxes(camera, pixels, headings)
    for h, box, residual in zip(headings, boxes, residuals, strict=True):
        one = fit_box(camera, pixels, h)
        assert (one is None) == (box is None) == np.isnan(residual)
        if one is not None:
            assert np.abs(one.footprint() - box.footprint()).max() < 1e-9
    assert residuals[1] < 1e-6  # along the true heading the six tangent planes meet one box


def test_motion_parallel_to_the_image_plane_needs_no_special_case():
    camera = look_at_camera(np.array([0, 0, 9.0]), 0.0, 0.35, 1000, 1280, 720)
    heading = np.pi / 2  # across the view: the motion's vanishing point is at infinity
    assert abs(camera.vanishing_point(np.array([0.0, 1.0, 0.0]))[2]) < 1e-12
    box = Box3D(np.array([20.0, 2.0]), heading, 4.5, 1.8, 1.5)
    pixels, _ = camera.project(box.corners())
    fit = fit_box(camera, pixels, heading)
    assert np.abs(fit.footprint() - box.footprint()).max() < 1e-6


def test_lines_through_one_spot_are_not_taken_for_a_vanishing_point():
    """Vehicles of many directions driving over one spot (a junction, a gate) meet there as
    well as a road's parallel lanes meet at its vanishing point, but each passes through the
    spot; a segment never holds its own vanishing point, so the lanes win though fewer."""
    rng = np.random.default_rng(4)
    vanishing = np.array([900.0, -400.0])
    lanes = []
    for x in np.linspace(100, 1700, 8):
        start = np.array([x, 1000.0])
        end = start + rng.uniform(0.3, 0.6) * (vanishing - start)
        lanes.append([*start, *end])
    spot = np.array([600.0, 500.0])
    through = []
    for angle in np.linspace(0, np.pi, 14, endpoint=False):
        d = np.array([np.cos(angle), np.sin(angle)])
        through.append([*(spot - rng.uniform(100, 200) * d), *(spot + rng.uniform(300, 400) * d)])
    found = robust_vanishing_point(np.array(lanes + through), 1.0, min_inliers=5)
    assert found.count == len(lanes) and found.inliers[: len(lanes)].all()
    assert np.linalg.norm(found.point.pixel - vanishing) < 1.0
