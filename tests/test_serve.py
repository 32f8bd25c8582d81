"""`traffic3d serve`: the page and its data over a run, its security, the live event feed, and
webhook alerts against a local receiver."""

import base64
import http.server
import json
import threading
import time

import httpx
import pyarrow.compute as pc
import pytest
from fastapi.testclient import TestClient

from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.eventlog import read_table
from traffic3d.core.runtime.runner import run
from traffic3d.core.serve.alerts import AlertsFile, AlertWatcher
from traffic3d.core.serve.app import make_app
from traffic3d.core.serve.run_view import RunView
from traffic3d.schemas import GroundState

from .conftest import PLUGINS, chain_config, headless_page, serve_app, write_yaml


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("serve")
    config = write_yaml(folder / "run.yaml", chain_config(folder / "run", frames=120))
    run(load_config(config), folder / "run", quiet=True)
    return folder / "run"


def test_the_page_and_its_data(run_dir):
    client = TestClient(make_app(RunView(run_dir)))
    page = client.get("/")
    assert page.status_code == 200 and "EventSource" in page.text
    assert "http://" not in page.text and "https://" not in page.text  # no CDN: everything is served here
    info = client.get("/api/run").json()
    assert info["frames"] == 120 and info["status"] == "completed"
    road = read_table(run_dir / "ground.arrow", GroundState).filter(pc.field("valid"))
    for axis in ("x_m", "y_m"):  # the map spans every road position of the run
        low, high = pc.min_max(road.column(axis)).values()
        assert info["road_extent_m"][axis] == [round(low.as_py(), 2), round(high.as_py(), 2)]
    jpeg = client.get("/api/frame/60.jpg")
    assert jpeg.headers["content-type"] == "image/jpeg" and jpeg.content[:2] == b"\xff\xd8"
    ground = client.get("/api/ground/60").json()
    assert ground["vehicles"] and all(len(t) >= 1 for t in ground["trails"].values())
    assert all(v["footprint_m"] is None for v in ground["vehicles"])  # this projector fits none
    assert ground["camera_moved"] is None, "a synthetic source's view is not checked"
    events = client.get("/api/events").json()
    lines = [json.loads(x) for x in (run_dir / "events.jsonl").read_text().splitlines()]
    assert events == lines and events
    assert RunView(run_dir).positions(events[0])  # where an alert's zone looks
    assert client.get("/api/events", params={"type": "no_such_type"}).json() == []


def test_the_map_draws_each_vehicle_s_footprint_where_the_projector_fitted_one(tmp_path):
    projector = {"plugin": str(PLUGINS / "pixel_scale_projector.py"), "pixel_scale": {"footprints": True}}
    config = write_yaml(tmp_path / "run.yaml", chain_config(tmp_path / "run", frames=40, projector=projector))
    run(load_config(config), tmp_path / "run", quiet=True)
    ground = TestClient(make_app(RunView(tmp_path / "run"))).get("/api/ground/30").json()
    fitted = {
        row["track_id"]: row["footprint_m"]
        for row in read_table(tmp_path / "run" / "ground.arrow", GroundState).to_pylist()
        if row["frame"] == 30 and row["valid"]
    }
    assert ground["vehicles"] and len(ground["vehicles"]) == len(fitted)
    for vehicle in ground["vehicles"]:
        expected = [[round(x, 2), round(y, 2)] for x, y in fitted[vehicle["track_id"]]]
        assert vehicle["footprint_m"] == expected and len(expected) == 4


def test_the_frame_with_the_metre_grid_draws_the_run_s_camera_over_it(run_dir, tmp_path):
    """A run with a camera (its projector's camera.yaml) draws the road grid when asked; one
    without a camera draws the frame as it is."""
    import shutil

    import cv2
    import numpy as np

    from traffic3d.core.formats.camera_yaml import RUN_CAMERA, write_camera_yaml
    from traffic3d.core.geometry.synthetic_camera import look_at_camera

    def jpeg(client, **params):
        return cv2.imdecode(
            np.frombuffer(client.get("/api/frame/60.jpg", params=params).content, np.uint8), 1
        )

    plain = TestClient(make_app(RunView(run_dir)))
    assert jpeg(plain, grid=1).shape == jpeg(plain).shape, "no camera: no grid"
    shutil.copytree(run_dir, tmp_path / "run")
    camera = look_at_camera(np.array([-10.0, -10.0, 6.0]), 0.6, 0.35, 150, 160, 120)
    write_camera_yaml(tmp_path / "run" / RUN_CAMERA, camera, "synthetic")
    with_camera = TestClient(make_app(RunView(tmp_path / "run")))
    bare, gridded = jpeg(with_camera), jpeg(with_camera, grid=1)
    assert gridded.shape[1] > bare.shape[1], "drawn as calibrate --show draws it (small frames enlarged)"
    small = cv2.resize(gridded, bare.shape[1::-1], interpolation=cv2.INTER_AREA)
    assert np.abs(small.astype(int) - bare.astype(int)).mean() > 1.0, "the grid is over the frame"


def test_a_homography_run_draws_its_grid_from_the_homography_it_ran_with(tmp_path):
    import cv2
    import numpy as np

    from traffic3d.core.formats.homography_yaml import HomographyFile, write_homography_file

    matrix = [[0.1, 0.0, 0.0], [0.0, 0.05, -2.0], [0.0, 0.004, 1.0]]  # a road seen in perspective
    write_homography_file(
        tmp_path / "h.yaml",
        HomographyFile(image_to_road=matrix, units_per_m=1.0, image={"width_px": 160, "height_px": 120}),
    )
    projector = {"plugin": "homography", "homography": {"homography": str(tmp_path / "h.yaml")}}
    config = write_yaml(tmp_path / "run.yaml", chain_config(tmp_path / "run", frames=30, projector=projector))
    run(load_config(config), tmp_path / "run", quiet=True)
    client = TestClient(make_app(RunView(tmp_path / "run")))

    def jpeg(**params):
        return cv2.imdecode(
            np.frombuffer(client.get("/api/frame/10.jpg", params=params).content, np.uint8), 1
        )

    assert jpeg(grid=1).shape[1] > jpeg().shape[1], "the grid drawn as calibrate --show draws it"


@pytest.mark.parametrize(
    "path",
    [
        "/api/frame/..%2F..%2Fmanifest.json",
        "/api/frame/-1.jpg",
        "/api/frame/999999.jpg",
        "/../manifest.json",
        "/static/../../x",
    ],
)
def test_no_request_reaches_a_file_by_its_path(run_dir, path):
    response = TestClient(make_app(RunView(run_dir))).get(path)
    assert response.status_code in (404, 422) and b"traffic3d_version" not in response.content


def test_a_token_guards_every_request(run_dir):
    client = TestClient(make_app(RunView(run_dir), token="s3cret"))
    assert client.get("/api/run").status_code == 401 and client.get("/").status_code == 401
    assert client.get("/api/run", params={"token": "wrong"}).status_code == 401
    assert client.get("/api/run", params={"token": "s3cret"}).status_code == 200
    assert client.get("/api/run", headers={"Authorization": "Bearer s3cret"}).status_code == 200


class _Receiver(http.server.BaseHTTPRequestHandler):
    received: list = []

    def do_POST(self):
        self.received.append(json.loads(self.rfile.read(int(self.headers["Content-Length"]))))
        self.send_response(204)
        self.end_headers()

    def log_message(self, *args):
        pass


def test_the_feed_streams_a_new_event_and_an_alert_rule_posts_it(run_dir, tmp_path):
    """A copy of the run whose events.jsonl grows while a real server streams it; a rule for the
    new event's type posts it to a local receiver."""
    import shutil

    live = tmp_path / "live"
    shutil.copytree(run_dir, live)
    manifest = json.loads((live / "manifest.json").read_text())
    (live / "manifest.json").write_text(json.dumps({**manifest, "status": "running"}))  # still writing
    first = (live / "events.jsonl").read_text().splitlines()[0]
    (live / "events.jsonl").write_text("")
    receiver = http.server.HTTPServer(("127.0.0.1", 0), _Receiver)
    threading.Thread(target=receiver.serve_forever, daemon=True).start()
    hook = f"http://127.0.0.1:{receiver.server_address[1]}/hook"
    event_type = json.loads(first)["event_type"]
    rules = AlertsFile.model_validate(
        {"rules": [{"name": "any", "event_types": [event_type], "webhook": hook}]}
    )
    view = RunView(live)
    from datetime import datetime

    started = datetime.fromisoformat(view.manifest.started_at)
    watcher = AlertWatcher(live, rules, started, poll_s=0.02, picture=view.frame_jpeg).start()
    try:
        with (
            serve_app(make_app(view, alerts=watcher)) as url,
            httpx.Client(timeout=10) as client,
            client.stream("GET", f"{url}/api/events/stream") as stream,
        ):
            with open(live / "events.jsonl", "a") as handle:
                handle.write(first + "\n")
            for line in stream.iter_lines():
                if line.startswith("data: "):
                    assert json.loads(line[6:]) == json.loads(first)
                    break
            deadline = time.monotonic() + 10
            while not _Receiver.received and time.monotonic() < deadline:
                time.sleep(0.02)
            assert _Receiver.received and _Receiver.received[0]["rule"] == "any"
            assert _Receiver.received[0]["event_type"] == event_type and "event_time" in _Receiver.received[0]
            event = json.loads(first)
            still = base64.b64decode(_Receiver.received[0]["still_jpeg_base64"])  # the event's picture
            assert still == view.frame_jpeg((event["start_frame"] + event["end_frame"]) // 2)
            assert still[:2] == b"\xff\xd8"
            sent = httpx.get(f"{url}/api/alerts").json()
            assert sent[0]["status"] == "sent (204)"
    finally:
        watcher.stop()


def test_the_page_in_headless_chromium_shows_the_video_the_map_and_the_events(run_dir, tmp_path):
    """Debian's chromium, driven by Playwright (no browser download); screenshots of the run's
    page and of an archive's tiles are kept in the test's folder."""
    import shutil

    from traffic3d.core.serve.archive_app import make_archive_app

    for camera in ("north", "south"):
        shutil.copytree(run_dir, tmp_path / "archive" / camera / "day" / "run")
    expected = len((run_dir / "events.jsonl").read_text().splitlines())
    with serve_app(make_archive_app(tmp_path / "archive")) as url, headless_page(1200, 800) as page:
        page.goto(f"{url}/runs/0/")
        page.wait_for_function(f"document.querySelectorAll('#feed li').length >= {expected}", timeout=30_000)
        page.wait_for_function("document.getElementById('video').naturalWidth > 0", timeout=30_000)
        page.wait_for_function("document.getElementById('frame').textContent !== '0'", timeout=30_000)
        assert page.locator("#timeline .mark").count() == expected
        event = page.locator("#feed li").first  # clicked, the page goes to the frame of its thumbnail
        at = event.get_attribute("data-frame")
        event.click()
        page.wait_for_function(f"document.getElementById('frame').textContent === '{at}'", timeout=30_000)
        page.screenshot(path=str(tmp_path / "run-page.png"))
        assert int(page.locator("#bev").get_attribute("data-vehicles")) >= 1  # its vehicle on the map
        page.check("#grid")  # the frame asked for again, with the metre grid
        page.wait_for_function("document.getElementById('video').src.includes('grid=1')", timeout=30_000)
        page.goto(f"{url}/")
        page.wait_for_function("[...document.querySelectorAll('.tile img')].every((i) => i.naturalWidth > 0)")
        page.wait_for_function(
            "[...document.querySelectorAll('.tile .latest')].every((l) => l.textContent.startsWith('latest: '))"
        )
        page.screenshot(path=str(tmp_path / "tiles.png"))
        assert page.locator(".tile").count() == 2
    assert (tmp_path / "run-page.png").stat().st_size > 10_000 and (
        tmp_path / "tiles.png"
    ).stat().st_size > 5_000


def test_an_archive_shows_a_tile_a_camera_its_latest_run_with_links_to_the_earlier_ones(run_dir, tmp_path):
    """north has two days of runs, south one: two tiles, north's for its newer day, linking the
    older; every run still has its page, and a run's summary counts its events."""
    import json
    import shutil

    from traffic3d.core.serve.archive_app import make_archive_app

    days = [("north", "2026-12-14"), ("north", "2026-12-15"), ("south", "2026-12-15")]
    for camera, day in days:
        target = tmp_path / "archive" / camera / day / "run"
        shutil.copytree(run_dir, target)
        manifest = json.loads((target / "manifest.json").read_text())
        (target / "manifest.json").write_text(json.dumps({**manifest, "started_at": f"{day}T08:00:00+00:00"}))
    client = TestClient(make_archive_app(tmp_path / "archive"))
    page = client.get("/").text
    assert page.count('class="tile"') == 2 and "2 cameras" in page
    runs = {r["run_id"]: r["path"] for r in client.get("/api/runs").json()}
    assert len(runs) == 3
    north, south = page.split('<div><a class="tile"')[1:]
    assert f'data-base="{runs["north/2026-12-15/run"]}"><img' in north and "<b>north</b>" in north
    assert f'earlier: <a data-base="{runs["north/2026-12-14/run"]}">2026-12-14</a>' in north
    assert "<b>south</b>" in south and "earlier" not in south
    lines = (run_dir / "events.jsonl").read_text().splitlines()
    latest = json.loads(lines[-1])
    for path in runs.values():
        summary = client.get(f"{path}api/run").json()
        assert summary["events"] == len(lines)
        assert summary["latest_event"]["event_type"] == latest["event_type"]  # what its tile says
        assert summary["latest_event"]["track_ids"] == latest["track_ids"]


def test_a_running_run_that_has_written_nothing_for_a_while_is_said_to_be_silent(run_dir, tmp_path):
    """A live camera that stalled, or a run killed without a word (its manifest says `running`
    for ever): the page and the archive's tile say how long it has been silent."""
    import os
    import shutil

    copy = tmp_path / "stalled"
    shutil.copytree(run_dir, copy)
    assert RunView(copy).summary()["silent"] is False  # completed: nothing more to come
    manifest = json.loads((copy / "manifest.json").read_text())
    (copy / "manifest.json").write_text(json.dumps({**manifest, "status": "running"}))
    assert RunView(copy).summary()["silent"] is False  # just written
    old = time.time() - 60
    os.utime(copy / "manifest.json", (old, old))
    summary = RunView(copy).summary()
    assert summary["silent"] is True and 59 <= summary["last_written_s_ago"] <= 70


def test_an_archive_s_running_cameras_send_their_alerts_each_saying_its_camera(run_dir, tmp_path):
    """`serve ARCHIVE --alerts`: the running camera's new event is posted with its camera and run;
    the finished camera's past events are not sent again (its --alerts were ignored before)."""
    import shutil

    from traffic3d.core.serve.archive_app import make_archive_app

    first = (run_dir / "events.jsonl").read_text().splitlines()[0]
    for camera in ("north", "south"):
        shutil.copytree(run_dir, tmp_path / "archive" / camera / "day" / "run")
    north = tmp_path / "archive" / "north" / "day" / "run"
    manifest = json.loads((north / "manifest.json").read_text())
    (north / "manifest.json").write_text(json.dumps({**manifest, "status": "running"}))
    (north / "events.jsonl").write_text("")
    receiver = http.server.HTTPServer(("127.0.0.1", 0), _Receiver)
    threading.Thread(target=receiver.serve_forever, daemon=True).start()
    _Receiver.received = []
    rules = AlertsFile.model_validate(
        {"rules": [{"name": "all", "webhook": f"http://127.0.0.1:{receiver.server_address[1]}/hook"}]}
    )
    app = make_archive_app(tmp_path / "archive", alerts=rules)
    try:
        assert len(app.state.alert_watchers) == 1  # the running camera's
        with open(north / "events.jsonl", "a") as handle:
            handle.write(first + "\n")
        deadline = time.monotonic() + 10
        while not _Receiver.received and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)  # nothing more comes: south's events are history
        assert [(a["camera"], a["run_id"], a["rule"]) for a in _Receiver.received] == [
            ("north", "north/day/run", "all")
        ]
        assert _Receiver.received[0]["event_type"] == json.loads(first)["event_type"]
    finally:
        for watcher in app.state.alert_watchers:
            watcher.stop()
        receiver.shutdown()


def test_serve_refuses_force_where_there_is_no_run_to_replace(run_dir):
    from .test_cli import cli

    code, _, err = cli("serve", run_dir, "--force")
    assert code == 2 and "--force applies to a run config" in err and err.count("\n") == 1


def test_an_archive_page_opened_before_its_first_run_shows_the_cameras_as_they_come(run_dir, tmp_path):
    """A fleet's page may be opened before the fleet has written anything: no camera yet, then
    each as its first run appears (the page draws itself again when the runs it knows change)."""
    import shutil

    from traffic3d.core.serve.archive_app import make_archive_app

    (tmp_path / "archive").mkdir()
    client = TestClient(make_archive_app(tmp_path / "archive"))
    page = client.get("/").text
    assert "0 cameras" in page and "runs.length !== 0" in page
    shutil.copytree(run_dir, tmp_path / "archive" / "north" / "day" / "run")
    assert [r["run_id"] for r in client.get("/api/runs").json()] == ["north/day/run"]
    page = client.get("/").text
    assert "1 camera<" in page and page.count('class="tile"') == 1 and "runs.length !== 1" in page


def test_an_alert_watcher_sends_a_finished_run_s_events_then_stops_watching(run_dir, monkeypatch):
    """A page over an archive watches each camera's day; a day that has ended is not polled for
    as long as the page is up."""
    from datetime import datetime

    from traffic3d.core.serve import alerts as alert_module

    receiver = http.server.HTTPServer(("127.0.0.1", 0), _Receiver)
    threading.Thread(target=receiver.serve_forever, daemon=True).start()
    _Receiver.received = []
    rules = AlertsFile.model_validate(
        {
            "rules": [
                {
                    "name": "all",
                    "webhook": f"http://127.0.0.1:{receiver.server_address[1]}/hook",
                    "still": False,
                }
            ]
        }
    )
    started = datetime.fromisoformat(RunView(run_dir).manifest.started_at)
    monkeypatch.setattr(alert_module, "ENDED_CHECK_S", 0.05)
    try:
        watcher = AlertWatcher(run_dir, rules, started, poll_s=0.02).start()
        watcher._thread.join(timeout=10)
        assert not watcher._thread.is_alive()
    finally:
        receiver.shutdown()
    assert len(_Receiver.received) == len((run_dir / "events.jsonl").read_text().splitlines())
    assert "still_jpeg_base64" not in _Receiver.received[0]  # the rule said still: false
