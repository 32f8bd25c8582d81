"""Shared fixtures: where ../shared is, run configs over the test plugins, local HTTP servers
(a folder, a live camera, a web app), and a headless Chromium."""

import http.server
import os
import threading
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from hypothesis import settings

# shared machines are noisy: a property test is judged on its answers, never on its speed
settings.register_profile("traffic3d", deadline=None)
settings.load_profile("traffic3d")

REPO = Path(__file__).resolve().parents[1]
PLUGINS = Path(__file__).resolve().parent / "plugins"


def shared_dir() -> Path:
    """../shared beside the checkout, or $TRAFFIC3D_SHARED; missing it is an error, not a skip."""
    path = Path(os.environ.get("TRAFFIC3D_SHARED", REPO.parent / "shared"))
    if not (path / "README.md").is_file():
        raise RuntimeError(f"the shared data folder is missing at {path}; set TRAFFIC3D_SHARED")
    return path


@pytest.fixture(scope="session")
def shared() -> Path:
    return shared_dir()


def chain_config(run_dir: Path, frames: int = 120, **stage_overrides) -> dict:
    """A config of the test plugins over the synthetic pattern source."""
    config = {
        "source": {"kind": "synthetic", "frames": frames, "width_px": 160, "height_px": 120, "objects": 3},
        "detector": {"plugin": str(PLUGINS / "bright_blobs.py")},
        "tracker": {"plugin": str(PLUGINS / "nearest_tracker.py")},
        "projector": {"plugin": str(PLUGINS / "pixel_scale_projector.py")},
        "events": {"plugins": [str(PLUGINS / "dwell_events.py")], "dwell": {"frames": 15}},
        "output": {"dir": str(run_dir), "batch_frames": 8},
    }
    config.update(stage_overrides)
    return config


def write_yaml(path: Path, data: object) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def config_file(tmp_path: Path) -> Path:
    return write_yaml(tmp_path / "run.yaml", chain_config(tmp_path / "run"))


@contextmanager
def serve_folder(folder: Path):
    """An HTTP server on 127.0.0.1 serving a folder; yields (base URL, server)."""

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(folder), **k)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}", server
    finally:
        server.shutdown()
        server.server_close()


@contextmanager
def serve_app(app):
    """A web app (ASGI) served by uvicorn on a free port of 127.0.0.1 in a thread; yields its
    base URL once it accepts requests."""
    from traffic3d.core.bench.browser import free_port, serve_in_thread

    port = free_port()
    server = serve_in_thread(app, port, "test-server")
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True


@contextmanager
def headless_page(width: int, height: int):
    """A page of Debian's chromium, driven by Playwright (no browser download); missing, it is
    an error, not a skip."""
    import shutil

    from traffic3d.core.bench.browser import chromium_page

    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    assert browser, "Chromium is missing: apt-get install chromium (.ci/run does)"
    with chromium_page(browser, width, height) as page:
        yield page


@contextmanager
def serve_mjpeg(connections: list[int], fps: float = 30.0):
    """A live MJPEG camera over HTTP on 127.0.0.1: the k-th connection gets `connections[k]`
    frames and is then cut (a network drop); once the list is used up, every request is
    refused with 503 (the camera stays away). Yields the stream's URL."""
    import time

    import cv2
    import numpy as np

    served = {"count": 0}
    lock = threading.Lock()

    class Camera(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args):
            pass

        def do_GET(self):
            with lock:
                k = served["count"]
                served["count"] += 1
            if k >= len(connections):
                self.send_error(503)
                return
            self.send_response(200)
            self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
            self.end_headers()
            for i in range(connections[k]):
                _, jpeg = cv2.imencode(".jpg", np.full((48, 64, 3), (i * 7) % 250, np.uint8))
                data = jpeg.tobytes()
                head = b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % len(data)
                try:
                    self.wfile.write(head + data + b"\r\n")
                    self.wfile.flush()
                except OSError:
                    return
                time.sleep(1 / fps)

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Camera)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/camera.mjpg"
    finally:
        server.shutdown()
        server.server_close()
