"""A camera from the people walking in its view: exact on exact people, within its stated
uncertainty on people of adults' spread of statures, refused on too few, and on MEVA's G505
through its KRTD lens."""

import numpy as np
import pytest

from traffic3d.core.bench.meva_calibration import camera_people
from traffic3d.core.bench.meva_clips import discover
from traffic3d.core.calibration.against_truth import compare
from traffic3d.core.calibration.from_people import calibrate_from_people
from traffic3d.core.errors import CalibrationError
from traffic3d.core.formats.krtd import read_krtd
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.synth.people import walking_people

from .test_benches import WITH_PEOPLE, _slice

WIDTH, HEIGHT = 1920, 1080


def _camera(distortion=None):
    return look_at_camera(np.array([0.0, 0.0, 6.0]), 0.3, 0.4, 1400, WIDTH, HEIGHT, distortion, 0.04)


@pytest.mark.parametrize("principal_point", [None, (1000.0, 500.0)], ids=["centred", "given off centre"])
def test_people_all_of_one_stature_give_the_camera_exactly(principal_point):
    truth = _camera()
    if principal_point:
        K = truth.K.copy()
        K[:2, 2] = principal_point
        truth = type(truth)(K, truth.R, truth.t, truth.distortion, WIDTH, HEIGHT)
    people, _ = walking_people(truth, np.random.default_rng(0), stature_sd_m=0.0)
    camera, report = calibrate_from_people(people, WIDTH, HEIGHT, principal_point_px=principal_point)
    found = compare(truth, camera)
    assert found["focal_rel_error"] < 1e-3 and found["height_rel_error"] < 1e-3
    assert found["tilt_error_deg"] < 0.02 and found["roll_error_deg"] < 0.02
    assert report["people"] == 40 and report["focal_rel_spread"] < 0.01


@pytest.mark.parametrize("seed", range(3))
def test_people_of_adults_statures_give_it_within_the_uncertainty_it_states(seed):
    """Each person's stature is one draw of N(1.70, 0.07) m kept through all their boxes: the
    evidence is as many errors as people, and the stated spread says so."""
    truth = _camera()
    people, _ = walking_people(truth, np.random.default_rng(seed), people=150, walk_m=20.0, noise_px=0.5)
    camera, report = calibrate_from_people(people, WIDTH, HEIGHT)
    found = compare(truth, camera)
    assert found["focal_rel_error"] < 2.5 * report["focal_rel_spread"]
    assert found["height_rel_error"] < 0.1 and found["tilt_error_deg"] < 3.0


def test_a_wide_lens_given_is_seen_through():
    truth = _camera(np.array([-0.3, 0.1, 0.0, 0.0, 0.0]))
    people, _ = walking_people(truth, np.random.default_rng(0), stature_sd_m=0.0)
    found = compare(truth, calibrate_from_people(people, WIDTH, HEIGHT, truth.distortion)[0])
    # a box bounds the person in the distorted image, where the axis bends (stature.py): 2 %
    assert found["focal_rel_error"] < 0.02 and found["tilt_error_deg"] < 0.5


@pytest.mark.parametrize(
    ("people", "boxes_each", "match"),
    [(5, 60, "5 people"), (40, 2, r"40 people in \d+ standing boxes")],
    ids=["too few people", "too few boxes"],
)
def test_too_little_evidence_is_refused(people, boxes_each, match):
    found, _ = walking_people(_camera(), np.random.default_rng(0), people=people, boxes_each=boxes_each)
    with pytest.raises(CalibrationError, match=match):
        calibrate_from_people(found, WIDTH, HEIGHT)


def test_people_standing_in_a_small_patch_place_the_focal_length_too_loosely():
    found, _ = walking_people(
        _camera(), np.random.default_rng(0), people=30, range_m=(14.0, 16.0), walk_m=1.0
    )
    with pytest.raises(CalibrationError, match=r"too loosely|bound"):
        calibrate_from_people(found, WIDTH, HEIGHT)


def test_meva_g505_from_its_people_through_its_lens(tmp_path, shared):
    """Its 28 people: the KRTD model's focal length within 2 % and its tilt within 1.5 degrees;
    its height within 10 % of the one above the plane that makes the people 1.70 m (3.26 m,
    README), not KRTD's 5.94 m above z = 0."""
    (tmp_path / "meva").mkdir()
    clips = discover(_slice(tmp_path / "meva", shared, WITH_PEOPLE))
    truth = read_krtd(clips[0].folder / "camera.krtd", clips[0].width_px, clips[0].height_px)
    camera, report = calibrate_from_people(
        camera_people(clips), clips[0].width_px, clips[0].height_px, truth.distortion
    )
    found = compare(truth, camera)
    assert found["focal_rel_error"] < 0.02 and found["tilt_error_deg"] < 1.5 and found["roll_error_deg"] < 1.0
    assert camera.centre_m[2] == pytest.approx(3.26, rel=0.1)
    assert report["focal_rel_spread"] < 0.05


def test_a_camera_that_looks_level_is_refused_as_such():
    """Level, a person's height over their feet's depth below the horizon is H / h at any focal
    length: the people give the camera's height, and the refusal says so."""
    level = look_at_camera(np.array([0.0, 0.0, 4.0]), 0.3, 0.0, 1400, WIDTH, HEIGHT)
    people, _ = walking_people(level, np.random.default_rng(0), range_m=(8.0, 40.0), stature_sd_m=0.0)
    with pytest.raises(CalibrationError, match="looks level"):
        calibrate_from_people(people, WIDTH, HEIGHT)
