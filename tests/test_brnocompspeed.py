"""BrnoCompSpeed: our rewrite of the official evaluation against its own figures, the dataset's
camera convention against ours, the assisted calibration, and damaged files."""

import itertools
import json

import numpy as np
import pytest

from traffic3d.core.brnocompspeed.assisted import lines_from_ground_truth
from traffic3d.core.brnocompspeed.files import (
    image_size,
    published_systems,
    read_calibration,
    read_ground_truth,
    read_system,
    video_dirs,
)
from traffic3d.core.brnocompspeed.road_plane import brno_from_camera, camera_from_brno, road_points_m
from traffic3d.core.brnocompspeed.scoring import score_video, statistics
from traffic3d.core.calibration.from_lines import calibrate
from traffic3d.core.errors import FormatError

SESSION0 = ["session0_left", "session0_center", "session0_right"]


@pytest.fixture(scope="module")
def brno(shared):
    return shared / "data" / "brnocompspeed"


@pytest.fixture(scope="module")
def anchors(brno):
    return json.loads((brno / "anchors.json").read_text())["systems"]


@pytest.mark.parametrize("video", SESSION0)
def test_the_official_figures_are_reproduced_for_both_published_systems(brno, anchors, video):
    systems = {name: read_system(path) for name, path in published_systems(brno / video).items()}
    for (name, system), mode in itertools.product(systems.items(), ["median", "full"]):
        score = score_video(
            read_ground_truth(brno / video),
            system.cars,
            lambda px, c=system.camera_calibration: road_points_m(c, px),
            image_size(brno / video),
            mode,
        )
        ours, official = statistics([score]), anchors[name][mode]["videos"][video]
        assert ours["abs_kmh"] == pytest.approx(official["abs"], rel=1e-9), name
        assert ours["rel_percent"] == pytest.approx(official["rel"], rel=1e-9), name
        assert (ours["n"], ours["false_positives"], ours["kept_tracks"]) == (
            official["n"],
            official["fp"],
            official["n_sys"],
        )
        assert ours["recall"] == pytest.approx(official["recall"]) and ours["precision"] == pytest.approx(
            official["precision"]
        )


def test_our_camera_gives_the_datasets_metres_for_every_published_calibration(brno):
    rng = np.random.default_rng(0)
    for video in video_dirs(brno):
        for path in sorted(video.glob("calibration_*.json")):
            calibration = read_calibration(path)
            camera = camera_from_brno(calibration, *image_size(video))
            pixels = np.column_stack([rng.uniform(0, 1920, 200), rng.uniform(600, 1080, 200)])
            ours, codes = camera.back_project(pixels)
            theirs = road_points_m(calibration, pixels)
            assert not codes.any()
            d_ours = np.linalg.norm(ours[1:] - ours[:-1], axis=1)
            d_theirs = np.linalg.norm(theirs[1:] - theirs[:-1], axis=1)
            assert d_ours == pytest.approx(d_theirs, rel=1e-9)
            back = brno_from_camera(camera)
            assert back.vp1 == pytest.approx(calibration.vp1, rel=1e-9)
            assert back.vp2 == pytest.approx(calibration.vp2, rel=1e-9)
            assert back.scale == pytest.approx(calibration.scale, rel=1e-9)


def test_a_camera_with_lens_distortion_is_written_in_the_datasets_form_with_its_points_undistorted(brno):
    """The dataset's calibration has no lens distortion: a camera that has one is written as its
    pinhole with the tracks' points undistorted, so that the file measures what the camera does."""
    from traffic3d.core.bench.speed_accuracy import _result
    from traffic3d.core.geometry.camera import Camera

    video = brno / "session0_left"
    system = read_system(published_systems(video)["dubska_optimal_calib"])
    pinhole = camera_from_brno(system.camera_calibration, *image_size(video))
    lens = Camera(pinhole.K, pinhole.R, pinhole.t, np.array([-0.2, 0, 0, 0, 0.0]), *image_size(video))
    cars = system.cars[:20]
    written = _result(lens, cars)
    assert written.camera_calibration.vp1 == pytest.approx(system.camera_calibration.vp1, rel=1e-9)
    for car, moved in zip(cars, written.cars, strict=True):
        seen = np.column_stack([car.posX, car.posY])
        ours, codes = lens.back_project(seen)
        theirs = road_points_m(written.camera_calibration, np.column_stack([moved.posX, moved.posY]))
        assert not codes.any()
        assert np.linalg.norm(np.diff(ours, axis=0), axis=1) == pytest.approx(
            np.linalg.norm(np.diff(theirs, axis=0), axis=1), rel=1e-6, abs=1e-6
        )
    assert _result(pinhole, cars).cars == cars  # without distortion the points stay as they are


def test_the_assisted_calibration_of_a_still_measures_speeds_within_a_kmh(brno):
    video = brno / "session0_left"
    gt, size = read_ground_truth(video), image_size(video)
    camera, report = calibrate(lines_from_ground_truth(gt, size))
    assert max(abs(d["residual_percent"]) for d in report["distances"]) < 5
    system = read_system(published_systems(video)["dubska_optimal_calib"])
    stats = statistics([score_video(gt, system.cars, lambda px: camera.back_project(px)[0], size)])
    assert stats["abs_kmh"][0] < 1.0 and stats["recall"] > 0.95


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.pop("fps"), r"gt_data.json: fps: Field required"),
        (lambda d: d.update(fps="fast"), r"gt_data.json: fps: Input should be a valid number"),
        (lambda d: d["cars"][0].update(intersections=[]), r"gt_data.json: cars\.0\.intersections"),
    ],
)
def test_a_damaged_ground_truth_is_one_line_naming_the_file(brno, tmp_path, change, message):
    data = json.loads((brno / "session0_left" / "gt_data.json").read_text())
    change(data)
    (tmp_path / "gt_data.json").write_text(json.dumps(data))
    with pytest.raises(FormatError, match=message):
        read_ground_truth(tmp_path)


def test_a_system_file_with_ragged_tracks_or_repeated_ids_is_refused(tmp_path):
    calibration = {"vp1": [0, -100], "vp2": [5000, -90], "pp": [960, 540], "scale": 0.02}
    ragged = {
        "camera_calibration": calibration,
        "cars": [{"id": 1, "frames": [1, 2], "posX": [1], "posY": [1, 2]}],
    }
    (tmp_path / "a.json").write_text(json.dumps(ragged))
    with pytest.raises(FormatError, match="car 1: frames, posX and posY differ"):
        read_system(tmp_path / "a.json")
    car = {"id": 1, "frames": [1], "posX": [1.0], "posY": [2.0]}
    (tmp_path / "b.json").write_text(json.dumps({"camera_calibration": calibration, "cars": [car, car]}))
    with pytest.raises(FormatError, match="car ids repeat"):
        read_system(tmp_path / "b.json")
    (tmp_path / "c.json.gz").write_bytes(b"not gzip at all")
    with pytest.raises(FormatError, match="damaged gzip data"):
        read_system(tmp_path / "c.json.gz")
