"""`traffic3d calibrate` on the hand-labelled CDnet highway lines and on synthetic ones."""

import json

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
MOTORWAY = REPO / "configs" / "cameras" / "motorway-cctv-lines.yaml"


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

    from traffic3d.core.calibration.overlay import draw_overlay, lines_marks

    camera = look_at_camera(np.array([0, 0, 9.0]), 0.0, 0.12, 1000, 640, 360)  # horizon near the top
    a, b, c = camera.horizon()
    assert 0 < -(a * 320 + c) / b < 180
    lines = read_lines(LINES)
    blank = np.zeros((360, 640, 3), np.uint8)
    drawn = draw_overlay(camera, blank, *lines_marks(lines), None, range_m=40.0)
    scale = drawn.shape[1] // 640
    grid = (drawn[..., 2] > 100) & (drawn[..., 1] > 100) & (drawn[..., 0] < 50)  # the yellow lines
    bottom, top = grid[drawn.shape[0] * 3 // 4 :], grid[: drawn.shape[0] // 4]
    assert bottom.mean() > 0.01, "the near road has its grid"
    horizon_row = round(-(a * 320 + c) / b * scale)
    assert (drawn[horizon_row - 1 : horizon_row + 2, :, 0] > 150).any(), "the horizon is drawn"
    assert bottom.mean() > top.mean()
    cv2.imwrite(str(tmp_path / "grid.png"), drawn)


# -- known distances, level, vertical segments: synthetic cameras with exact answers --------


def _pose(camera):
    """Tilt below the horizon, roll of the horizon in the image (degrees), height (m), focal."""
    forward = camera.R[2]
    tilt = np.degrees(np.arcsin(-forward[2]))
    a, b, _ = camera.horizon()
    roll = np.degrees(np.arctan2(-a, b))
    return tilt, roll, camera.centre_m[2], camera.K[0, 0]


def _road_lines(truth, lanes=(-3.5, 0.0, 3.5)):
    along_axis = np.array([1.0, 0.0, 0.0])
    across_axis = np.array([-along_axis[1], along_axis[0], 0.0])
    starts = [20 * along_axis + s * across_axis for s in lanes]
    along = _segments(truth, starts, along_axis, 30.0)

    def points(a, b):
        pix, _ = truth.project(np.array([a, b]))
        return [pix[0].tolist(), pix[1].tolist()]

    distances = [
        {"name": "12 m along", "distance_m": 12.0, "points_px": points(22 * along_axis, 34 * along_axis)},
        {
            "name": "20 m along",
            "distance_m": 20.0,
            "points_px": points(25 * along_axis + 3.5 * across_axis, 45 * along_axis + 3.5 * across_axis),
        },
        {
            "name": "lane width near",
            "distance_m": 3.5,
            "points_px": points(22 * along_axis, 22 * along_axis + 3.5 * across_axis),
        },
        {
            "name": "two lanes far",
            "distance_m": 7.0,
            "points_px": points(40 * along_axis - 3.5 * across_axis, 40 * along_axis + 3.5 * across_axis),
        },
    ]
    return along, distances


@pytest.mark.parametrize("roll_deg, level", [(2.0, False), (0.0, True)])
def test_known_distances_fix_focal_horizon_and_height(tmp_path, roll_deg, level):
    truth = look_at_camera(np.array([0, -6, 9.0]), 0.25, 0.3, 1500, 1920, 1080, roll_rad=np.radians(roll_deg))
    along, distances = _road_lines(truth)
    data = {
        "image": {"width_px": 1920, "height_px": 1080},
        "along": along,
        "level": level,
        "distances": distances,
        "focal_from": "distances",
    }
    path = tmp_path / "lines.yaml"
    path.write_text(yaml.safe_dump(data))
    camera, report = calibrate(read_lines(path))
    got, want = _pose(camera), _pose(truth)
    assert got[0] == pytest.approx(want[0], abs=0.01) and got[1] == pytest.approx(want[1], abs=0.01)
    assert got[2] == pytest.approx(want[2], rel=1e-3) and got[3] == pytest.approx(want[3], rel=1e-3)
    assert all(abs(d["residual_percent"]) < 0.05 for d in report["distances"])
    assert report["focal_from"] == "4 known distances (least squares)"


def test_vertical_segments_give_the_principal_point():
    from traffic3d.core.geometry.camera import Camera

    posed = look_at_camera(np.array([0, -6, 9.0]), 0.6, 0.35, 1200, 1280, 720, roll_rad=0.03)
    K = posed.K.copy()
    K[0, 2], K[1, 2] = 700.0, 330.0  # a cropped view: the principal point is off the centre
    truth = Camera(K, posed.R, posed.t, np.zeros(5), 1280, 720)
    along = _segments(truth, [np.array([20.0, s, 0]) for s in (-3, 0, 3)], np.array([1.0, 0, 0]), 20.0)
    across = _segments(truth, [np.array([a, -4.0, 0]) for a in (18, 25, 32)], np.array([0, 1.0, 0]), 8.0)
    vertical = _segments(
        truth, [np.array([a, s, 0]) for a, s in ((20, -6), (30, 6), (25, 9))], np.array([0, 0, 1.0]), 5.0
    )
    a, b = truth.project(np.array([[20.0, 0, 0], [40.0, 0, 0]]))[0]
    lines = read_lines_from(
        {
            "image": {"width_px": 1280, "height_px": 720},
            "along": along,
            "across": across,
            "vertical": vertical,
            "scale": {"distance_m": 20.0, "points_px": [a.tolist(), b.tolist()]},
        }
    )
    camera, report = calibrate(lines)
    assert report["principal_point_from"] == "the three vanishing points"
    assert report["principal_point_px"] == pytest.approx([700.0, 330.0], abs=1e-4)
    assert camera.K[0, 0] == pytest.approx(1200, rel=1e-6) and camera.centre_m[2] == pytest.approx(
        9.0, rel=1e-6
    )


def read_lines_from(data: dict):
    from traffic3d.core.calibration.lines_file import LinesFile

    return LinesFile.model_validate(data)


@pytest.mark.parametrize(
    "extra, message",
    [
        ({"level": True}, "level: true needs the focal length from distances"),
        ({"scale": None}, "give the scale as one fact"),
        ({"focal_from": "distances"}, "focal_from: distances needs at least 2 distances"),
        ({"across": [[0, 0, 1, 0]]}, "across needs at least 2 segments"),
    ],
)
def test_inconsistent_lines_files_are_one_line_errors(tmp_path, extra, message):
    data = {
        "image": {"width_px": 10, "height_px": 10},
        "along": [[0, 0, 1, 1], [0, 1, 1, 2]],
        "across": [[0, 0, 1, 0], [0, 1, 1, 1]],
        "scale": {"camera_height_m": 5.0},
        **extra,
    }
    path = tmp_path / "lines.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=message):
        read_lines(path)


# -- the four-point mode ----------------------------------------------------------------------


def _points_file(tmp_path, truth, road, write="homography"):
    pixels = truth.project(np.column_stack([road, np.zeros(len(road))]))[0]
    data = {
        "image": {"width_px": truth.width_px, "height_px": truth.height_px},
        "road_points": [
            {"image_px": p.tolist(), "road_m": r.tolist()} for p, r in zip(pixels, road, strict=True)
        ],
        "write": write,
    }
    return write_yaml_file(tmp_path / "points.yaml", data)


def write_yaml_file(path, data):
    path.write_text(yaml.safe_dump(data))
    return path


RECTANGLE = np.array([[10.0, -2.0], [25.0, -2.0], [25.0, 5.0], [10.0, 5.0]])  # 15 m x 7 m


def test_four_points_of_a_rectangle_give_the_homography(tmp_path):
    from traffic3d.core.formats.homography_yaml import load_homography

    truth = look_at_camera(np.array([0, 0, 8.0]), 0.2, 0.35, 1100, 1280, 720)
    path = _points_file(tmp_path, truth, RECTANGLE)
    report = run_calibrate(path, tmp_path / "h.yaml", None, 0, None)
    assert all(p["residual_m"] < 1e-6 for p in report["points"])
    homography, _ = load_homography(tmp_path / "h.yaml")
    inside = truth.project(np.array([[18.0, 1.0, 0.0], [12.0, 4.0, 0.0]]))[0]
    road, ok = homography.to_road(inside)
    assert ok.all() and road == pytest.approx(np.array([[18.0, 1.0], [12.0, 4.0]]), abs=1e-5)


def test_four_points_give_a_camera_when_asked(tmp_path):
    truth = look_at_camera(np.array([-3.0, -4.0, 9.0]), 0.3, 0.4, 1300, 1920, 1080, roll_rad=0.02)
    path = _points_file(tmp_path, truth, RECTANGLE, write="camera")
    report = run_calibrate(path, tmp_path / "cam.yaml", None, 0, None)
    camera, data = read_camera_yaml(tmp_path / "cam.yaml")
    assert data.obtained.method == "four_points"
    assert camera.K[0, 0] == pytest.approx(1300, rel=1e-5) and camera.centre_m == pytest.approx(
        truth.centre_m, abs=1e-4
    )
    assert max(report["camera_residuals_m"]) < 1e-4


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda road: [[5.0 * k, 0.0] for k in range(len(road))], "the road points lie on one line"),
        (lambda road: [r[::-1] for r in road], "the road coordinates are mirrored"),
    ],
)
def test_points_that_fix_no_camera_are_refused(tmp_path, change, message):
    from traffic3d.core.errors import CalibrationError

    truth = look_at_camera(np.array([0, 0, 8.0]), 0.2, 0.35, 1100, 1280, 720)
    path = _points_file(tmp_path, truth, RECTANGLE, write="camera")
    data = yaml.safe_load(path.read_text())
    for point, road in zip(
        data["road_points"], change([p["road_m"] for p in data["road_points"]]), strict=True
    ):
        point["road_m"] = list(road)
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(CalibrationError, match=message):
        run_calibrate(path, tmp_path / "out.yaml", None, 0, None)


def test_straight_lines_give_the_lens_distortion_and_the_camera_under_it():
    """A barrel lens (k1 = -0.2): lane lines and kerbs bend in the image; straightening them
    recovers k1, and the camera solved on the undistorted lines is the true one."""
    truth = look_at_camera(
        np.array([0, -5, 8.0]), 0.3, 0.4, 900, 1280, 720, distortion=np.array([-0.2, 0, 0, 0, 0])
    )
    along_axis, across_axis = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])

    def polyline(start, axis, length, n=12):
        pts = np.array([start + t * axis for t in np.linspace(0, length, n)])
        return truth.project(pts)[0].tolist()

    straight = [polyline(np.array([12.0, y, 0]), along_axis, 30) for y in (-6, -2, 2, 6)]
    straight += [polyline(np.array([x, -8.0, 0]), across_axis, 16) for x in (12, 18)]
    along = [[*p[0], *p[-1]] for p in straight[:4]]
    across = [[*p[0], *p[-1]] for p in straight[4:]] + [
        [*q[0], *q[-1]] for q in [polyline(np.array([24.0, -8.0, 0]), across_axis, 16)]
    ]
    a, b = truth.project(np.array([[12.0, -2, 0], [42.0, -2, 0]]))[0]
    lines = read_lines_from(
        {
            "image": {"width_px": 1280, "height_px": 720},
            "along": along,
            "across": across,
            "straight": straight,
            "scale": {"distance_m": 30.0, "points_px": [a.tolist(), b.tolist()]},
        }
    )
    camera, report = calibrate(lines)
    assert report["distortion"]["k1"] == pytest.approx(-0.2, rel=0.02)
    assert report["distortion"]["straight_lines_rms_px"]["undistorted"] < 0.05
    assert report["distortion"]["straight_lines_rms_px"]["as_seen"] > 1.0
    assert camera.K[0, 0] == pytest.approx(900, rel=0.01) and camera.centre_m[2] == pytest.approx(
        8.0, rel=0.01
    )
    ground, codes = camera.back_project(truth.project(np.array([[20.0, 4.0, 0.0]]))[0])
    assert not codes.any() and np.linalg.norm(ground[0, :2] - [20.0, 9.0]) < 0.2  # from the foot


@pytest.mark.parametrize("write", ["homography", "camera"])
def test_four_points_show_their_road_grid_and_their_residuals(tmp_path, write):
    """`--show` in the four-point mode draws the grid of the points' road frame over the frame:
    the road line y = 0 (the rectangle's near side at y = -2 m, 2 m beyond it) runs where the
    true camera sees it, and every point is ringed."""
    import cv2

    truth = look_at_camera(np.array([0, 0, 8.0]), 0.2, 0.35, 1100, 1280, 720)
    path = _points_file(tmp_path, truth, RECTANGLE, write=write)
    frame = tmp_path / "frame.png"
    cv2.imwrite(str(frame), np.zeros((720, 1280, 3), np.uint8))
    run_calibrate(path, tmp_path / "out.yaml", frame, 0, tmp_path / "show.png")
    drawn = cv2.imread(str(tmp_path / "show.png"))
    scale = drawn.shape[1] // 1280
    grid = (drawn[..., 2] > 100) & (drawn[..., 1] > 100) & (drawn[..., 0] < 50)  # the yellow lines
    assert grid.mean() > 0.01
    u, v = truth.project(np.array([[17.5, 0.0, 0.0]]))[0][0]  # on the major line y = 0
    near = grid[round(v * scale) - 3 : round(v * scale) + 4, round(u * scale) - 3 : round(u * scale) + 4]
    assert near.any(), "the grid's y = 0 line lies where the true camera sees it"
    rings = (drawn[..., 1] > 200) & (drawn[..., 2] < 50) & (drawn[..., 0] < 50)  # the green points
    assert rings.sum() > 4 * 20


def test_four_points_show_needs_a_frame(tmp_path):
    truth = look_at_camera(np.array([0, 0, 8.0]), 0.2, 0.35, 1100, 1280, 720)
    path = _points_file(tmp_path, truth, RECTANGLE)
    with pytest.raises(ConfigError, match="--show needs --frame"):
        run_calibrate(path, tmp_path / "out.yaml", None, 0, tmp_path / "show.png")


@pytest.mark.parametrize(
    "flag",
    [["--level"], ["--known", "1,2,3,4=5"], ["--minutes", "2"], ["--lane-width-m", "3.75"], ["--no-lens"]],
)
def test_an_option_of_auto_given_with_a_lines_file_is_a_one_line_error(tmp_path, flag):
    """Not silently ignored: a lines file holds its own level, distances and scale."""
    from .test_cli import cli

    code, _, err = cli("calibrate", LINES, "-o", tmp_path / "cam.yaml", *flag)
    assert code == 2 and f"{flag[0]} applies to --auto only" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "cam.yaml").exists()


def _road_with_a_car(folder):
    """A grey road with a bright car crossing it, 40 frames at 10 fps (MJPG)."""
    import cv2
    import numpy as np

    video = folder / "road.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120))
    road = np.full((120, 160, 3), 90, np.uint8)
    for k in range(40):
        frame = road.copy()
        cv2.rectangle(frame, (4 * k - 20, 50), (4 * k, 70), (250, 250, 250), -1)
        writer.write(frame)
    writer.release()
    return video


def test_the_median_of_a_video_s_frames_takes_the_moving_vehicles_out(tmp_path):
    """Any one frame holds the car, the median of nine frames spread over the clip is the road
    alone."""
    import numpy as np

    from traffic3d.core.sources.still import frame_name, read_frame

    video = _road_with_a_car(tmp_path)
    one = read_frame(video, 20).astype(int)
    median = read_frame(video, 0, median=9).astype(int)
    assert np.abs(one - 90).max() > 100, "a single frame holds the car"
    assert np.abs(median - 90).max() <= 8, "the median is the road (MJPG's error aside)"
    assert frame_name(video, 0, 9) == f"{video} (median of 9 frames)"


@pytest.mark.parametrize(
    ("arguments", "reason"),
    [
        (["--frame-median", "9"], "needs --frame VIDEO and N >= 2"),
        (["--frame", "V.avi", "--frame-median", "1"], "needs --frame VIDEO and N >= 2"),
        (
            ["--frame", "V.avi", "--frame-median", "9", "--frame-index", "3"],
            "--frame-index or --frame-median",
        ),
    ],
    ids=["no video", "a median of one", "both a frame and a median"],
)
def test_a_median_frame_without_a_video_or_beside_a_frame_index_is_a_one_line_error(
    tmp_path, arguments, reason
):
    from .test_cli import cli

    code, _, err = cli("calibrate", LINES, "-o", tmp_path / "cam.yaml", *arguments)
    assert code == 2 and reason in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "cam.yaml").exists()


def test_a_stream_url_gives_its_frame_and_the_median_of_one_frame_a_second(tmp_path):
    """The clip served over HTTP, read as a camera's stream is: its first frame, and the median
    of one frame a second (it cannot be sought), which takes the car out; a stream cannot be
    sought to a frame index, and one that is not there is a one-line error."""
    import numpy as np

    from traffic3d.core.errors import ConfigError, SourceError
    from traffic3d.core.sources.still import read_frame

    from .conftest import serve_folder

    video = _road_with_a_car(tmp_path)
    with serve_folder(tmp_path) as (base, _):
        url = f"{base}/road.avi"
        first = read_frame(url).astype(int)
        assert np.abs(first - read_frame(video, 0).astype(int)).max() <= 2
        assert np.abs(read_frame(url, median=4).astype(int) - 90).max() <= 8
        with pytest.raises(ConfigError, match="is a stream, which cannot be sought"):
            read_frame(url, 5)
        with pytest.raises(SourceError, match=r"cannot be opened|gives no frame"):
            read_frame(f"{base}/missing.avi")


def test_show_draws_over_a_frame_of_a_stream_url(shared, tmp_path):
    """`--frame http://...`: the URL kept whole (not folded as a path), its frame drawn over."""
    from .conftest import serve_folder
    from .test_cli import cli

    with serve_folder(shared / "data" / "videos") as (base, _):
        url = f"{base}/motorway_cctv_320x240.avi"
        code, _, err = cli(
            "calibrate", MOTORWAY, "-o", tmp_path / "cam.yaml", "--frame", url, "--show", tmp_path / "s.png"
        )
    assert code == 0, err
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_auto_tracks_a_stream_url_as_it_tracks_a_file(shared, tmp_path):
    """The motorway clip served over HTTP, read as a live camera's stream: tracked for --minutes
    (here the whole clip), with a level horizon and two distances it gives the same camera as
    the file does; a stream with no traffic (a live test camera of grey frames) is refused with
    the reason, in one line, after the minutes asked for."""
    from .conftest import serve_folder, serve_mjpeg
    from .test_cli import cli

    known = ["--level", "--known", "138.59,220,169.77,182=18", "--known", "155,200,242.73,200=3.65"]
    video = shared / "data" / "videos" / "motorway_cctv_320x240.avi"
    focal = []
    with serve_folder(video.parent) as (base, _):
        for source in (video, f"{base}/{video.name}"):
            out = tmp_path / f"cam{len(focal)}.yaml"
            code, printed, err = cli("calibrate", "--auto", source, *known, "--no-lens", "-o", out)
            assert code == 0, err
            focal.append(json.loads(printed)["focal_px"])
    assert focal[1] == pytest.approx(focal[0], rel=1e-3)
    with serve_mjpeg([10_000, 10_000]) as url:  # the traffic, then a frame for its edges
        code, _, err = cli("calibrate", "--auto", url, "--minutes", "0.02", "-o", tmp_path / "none.yaml")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "trajectories" in err


@pytest.mark.parametrize("mode", ["show", "auto", "label"])
def test_a_frame_of_another_size_than_the_calibration_s_pixels_is_a_one_line_error(tmp_path, mode):
    """A frame of another camera, or of another resolution of this one, would place every segment,
    grid line and edge elsewhere without a word: `--show` over the lines file's frame, `--auto`'s
    edges beside its traffic, and `--label --auto`'s lines from the traffic all refuse it, naming
    both sizes."""
    import cv2
    import numpy as np

    from traffic3d.core.tools.calibrate import run_calibrate, run_calibrate_auto
    from traffic3d.core.tools.label import label_session

    frame = tmp_path / "other.png"
    cv2.imwrite(str(frame), np.zeros((240, 320, 3), np.uint8))  # the motorway's size, not the clip's
    video = _road_with_a_car(tmp_path)  # 160x120
    with pytest.raises(ConfigError) as refused:
        if mode == "show":
            cv2.imwrite(str(frame), np.zeros((120, 160, 3), np.uint8))  # the clip's size, not the lines'
            run_calibrate(LINES, tmp_path / "cam.yaml", frame, 0, tmp_path / "show.png")
        elif mode == "auto":
            run_calibrate_auto(video, tmp_path / "cam.yaml", frame, 0, None, minutes=1.0)
        else:
            label_session(
                tmp_path / "new.yaml", tmp_path / "cam.yaml", frame, 0, 60.0, traffic=video, minutes=1.0
            )
    message = str(refused.value)
    assert len(message.splitlines()) == 1 and f"--frame {frame} is" in message
    assert ("160x120" in message) and ("320x240" in message)
    assert not (tmp_path / "cam.yaml").exists() and not (tmp_path / "show.png").exists()
