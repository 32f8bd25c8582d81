"""`traffic3d serve`: the page and its data over a run, its security, the live event feed, and
webhook alerts against a local receiver."""

import http.server
import json
import socket
import threading
import time

import httpx
import pytest
import uvicorn
from fastapi.testclient import TestClient

from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.runner import run
from traffic3d.core.serve.alerts import AlertsFile, AlertWatcher
from traffic3d.core.serve.app import make_app
from traffic3d.core.serve.run_view import RunView

from .conftest import chain_config, write_yaml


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
    jpeg = client.get("/api/frame/60.jpg")
    assert jpeg.headers["content-type"] == "image/jpeg" and jpeg.content[:2] == b"\xff\xd8"
    ground = client.get("/api/ground/60").json()
    assert ground["vehicles"] and all(len(t) >= 1 for t in ground["trails"].values())
    assert ground["camera_moved"] is None, "a synthetic source's view is not checked"
    events = client.get("/api/events").json()
    lines = [json.loads(x) for x in (run_dir / "events.jsonl").read_text().splitlines()]
    assert events == lines and events
    assert RunView(run_dir).positions(events[0])  # where an alert's zone looks
    assert client.get("/api/events", params={"type": "no_such_type"}).json() == []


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


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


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

    watcher = AlertWatcher(live, rules, datetime.fromisoformat(view.manifest.started_at), poll_s=0.02).start()
    port = _free_port()
    server = uvicorn.Server(
        uvicorn.Config(make_app(view, alerts=watcher), host="127.0.0.1", port=port, log_level="error")
    )
    threading.Thread(target=server.run, daemon=True).start()
    try:
        deadline = time.monotonic() + 20
        while not server.started and time.monotonic() < deadline:
            time.sleep(0.02)
        with (
            httpx.Client(timeout=10) as client,
            client.stream("GET", f"http://127.0.0.1:{port}/api/events/stream") as stream,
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
        sent = httpx.get(f"http://127.0.0.1:{port}/api/alerts").json()
        assert sent[0]["status"] == "sent (204)"
    finally:
        server.should_exit = True
        watcher.stop()
        receiver.shutdown()


def test_an_archive_is_one_page_of_tiles_a_camera_each(run_dir, tmp_path):
    import shutil

    from traffic3d.core.serve.archive_app import make_archive_app

    for camera in ("north", "south"):
        shutil.copytree(run_dir, tmp_path / "archive" / camera / "2026-12-15" / "run")
    client = TestClient(make_archive_app(tmp_path / "archive", token="t"))
    assert client.get("/").status_code == 401
    page = client.get("/", params={"token": "t"})
    assert page.text.count('class="tile"') == 2 and "north/2026-12-15/run" in page.text
    runs = client.get("/api/runs", params={"token": "t"}).json()
    assert [r["run_id"] for r in runs] == ["north/2026-12-15/run", "south/2026-12-15/run"]
    assert client.get("/runs/1/api/run").status_code == 401  # each run's app checks the token too
    assert client.get("/runs/1/api/run", params={"token": "t"}).json()["frames"] == 120
    assert 'q("api/run")' in client.get("/runs/0/", params={"token": "t"}).text  # relative: works mounted
    shutil.copytree(run_dir, tmp_path / "archive" / "east" / "2026-12-15" / "run")  # a camera joins later
    assert client.get("/", params={"token": "t"}).text.count('class="tile"') == 3


@pytest.mark.parametrize(
    "rule, expected",
    [
        ({}, True),
        ({"event_types": ["vehicle_stops"]}, False),
        ({"min_score": 0.95}, False),
        ({"hours": [7, 19]}, True),
        ({"hours": [19, 7]}, False),  # overnight only
        ({"zone_m": [[0, 0], [10, 0], [10, 10], [0, 10]]}, True),
        ({"zone_m": [[50, 50], [60, 50], [60, 60]]}, False),
    ],
)
def test_alert_rules_by_type_score_hours_and_zone(rule, expected):
    from datetime import datetime

    from traffic3d.core.serve.alerts import Rule, matches

    event = {"event_type": "vehicle_collision", "score": 0.9, "track_ids": [1]}
    noon = datetime(2026, 12, 15, 12, 0)
    assert (
        matches(Rule(name="r", webhook="http://127.0.0.1:1/x", **rule), event, noon, [(5.0, 5.0)]) is expected
    )


def test_the_page_in_headless_chromium_shows_the_video_the_map_and_the_events(run_dir, tmp_path):
    """Debian's chromium, driven by Playwright (no browser download); screenshots of the run's
    page and of an archive's tiles are kept in the test's folder."""
    import shutil

    from playwright.sync_api import sync_playwright

    from traffic3d.core.serve.archive_app import make_archive_app

    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    assert browser, "Chromium is missing: apt-get install chromium (.ci/run does)"
    for camera in ("north", "south"):
        shutil.copytree(run_dir, tmp_path / "archive" / camera / "day" / "run")
    port = _free_port()
    server = uvicorn.Server(
        uvicorn.Config(make_archive_app(tmp_path / "archive"), host="127.0.0.1", port=port, log_level="error")
    )
    threading.Thread(target=server.run, daemon=True).start()
    expected = len((run_dir / "events.jsonl").read_text().splitlines())
    try:
        while not server.started:
            time.sleep(0.02)
        with sync_playwright() as p:
            chromium = p.chromium.launch(executable_path=browser, args=["--no-sandbox"])
            page = chromium.new_page(viewport={"width": 1200, "height": 800})
            page.goto(f"http://127.0.0.1:{port}/runs/0/")
            page.wait_for_function(
                f"document.querySelectorAll('#feed li').length >= {expected}", timeout=30_000
            )
            page.wait_for_function("document.getElementById('video').naturalWidth > 0", timeout=30_000)
            page.wait_for_function("document.getElementById('frame').textContent !== '0'", timeout=30_000)
            page.screenshot(path=str(tmp_path / "run-page.png"))
            assert page.locator("#timeline .mark").count() == expected
            page.goto(f"http://127.0.0.1:{port}/")
            page.wait_for_function(
                "[...document.querySelectorAll('.tile img')].every((i) => i.naturalWidth > 0)"
            )
            page.screenshot(path=str(tmp_path / "tiles.png"))
            assert page.locator(".tile").count() == 2
            chromium.close()
    finally:
        server.should_exit = True
    assert (tmp_path / "run-page.png").stat().st_size > 10_000 and (
        tmp_path / "tiles.png"
    ).stat().st_size > 5_000
