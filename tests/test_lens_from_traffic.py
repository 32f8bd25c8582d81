"""Radial lens distortion from the bend of the traffic's trajectories (`lens_from_traffic.py`):
found where a lens bends straight driving, and not invented where nothing does or where what
bends the trajectories is not a lens."""

import numpy as np
import pytest

from traffic3d.core.calibration.against_truth import compare
from traffic3d.core.calibration.from_traffic import calibrate_from_traffic
from traffic3d.core.calibration.lens_from_traffic import lens_from_trajectories
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.synth.lane_traffic import lane_traffic
from traffic3d.core.synth.world import world_camera

BASE = world_camera()
W, H = BASE.image_size("lens tests")
CENTRE = np.array([(W - 1) / 2, (H - 1) / 2])


def _with_lens(k1: float) -> Camera:
    return Camera(BASE.K, BASE.R, BASE.t, np.array([k1, 0, 0, 0, 0.0]), W, H)


def _traffic(camera: Camera, seed: int):
    return lane_traffic(
        camera, np.random.default_rng(seed), noise_px=0.5, along_per_lane=20, across_per_lane=20
    )


@pytest.mark.parametrize("k1", [-0.25, -0.1, 0.1])
def test_a_lens_that_bends_straight_driving_is_fitted_and_the_camera_recovered(k1):
    """The synthetic junction seen through a barrel (or pincushion) lens: without the fit the
    vanishing points are bent off (a 0.25 barrel: the focal length 10-22 % off, up to 11 m at 50 m);
    with it, the camera is as good as through an ideal lens (2.7 % at this noise)."""
    truth = _with_lens(k1)
    traffic = _traffic(truth, 0)
    camera, report = calibrate_from_traffic(traffic, W, H)
    assert report["lens"]["fitted"].startswith("yes"), report["lens"]
    assert camera.distortion[0] == pytest.approx(k1, abs=0.015)
    assert report["lens"]["k1"] == pytest.approx(camera.distortion[0], abs=1e-5)
    fitted = compare(truth, camera)
    assert fitted["focal_rel_error"] < 0.035 and fitted["tilt_error_deg"] < 0.5
    assert max(fitted["ground_distance_error_m"].values()) < 2.0
    ignored, _ = calibrate_from_traffic(traffic, W, H, fit_lens=False)
    assert not ignored.has_distortion
    if abs(k1) >= 0.25:
        assert compare(truth, ignored)["focal_rel_error"] > 0.08


def test_an_ideal_lens_is_left_ideal_and_the_calibration_unchanged():
    traffic = _traffic(BASE, 1)
    camera, report = calibrate_from_traffic(traffic, W, H)
    assert report["lens"]["fitted"].startswith("no: k1"), report["lens"]
    assert not camera.has_distortion
    plain, _ = calibrate_from_traffic(traffic, W, H, fit_lens=False)
    np.testing.assert_array_equal(camera.K, plain.K)
    np.testing.assert_array_equal(camera.R, plain.R)
    np.testing.assert_array_equal(camera.t, plain.t)


def test_turning_vehicles_do_not_pass_for_a_lens():
    """Straight lane traffic through an ideal lens, and as many vehicles again turning through
    the junction on circular arcs (bent far more than any lens bends): the turns count only
    up to their cap, and the straight ones say there is no lens."""
    rng = np.random.default_rng(2)
    paths = [t.points_px for t in _traffic(BASE, 2)]
    for _ in range(len(paths)):
        centre = rng.uniform([200, 100], [1080, 620])
        radius, start = rng.uniform(250, 500), rng.uniform(0, 2 * np.pi)
        angles = start + np.linspace(0, rng.uniform(0.6, 1.2), 40)
        arc = centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
        paths.append(arc + rng.normal(0, 0.5, arc.shape))
    lens, report = lens_from_trajectories(paths, W, H, CENTRE)
    assert lens is None, report


def test_tracks_bent_by_their_tracker_not_their_lens_are_refused(shared):
    """BrnoCompSpeed's published tracks: their road-contact point slides over each vehicle as it
    nears, which bends every trajectory by 5-15 px. A fit can lower that a little, but no lens
    makes them straight, so none is taken; the reason says why."""
    from traffic3d.core.bench.speed_accuracy import _trajectories
    from traffic3d.core.brnocompspeed.files import (
        image_size,
        published_systems,
        read_ground_truth,
        read_system,
    )

    video = shared / "data" / "brnocompspeed" / "session0_left"
    system = read_system(published_systems(video)["dubska_optimal_calib"])
    w, h = image_size(video)
    trajectories = _trajectories(system.cars, read_ground_truth(video).fps, 5.0)
    lens, report = lens_from_trajectories([t.points_px for t in trajectories], w, h, np.array([959.5, 539.5]))
    assert lens is None
    assert "what bends them is not the lens" in report["fitted"], report
    assert report["bend_rms_px"]["undistorted"] > 3 * report["bend_rms_px"]["jitter"]


def test_too_few_long_trajectories_show_no_lens():
    short = [np.column_stack([np.linspace(600, 640, 20), np.linspace(300, 310, 20)]) for _ in range(50)]
    lens, report = lens_from_trajectories(short, W, H, CENTRE)
    assert lens is None and report["fitted"].startswith("no: 0 trajectories reach across 15%")
