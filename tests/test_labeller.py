"""`traffic3d calibrate LINES.yaml --label --frame IMG -o CAMERA.yaml`: the labelling page's
API on the motorway clip's hand-labelled lines, its one-line refusals, its token, and the page
itself in headless Chromium, labelled by clicks."""

import base64
import json
import math
import re
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from traffic3d.core.calibration.labelling import LabelSession
from traffic3d.core.calibration.lines_file import read_lines
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import read_camera_yaml
from traffic3d.core.formats.homography_yaml import read_homography_file
from traffic3d.core.geometry.camera import undistort_normalised
from traffic3d.core.serve.labeller_app import make_labeller_app
from traffic3d.core.sources.still import read_frame
from traffic3d.core.tools.calibrate import run_calibrate

from .conftest import REPO, headless_page, serve_app

LINES = REPO / "configs" / "cameras" / "motorway-cctv-lines.yaml"
POINTS = REPO / "configs" / "cameras" / "street-overhead-points.yaml"
HAND_FOCAL_PX = 2588.6  # the hand calibration of configs/cameras/motorway-cctv.yaml


@pytest.fixture(scope="module")
def frame(shared):
    return read_frame(shared / "data" / "videos" / "motorway_cctv_320x240.avi", 0)


def session(frame, lines: Path, camera: Path) -> LabelSession:
    return LabelSession(frame, lines, camera, "motorway_cctv_320x240.avi", 60.0)


def as_distances(raw: dict) -> dict:
    """The motorway's lines as the page labels them: the three lines along the road, a level
    horizon, and its two scale facts as known distances (18 m along, 3.65 m across)."""
    return {
        "image": raw["image"],
        "along": raw["along"],
        "level": True,
        "focal_from": "distances",
        "distances": [
            {"name": "d1", "distance_m": 18.0, "points_px": raw["scale"]["points_px"]},
            {"name": "d2", "distance_m": 3.65, "points_px": raw["across_distance"]["points_px"]},
        ],
    }


def test_the_page_solves_and_saves_a_lines_file_as_calibrate_does(frame, tmp_path):
    lines = tmp_path / "lines.yaml"
    shutil.copyfile(LINES, lines)
    client = TestClient(make_labeller_app(session(frame, lines, tmp_path / "camera.yaml")))
    page = client.get("/")
    assert page.status_code == 200 and "/api/solve" in page.text
    assert "http://" not in page.text and "https://" not in page.text  # no CDN
    jpeg = client.get("/api/frame.jpg")
    assert jpeg.headers["content-type"] == "image/jpeg" and jpeg.content[:2] == b"\xff\xd8"
    raw = client.get("/api/lines").json()["lines"]
    assert raw == yaml.safe_load(LINES.read_text())
    expected = run_calibrate(LINES, tmp_path / "expected.yaml", None, 0, None)
    solved = client.post("/api/solve", json=raw).json()
    assert solved["report"] == expected
    overlay = cv2.imdecode(np.frombuffer(base64.b64decode(solved["overlay"]), np.uint8), cv2.IMREAD_COLOR)
    assert overlay is not None and overlay.shape[1] >= frame.shape[1]

    edited = as_distances(raw)
    saved = client.post("/api/save", json=edited).json()["saved"]
    assert Path(saved["backup"]).read_text() == LINES.read_text(), "the file it replaced is kept"
    again = run_calibrate(lines, tmp_path / "again.yaml", None, 0, None)
    camera, _ = read_camera_yaml(tmp_path / "camera.yaml")
    assert camera.K[0, 0] == pytest.approx(again["focal_px"], rel=1e-9)
    assert again["focal_px"] == pytest.approx(HAND_FOCAL_PX, rel=1e-3)
    assert read_lines(lines).source["frame"] == "motorway_cctv_320x240.avi"


def test_a_points_file_is_the_four_point_mode_and_saves_its_homography(shared, tmp_path):
    frame = read_frame(shared / "data" / "videos" / "street_overhead_traffic.mp4", 0)
    points = tmp_path / "points.yaml"
    shutil.copyfile(POINTS, points)
    client = TestClient(
        make_labeller_app(LabelSession(frame, points, tmp_path / "h.yaml", "street.mp4", 60.0))
    )
    raw = client.get("/api/lines").json()["lines"]
    expected = run_calibrate(POINTS, tmp_path / "expected.yaml", None, 0, None)
    assert client.post("/api/solve", json=raw).json()["report"] == expected
    assert client.post("/api/save", json=raw).status_code == 200
    saved, wanted = (read_homography_file(tmp_path / name) for name in ("h.yaml", "expected.yaml"))
    assert np.allclose(saved.image_to_road, wanted.image_to_road, rtol=1e-12)
    as_camera = client.post("/api/solve", json={**raw, "write": "camera"}).json()["report"]
    assert as_camera["focal_px"] > 0 and len(as_camera["points"]) == 4


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        (lambda raw: {**raw, "along": raw["along"][:1]}, "along: List should have at least 2 items"),
        (lambda raw: {**raw, "image": {"width_px": 640, "height_px": 480}}, "image: the frame is 320x240"),
        (
            lambda raw: {
                **raw,
                "distances": [{"name": "d", "distance_m": -1, "points_px": [[0, 0], [1, 1]]}],
            },
            "distances.0.distance_m",
        ),
        (lambda raw: ["not", "a", "file"], "Input should be a valid dictionary"),
    ],
    ids=["one line along", "another image size", "a negative distance", "not a mapping"],
)
def test_lines_that_give_no_camera_are_refused_in_one_line_and_nothing_is_written(
    frame, tmp_path, change, reason
):
    lines = tmp_path / "lines.yaml"
    client = TestClient(make_labeller_app(session(frame, lines, tmp_path / "camera.yaml")))
    raw = yaml.safe_load(LINES.read_text())
    for path in ("/api/solve", "/api/save"):
        answer = client.post(path, json=change(raw))
        assert answer.status_code == 400
        error = answer.json()["error"]
        assert reason in error and "\n" not in error
    assert not lines.exists() and not (tmp_path / "camera.yaml").exists()


JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**9), 10**9)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_damage_to_a_lines_file_sent_to_the_page_is_a_one_line_refusal_or_a_camera(frame, tmp_path, data):
    """Each key of the motorway's lines (or a key within one) replaced by any JSON value, or
    removed: the page answers 200 with a camera or 400 with one line, never a server error."""
    client = TestClient(make_labeller_app(session(frame, tmp_path / "l.yaml", tmp_path / "c.yaml")))
    raw = yaml.safe_load(LINES.read_text())
    key = data.draw(st.sampled_from(sorted(raw)))
    if isinstance(raw[key], dict) and data.draw(st.booleans()):
        inner = data.draw(st.sampled_from(sorted(raw[key])))
        raw[key] = {**raw[key], inner: data.draw(JSON)}
    elif data.draw(st.booleans()):
        del raw[key]
    else:
        raw[key] = data.draw(JSON)
    answer = client.post("/api/solve", json=raw)
    assert answer.status_code in (200, 400)
    if answer.status_code == 400:
        assert "\n" not in answer.json()["error"]


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_a_number_json_cannot_hold_is_refused_by_name(frame, tmp_path, token):
    """Python's JSON reader takes NaN and Infinity, which JSON has not: refused, not computed on."""
    client = TestClient(make_labeller_app(session(frame, tmp_path / "l.yaml", tmp_path / "c.yaml")))
    body = LINES.read_text()
    raw = yaml.safe_load(body)
    raw["along"][0][0] = "HOLE"
    text = json.dumps(raw).replace('"HOLE"', token)
    answer = client.post("/api/solve", content=text, headers={"Content-Type": "application/json"})
    assert answer.status_code == 400 and "along.0.0" in answer.json()["error"]


def test_a_new_lines_file_starts_empty_and_an_existing_one_must_fit_the_frame(frame, tmp_path):
    new = session(frame, tmp_path / "new.yaml", tmp_path / "camera.yaml")
    assert new.initial == {"image": {"width_px": 320, "height_px": 240}, "along": [], "across": []}
    small = cv2.resize(frame, (160, 120))
    with pytest.raises(ConfigError, match=r"labelled on a 320x240 image, but the frame .* is 160x120"):
        LabelSession(small, LINES, tmp_path / "camera.yaml", "small.png", 60.0)


def test_a_token_guards_the_labeller(frame, tmp_path):
    client = TestClient(make_labeller_app(session(frame, tmp_path / "l.yaml", tmp_path / "c.yaml"), "s3cret"))
    assert client.get("/api/lines").status_code == 401
    assert client.post("/api/save", json={}).status_code == 401
    assert client.get("/api/edges").status_code == 401
    assert client.get("/api/lines", params={"token": "s3cret"}).status_code == 200
    edges = client.get("/api/edges", params={"token": "s3cret"}).json()["edges"]
    assert edges and all(len(edge) >= 3 and all(len(p) == 2 for p in edge) for edge in edges)


def test_the_page_in_headless_chromium_labels_the_motorway_by_clicks(frame, tmp_path):
    """Debian's chromium, driven by Playwright: the motorway's lines clicked on the frame at
    200 %, a level horizon, two distances, a stray segment undone and a check; the page
    calibrates as it goes, and save writes a lines file that `traffic3d calibrate` turns into
    the same camera."""
    lines, camera = tmp_path / "lines.yaml", tmp_path / "camera.yaml"
    target = as_distances(yaml.safe_load(LINES.read_text()))
    zoom = 2
    with (
        serve_app(make_labeller_app(session(frame, lines, camera))) as url,
        headless_page(1800, 1000) as page,
    ):
        page.goto(f"{url}/")
        page.wait_for_function("window.solved >= 1", timeout=30_000)
        assert "along" in page.text_content("#message"), "an empty file says what it lacks"
        # the 320 px frame opens as large as the view holds (twice, in a view 1,000 px wide)
        assert page.evaluate("document.getElementById('zoom').value") == "2"
        page.select_option("#zoom", str(zoom))
        canvas = page.locator("#canvas")

        def click(x: float, y: float) -> None:
            canvas.click(position={"x": x * zoom, "y": y * zoom})

        for x1, y1, x2, y2 in target["along"]:
            click(x1, y1)
            click(x2, y2)
        page.check("#level")
        page.select_option("#focal_from", "distances")
        page.click("button[data-tool=distances]")
        for distance in target["distances"]:
            page.fill("#metres", str(distance["distance_m"]))
            for x, y in distance["points_px"]:
                click(x, y)
        page.keyboard.press("a")  # the along tool by its key
        click(10, 10)
        click(50, 50)
        page.click("#undo")  # takes back the stray segment along, the latest, not the last distance
        page.click("button[data-tool=checks]")
        page.fill("#metres", "9")
        for x, y in ((138.59, 220.0), (155.82, 199.0)):  # one dash cycle: measured, not fitted
            click(x, y)
        page.wait_for_function("document.getElementById('message').className === 'ok'", timeout=30_000)
        page.wait_for_function("document.getElementById('overlay').naturalWidth > 0", timeout=30_000)
        page.wait_for_function("document.getElementById('report').textContent.includes('check1')")
        on_road = []
        for x, y in target["distances"][0]["points_px"]:  # the pointer reads the road under it
            canvas.hover(position={"x": x * zoom, "y": y * zoom})
            text = page.text_content("#pointer")
            found = re.search(r"road x (-?[\d.]+) m, y (-?[\d.]+) m, ([\d.]+) m from the camera's foot", text)
            assert found, text
            on_road.append([float(v) for v in found.groups()[:2]])
        page.click("#save")
        page.wait_for_function(
            "document.getElementById('message').textContent.startsWith('saved')", timeout=30_000
        )
        page.screenshot(path=str(tmp_path / "labeller.png"))
    saved = read_lines(lines)
    assert len(saved.along) == 3 and saved.level and saved.focal_from == "distances"
    clicked = [v for s in saved.along for v in s] + [
        v for d in saved.distances for p in d.points_px for v in p
    ]
    wanted = [v for s in target["along"] for v in s] + [
        v for d in target["distances"] for p in d["points_px"] for v in p
    ]
    assert max(abs(a - b) for a, b in zip(clicked, wanted, strict=True)) <= 1.0 / zoom
    assert [d.distance_m for d in saved.distances] == [18.0, 3.65]
    assert [(c.name, c.distance_m) for c in saved.checks] == [("check1", 9.0)]
    # the 18 m the camera was fitted to, read back under the pointer (to its half-pixel clicks)
    assert math.dist(*on_road) == pytest.approx(18.0, rel=0.03)
    report = run_calibrate(lines, tmp_path / "again.yaml", None, 0, None)
    assert read_camera_yaml(camera)[0].K[0, 0] == pytest.approx(report["focal_px"], rel=1e-9)
    assert report["focal_px"] == pytest.approx(HAND_FOCAL_PX, rel=0.05), "clicks half a pixel apart"
    assert (tmp_path / "labeller.png").stat().st_size > 10_000


def test_the_page_in_headless_chromium_takes_four_road_points_by_clicks(shared, tmp_path):
    """The street's four lane-line points clicked, each with its road position typed in: save
    writes the homography the points file gives through `traffic3d calibrate`."""
    frame = read_frame(shared / "data" / "videos" / "street_overhead_traffic.mp4", 0)
    target = yaml.safe_load(POINTS.read_text())["road_points"]
    out = tmp_path / "h.yaml"
    app = make_labeller_app(LabelSession(frame, tmp_path / "points.yaml", out, "street.mp4", 60.0))
    with serve_app(app) as url, headless_page(1800, 1000) as page:
        page.goto(f"{url}/")
        page.wait_for_function("window.solved >= 1", timeout=30_000)
        page.click("button[data-tool=road_points]")
        for point in target:
            page.fill("#road_x", str(point["road_m"][0]))
            page.fill("#road_y", str(point["road_m"][1]))
            x, y = point["image_px"]
            page.locator("#canvas").click(position={"x": x, "y": y})
        page.wait_for_function("document.getElementById('message').className === 'ok'", timeout=30_000)
        assert page.locator("#report tr").count() == 4, "each point's residual"
        page.click("#save")
        page.wait_for_function(
            "document.getElementById('message').textContent.startsWith('saved')", timeout=30_000
        )
    run_calibrate(POINTS, tmp_path / "expected.yaml", None, 0, None)
    saved, wanted = (read_homography_file(path) for path in (out, tmp_path / "expected.yaml"))
    assert np.allclose(saved.image_to_road, wanted.image_to_road, rtol=1e-9)
    assert yaml.safe_load((tmp_path / "points.yaml").read_text())["road_points"] == [
        {"image_px": [float(v) for v in p["image_px"]], "road_m": p["road_m"]} for p in target
    ]


@pytest.mark.parametrize(
    ("arguments", "reason"),
    [
        (["--host", "0.0.0.0"], "--host applies to --label only"),
        (["--token", "t"], "--token applies to --label only"),
        (["--label"], "calibrate --label needs a lines file to write (new or not) and --frame IMG"),
        (["--label", "--frame", "F", "--show", "s.png"], "the page shows the grid"),
    ],
    ids=[
        "a host without the page",
        "a token without the page",
        "the page without a frame",
        "the page and --show",
    ],
)
def test_the_labeller_s_options_alone_or_incomplete_are_a_one_line_error(tmp_path, arguments, reason):
    from .test_cli import cli

    code, _, err = cli("calibrate", tmp_path / "new.yaml", "-o", tmp_path / "cam.yaml", *arguments)
    assert code == 2 and reason in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "cam.yaml").exists() and not (tmp_path / "new.yaml").exists()


@pytest.mark.parametrize(
    "command",
    [["serve", "RUN"], ["calibrate", "L.yaml", "--label", "--frame", "F.png", "-o", "C.yaml"]],
    ids=["serve", "calibrate --label"],
)
def test_a_page_without_the_serve_extra_is_a_one_line_error(tmp_path, command):
    """FastAPI hidden from the interpreter (a None in sys.modules): the command names the
    extra to install, with no traceback."""
    import subprocess
    import sys

    script = (
        "import sys; sys.modules['fastapi'] = None; from traffic3d.core.cli import main; "
        f"sys.exit(main({command!r}))"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "needs FastAPI and uvicorn (fastapi missing): pip install -e '.[serve]'" in result.stderr


def test_the_traffic_labels_the_lines_along_the_road_where_they_meet():
    """Synthetic traffic in three lanes along x (and two across), seen by a known camera: the
    segments it labels meet at the camera's own vanishing point of x, one a lane or more apart."""
    from traffic3d.core.calibration.road_lines_from_traffic import along_from_traffic
    from traffic3d.core.geometry.synthetic_camera import look_at_camera
    from traffic3d.core.geometry.vanishing import vanishing_point
    from traffic3d.core.synth.lane_traffic import lane_traffic

    truth = look_at_camera(np.array([-12.0, -15.0, 8.0]), 0.55, 0.33, 1000, 1280, 720)
    along = along_from_traffic(lane_traffic(truth, np.random.default_rng(2)), 1280, 720)
    assert 3 <= len(along) <= 8
    x_far = truth.project(np.array([[1e7, 0.0, 0.0]]))[0]
    assert np.linalg.norm(vanishing_point(np.array(along)).pixel - x_far) < 0.01 * np.hypot(1280, 720)


def test_a_video_s_traffic_and_its_painted_lines_label_the_motorway_for_its_distances(shared, tmp_path):
    """`--label --auto VIDEO`: the motorway clip's first 30 s tracked, its lines along the road
    labelled from the traffic and the painted lines that meet with it; with a level horizon and
    the hand calibration's two distances added (what the user clicks), the camera is the hand
    calibration's within 0.5 %."""
    from traffic3d.core.tools.label import label_session

    video = shared / "data" / "videos" / "motorway_cctv_320x240.avi"
    made = label_session(tmp_path / "new.yaml", tmp_path / "cam.yaml", None, 0, 60.0, traffic=video)
    assert made.frame_source == str(video) and 3 <= len(made.initial["along"]) <= 8
    raw = {**as_distances(yaml.safe_load(LINES.read_text())), "along": made.initial["along"]}
    _, report, _ = made.solve(raw)
    assert report["focal_px"] == pytest.approx(HAND_FOCAL_PX, rel=5e-3)
    assert max(report["residuals_deg"]["along"]) < 0.5
    with pytest.raises(ConfigError, match="exists; the traffic labels a new file only"):
        label_session(LINES, tmp_path / "cam.yaml", None, 0, 60.0, traffic=video)


def test_on_the_rendered_world_the_traffic_s_lines_and_two_clicked_distances_give_its_camera(tmp_path):
    """The synthetic world's straight road rendered (640x360) and tracked: the lines the
    traffic labels, a level horizon and two distances (20 m along the road, 7 m across it, at
    the points the true camera puts them) give the true focal length and height within 1.5 %."""
    from traffic3d.core.formats.camera_yaml import read_camera_yaml
    from traffic3d.core.geometry.vanishing import vanishing_point
    from traffic3d.core.synth.world import synthesize
    from traffic3d.core.tools.label import label_session

    synthesize("straight", tmp_path / "world", (640, 360))
    truth, _ = read_camera_yaml(tmp_path / "world" / "camera.yaml")
    made = label_session(
        tmp_path / "new.yaml", tmp_path / "cam.yaml", None, 0, 60.0, traffic=tmp_path / "world" / "video.mp4"
    )
    along = np.array(made.initial["along"])
    road_vp = truth.project(np.array([[1e7, 0.0, 0.0]]))[0][0]  # the road runs along x
    assert np.linalg.norm(vanishing_point(along).pixel - road_vp) < 10.0
    centre = truth.back_project(np.array([[319.5, 250.0]]))[0][0]

    def points(offset: np.ndarray) -> list:
        return truth.project(np.array([centre - offset, centre + offset]))[0].tolist()

    raw = {
        "image": made.initial["image"],
        "along": made.initial["along"],
        "level": True,
        "focal_from": "distances",
        "distances": [
            {"name": "along", "distance_m": 20.0, "points_px": points(np.array([10.0, 0, 0]))},
            {"name": "across", "distance_m": 7.0, "points_px": points(np.array([0, 3.5, 0]))},
        ],
    }
    _, report, _ = made.solve(raw)
    assert report["focal_px"] == pytest.approx(truth.K[0, 0], rel=0.015)
    assert report["camera_height_m"] == pytest.approx(truth.centre_m[2], rel=0.015)


def test_a_street_seen_side_on_gets_one_segment_a_lane_line(shared, tmp_path):
    """The city street runs across the image, its vanishing point thousands of pixels out: the
    traffic still labels several lane lines, each off the others' lines (not one line's dashes)."""
    from traffic3d.core.tools.label import label_session

    video = shared / "data" / "videos" / "street_overhead_traffic.mp4"
    along = np.array(
        label_session(tmp_path / "new.yaml", tmp_path / "c.yaml", None, 0, 60.0, traffic=video).initial[
            "along"
        ]
    )
    assert len(along) >= 4
    rows = np.sort((along[:, 1] + along[:, 3]) / 2)
    assert np.diff(rows).min() >= 0.02 * np.hypot(640, 360) - 1.0, "lines a lane apart, not one line twice"


def test_the_labeller_bench_times_the_clicks_to_the_motorway_s_camera(shared, tmp_path):
    from traffic3d.core.bench.labeller import bench_labeller

    result = bench_labeller(shared, REPO / "configs", tmp_path)
    assert (tmp_path / "labeller.json").is_file()
    assert result["auto"]["clicks"] == 4 and result["by_hand"]["clicks"] == 10
    assert result["auto"]["along_from_traffic"] >= 3
    for entry in (result["auto"], result["by_hand"]):
        assert (
            entry["answers"] >= 4
            and 0 < entry["answer_latency_s"]["median"] <= entry["answer_latency_s"]["max"]
        )
        assert entry["focal_rel_error"] < 0.02 and entry["height_rel_error"] < 0.02
    lens = result["lens"]
    assert lens["clicks"] == 3 and lens["edges_traced"] >= 10
    assert lens["k1_rel_error"] < 0.02 and lens["focal_rel_error"] < 0.01


def test_a_save_that_cannot_be_written_is_a_one_line_refusal_and_a_missing_folder_stops_the_start(
    frame, tmp_path
):
    with pytest.raises(ConfigError, match=r"no folder .* to save the camera in"):
        session(frame, tmp_path / "lines.yaml", tmp_path / "gone" / "camera.yaml")
    folder = tmp_path / "cams"
    folder.mkdir()
    client = TestClient(make_labeller_app(session(frame, folder / "lines.yaml", folder / "camera.yaml")))
    folder.rmdir()  # gone while the page is open
    answer = client.post("/api/save", json=as_distances(yaml.safe_load(LINES.read_text())))
    assert answer.status_code == 400 and "No such file or directory" in answer.json()["error"]
    assert "\n" not in answer.json()["error"]


def test_the_page_in_headless_chromium_takes_a_straight_edge_and_shows_the_lens(tmp_path):
    """A barrel lens (k1 = -0.2) over a synthetic road: five of its bent lines already in the
    file, the sixth clicked point by point and ended with Enter; the page shows the lens it
    fits to them, and the pointer reads the road through it."""
    from traffic3d.core.geometry.synthetic_camera import look_at_camera

    truth = look_at_camera(
        np.array([0, -5, 8.0]), 0.3, 0.4, 900, 1280, 720, distortion=np.array([-0.2, 0, 0, 0, 0])
    )

    def polyline(start, axis, length, n=12):
        pts = np.array([start + t * np.array(axis, float) for t in np.linspace(0, length, n)])
        return [[round(v, 1) for v in p] for p in truth.project(pts)[0].tolist()]

    straight = [polyline(np.array([12.0, y, 0]), (1, 0, 0), 30) for y in (-6, -2, 2, 6)]
    straight += [polyline(np.array([x, -8.0, 0]), (0, 1, 0), 16) for x in (12, 18)]
    a, b = truth.project(np.array([[12.0, -2, 0], [42.0, -2, 0]]))[0]
    lines = {
        "image": {"width_px": 1280, "height_px": 720},
        "along": [[*p[0], *p[-1]] for p in straight[:4]],
        "across": [[*p[0], *p[-1]] for p in straight[4:]],
        "straight": straight[:5],
        "scale": {"distance_m": 30.0, "points_px": [a.tolist(), b.tolist()]},
    }
    (tmp_path / "lines.yaml").write_text(yaml.safe_dump(lines))
    frame = np.full((720, 1280, 3), 90, np.uint8)
    made = LabelSession(frame, tmp_path / "lines.yaml", tmp_path / "cam.yaml", "grey.png", 60.0)
    # wide enough for the whole 1280 px frame at 100 %: every click lands inside the canvas
    with serve_app(make_labeller_app(made)) as url, headless_page(2300, 1100) as page:
        page.goto(f"{url}/")
        page.wait_for_function("document.getElementById('message').className === 'ok'", timeout=30_000)
        page.click("button[data-tool=straight]")
        for x, y in straight[5]:
            page.locator("#canvas").click(position={"x": x, "y": y})
        solved = page.evaluate("window.solved")
        page.keyboard.press("Enter")
        page.wait_for_function(f"window.solved > {solved}", timeout=30_000)  # the sixth edge's answer
        assert "lens (k1)" in page.text_content("#report")
        k1 = float(re.search(r"lens \(k1\)(-?[\d.]+)", page.text_content("#report")).group(1))
        u, v = truth.project(np.array([[27.0, -2.0, 0.0]]))[0][0]  # 27.2 m from the camera's foot
        page.locator("#canvas").hover(position={"x": float(u), "y": float(v)})
        readout = page.text_content("#pointer")
        from_foot = float(re.search(r"([\d.]+) m from the camera's foot", readout).group(1))
        # the page's undistortion against OpenCV's, on a lens with every term (KRTD's kind)
        lens = [-0.3, 0.12, 0.002, -0.001, 0.01]
        seen = np.array([[0.05, -0.02], [0.4, 0.25], [-0.55, 0.3]])
        page_ideal = page.evaluate(
            "([pts, lens]) => pts.map(([x, y]) => undistorted(x, y, lens))", [seen.tolist(), lens]
        )
        cv_ideal = undistort_normalised(seen, np.array(lens))
        page.click("#save")
        page.wait_for_function(
            "document.getElementById('message').textContent.startsWith('saved')", timeout=30_000
        )
    assert k1 == pytest.approx(-0.2, rel=0.1)
    assert from_foot == pytest.approx(math.hypot(27.0, 3.0), rel=0.02), "read through the lens"
    assert np.allclose(np.array(page_ideal), cv_ideal, atol=1e-7)
    assert len(read_lines(tmp_path / "lines.yaml").straight) == 6


def test_the_page_in_headless_chromium_makes_traced_edges_straight_edges_by_one_click_each(tmp_path):
    """A synthetic road drawn through a barrel lens (k1 = -0.2): its lines labelled, no straight
    edge yet. The edge tool shows the frame's traced edges (`GET /api/edges`); one click on each
    of three bent lines makes each a straight edge, and the page fits the lens to them."""
    from traffic3d.core.geometry.synthetic_camera import look_at_camera

    truth = look_at_camera(
        np.array([0, -5, 8.0]), 0.3, 0.4, 900, 1280, 720, distortion=np.array([-0.2, 0, 0, 0, 0])
    )

    def seen(start, axis, length, n):
        pts = np.array([start + t * np.array(axis, float) for t in np.linspace(0, length, n)])
        return truth.project(pts)[0]

    road = [seen(np.array([12.0, y, 0]), (1, 0, 0), 30, 300) for y in (-6, -2, 2, 6)]
    road += [seen(np.array([x, -8.0, 0]), (0, 1, 0), 16, 300) for x in (12, 18)]
    frame = np.full((720, 1280, 3), 90, np.uint8)
    for line in road:
        cv2.polylines(
            frame, [np.round(line).astype(np.int32).reshape(-1, 1, 2)], False, (235, 235, 235), 3, cv2.LINE_AA
        )
    a, b = truth.project(np.array([[12.0, -2, 0], [42.0, -2, 0]]))[0]
    lines = {
        "image": {"width_px": 1280, "height_px": 720},
        "along": [[*p[0], *p[-1]] for p in (line.tolist() for line in road[:4])],
        "across": [[*p[0], *p[-1]] for p in (line.tolist() for line in road[4:])],
        "scale": {"distance_m": 30.0, "points_px": [a.tolist(), b.tolist()]},
    }
    (tmp_path / "lines.yaml").write_text(yaml.safe_dump(lines))
    made = LabelSession(frame, tmp_path / "lines.yaml", tmp_path / "cam.yaml", "road.png", 60.0)
    with serve_app(make_labeller_app(made)) as url, headless_page(2300, 1100) as page:
        page.goto(f"{url}/")
        page.wait_for_function("document.getElementById('message').className === 'ok'", timeout=30_000)
        assert "lens (k1)" not in page.text_content("#report")
        page.keyboard.press("e")
        page.wait_for_function(
            "document.getElementById('message').textContent.includes('edges traced')", timeout=30_000
        )
        x, y = road[3][len(road[3]) // 2]
        page.locator("#canvas").hover(position={"x": float(x), "y": float(y)})
        assert page.evaluate("window.hoveredEdge") >= 0, "the edge a click would pick is shown"
        page.locator("#canvas").hover(position={"x": 5, "y": 5})
        assert page.evaluate("window.hoveredEdge") == -1
        page.locator("#canvas").click(position={"x": 5, "y": 5})  # nothing traced there
        assert "no traced edge here" in page.text_content("#message")
        for line in (road[0], road[3], road[4]):  # two along the road, one across it
            x, y = line[len(line) // 2]
            page.locator("#canvas").click(position={"x": float(x), "y": float(y)})
        page.click("#save")  # at once: the last edge's solve comes first, and does not hide "saved"
        page.wait_for_function(
            "document.getElementById('message').textContent.startsWith('saved')", timeout=30_000
        )
        page.wait_for_timeout(500)
        assert page.text_content("#message").startswith("saved")
        k1 = float(re.search(r"lens \(k1\)(-?[\d.]+)", page.text_content("#report")).group(1))
    assert k1 == pytest.approx(-0.2, rel=0.05)
    assert len(read_lines(tmp_path / "lines.yaml").straight) == 3
    assert len(made.edges()) >= 6  # both sides of each drawn line, or one
