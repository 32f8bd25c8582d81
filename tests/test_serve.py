"""`traffic3d serve`: the page and its data over a run, its security, the live event feed, and
webhook alerts against a local receiver."""

import http.server
import json
import threading
import time

import httpx
import pytest
from fastapi.testclient import TestClient

from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.runner import run
from traffic3d.core.serve.alerts import AlertsFile, AlertWatcher
from traffic3d.core.serve.app import make_app
from traffic3d.core.serve.run_view import RunView

from .conftest import chain_config, headless_page, serve_app, write_yaml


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
        page.screenshot(path=str(tmp_path / "run-page.png"))
        assert page.locator("#timeline .mark").count() == expected
        page.goto(f"{url}/")
        page.wait_for_function("[...document.querySelectorAll('.tile img')].every((i) => i.naturalWidth > 0)")
        page.screenshot(path=str(tmp_path / "tiles.png"))
        assert page.locator(".tile").count() == 2
    assert (tmp_path / "run-page.png").stat().st_size > 10_000 and (
        tmp_path / "tiles.png"
    ).stat().st_size > 5_000
