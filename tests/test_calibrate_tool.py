"""`traffic3d calibrate` on the hand-labelled CDnet highway lines and on synthetic ones."""

import numpy as np
import pytest
import yaml

from traffic3d.core.calibration.from_lines import calibrate
from traffic3d.core.calibration.lines_file import read_lines
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import read_camera_yaml
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.tools.calibrate import run_calibrate

from .conftest import REPO

LINES = REPO / "configs" / "cameras" / "cdnet-highway-lines.yaml"


def test_the_highway_calibration_meets_its_own_checks(tmp_path, shared):
    report = run_calibrate(
        LINES,
        tmp_path / "camera.yaml",
        shared / "data" / "videos" / "cdnet2014_highway.avi",
        540,
        tmp_path / "grid.png",
    )
    checks = {c["name"]: c for c in report["checks"]}
    cycle = checks["one dash cycle (12.19 m)"]
    assert cycle["measured_m"] == pytest.approx(12.19, rel=0.1)
    assert max(abs(a) for a in report["road_angle_deg"]["along"]) < 1.0
    assert 3 < report["camera_height_m"] < 20
    camera, data = read_camera_yaml(tmp_path / "camera.yaml")
    assert data.obtained.method == "vanishing_points" and camera.width_px == 320
    assert (tmp_path / "grid.png").stat().st_size > 10_000


@pytest.mark.parametrize("name", ["cdnet-highway", "motorway-cctv"])
def test_the_committed_camera_is_what_the_lines_give(name):
    committed, _ = read_camera_yaml(REPO / "configs" / "cameras" / f"{name}.yaml")
    camera, _ = calibrate(read_lines(REPO / "configs" / "cameras" / f"{name}-lines.yaml"))
    assert (
        np.allclose(committed.K, camera.K)
        and np.allclose(committed.R, camera.R)
        and np.allclose(committed.t, camera.t)
    )


def _segments(camera, starts, direction, length=10.0):
    out = []
    for p0 in starts:
        pix, _ = camera.project(np.array([p0, p0 + length * direction]))
        out.append([float(v) for v in (*pix[0], *pix[1])])
    return out


def test_synthetic_lines_give_the_camera_back(tmp_path):
    truth = look_at_camera(np.array([0, 0, 9.0]), 0.3, 0.35, 1000, 1280, 720)
    along = np.array([np.cos(0.9), np.sin(0.9), 0.0])
    across = np.array([-along[1], along[0], 0.0])
    starts = [a * along + s * across for a, s in [(20, -4), (25, 0), (30, 4), (40, -2)]]
    a, b = truth.project(np.array([20 * along, 45 * along]))[0]
    data = {
        "image": {"width_px": 1280, "height_px": 720},
        "along": _segments(truth, starts, along),
        "across": _segments(truth, starts, across, 6.0),
        "scale": {"distance_m": 25.0, "points_px": [a.tolist(), b.tolist()]},
    }
    path = tmp_path / "lines.yaml"
    path.write_text(yaml.safe_dump(data))
    camera, report = calibrate(read_lines(path))
    assert report["focal_px"] == pytest.approx(1000, rel=1e-6)
    assert camera.centre_m[2] == pytest.approx(9.0, rel=1e-6)


def test_a_lines_file_without_a_scale_is_refused(tmp_path):
    path = tmp_path / "lines.yaml"
    path.write_text(
        "image: {width_px: 10, height_px: 10}\nalong: [[0,0,1,1],[0,1,1,2]]\nacross: [[0,0,1,0],[0,1,1,1]]\nscale: {note: x}\n"
    )
    with pytest.raises(ConfigError, match=r"lines file .*scale"):
        read_lines(path)


def test_the_motorway_calibration_meets_its_checks():
    _, report = calibrate(read_lines(REPO / "configs" / "cameras" / "motorway-cctv-lines.yaml"))
    for check in report["checks"]:
        assert check["measured_m"] == pytest.approx(check["expected_m"], rel=0.1), check["name"]


def test_the_show_grid_covers_the_near_road_when_the_horizon_is_in_view(tmp_path):
    """A camera that sees far up the road: the grid starts at the nearest road in view (not the
    far field) and the horizon line is drawn."""
    import cv2

    from traffic3d.core.calibration.overlay import draw_overlay

    camera = look_at_camera(np.array([0, 0, 9.0]), 0.0, 0.12, 1000, 640, 360)  # horizon near the top
    a, b, c = camera.horizon()
    assert 0 < -(a * 320 + c) / b < 180
    lines = read_lines(LINES)
    blank = np.zeros((360, 640, 3), np.uint8)
    drawn = draw_overlay(camera, blank, lines, None, range_m=40.0)
    scale = drawn.shape[1] // 640
    grid = (drawn[..., 2] > 100) & (drawn[..., 1] > 100) & (drawn[..., 0] < 50)  # the yellow lines
    bottom, top = grid[drawn.shape[0] * 3 // 4 :], grid[: drawn.shape[0] // 4]
    assert bottom.mean() > 0.01, "the near road has its grid"
    horizon_row = round(-(a * 320 + c) / b * scale)
    assert (drawn[horizon_row - 1 : horizon_row + 2, :, 0] > 150).any(), "the horizon is drawn"
    assert bottom.mean() > top.mean()
    cv2.imwrite(str(tmp_path / "grid.png"), drawn)
