"""`traffic3d bench labeller -o OUT`: a camera labelled by clicks in a real browser, timed.

The motorway clip of the shared data, labelled as a new user labels it on the page of
`traffic3d calibrate LINES.yaml --label` (served here, opened in headless Chromium: Debian's
`chromium`, or `--chromium`), twice:
(a) `--auto VIDEO`: its first 30 s tracked, the lines along the road labelled from its traffic;
    the user then sets a level horizon and the focal length from distances, and clicks the
    hand calibration's two facts as distances (two 9 m dash cycles, 18 m, along the road; a
    3.65 m lane across it);
(b) from an empty file: the hand file's three lines along the road clicked too.
Each click that completes something is timed from the click to the page's answer (its
overlay redrawn: the page's `window.solved` count), which includes the page's 150 ms wait for
a next click. Reports the clicks and settings to a camera, the answers' latency (median and
max), the focal length and height against the hand calibration (`configs/cameras/
motorway-cctv.yaml`), and the seconds the traffic took. Writes `OUT/labeller.json`.
"""

import argparse
import shutil
import socket
import statistics
import tempfile
import threading
import time
from pathlib import Path

import uvicorn
import yaml

from traffic3d.core.bench import add_configs, add_shared, write_result
from traffic3d.core.calibration.labelling import LabelSession
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import read_camera_yaml
from traffic3d.core.serve.labeller_app import make_labeller_app
from traffic3d.core.sources.still import read_frame
from traffic3d.core.tools.label import label_session

ZOOM = 2  # the page's zoom the clicks are made at (half-pixel clicks)
HELP = "a camera labelled by clicks in headless Chromium: clicks to a camera, each answer's latency"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _labelled(browser: str, session: LabelSession, clicks_along: list, distances: list) -> dict:
    """Label the session's file by clicks: `clicks_along` segments, a level horizon, the focal
    length from distances, then `distances` (metres, two points); each answer timed."""
    from playwright.sync_api import sync_playwright

    port = _free_port()
    server = uvicorn.Server(
        uvicorn.Config(make_labeller_app(session), host="127.0.0.1", port=port, log_level="error")
    )
    threading.Thread(target=server.run, daemon=True, name="labeller-server").start()
    while not server.started:
        time.sleep(0.02)
    latencies: list[float] = []
    actions = 0
    try:
        with sync_playwright() as p:
            chromium = p.chromium.launch(executable_path=browser, args=["--no-sandbox"])
            page = chromium.new_page(viewport={"width": 1800, "height": 1000})
            page.goto(f"http://127.0.0.1:{port}/")
            page.wait_for_function("window.solved >= 1", timeout=60_000)
            page.select_option("#zoom", str(ZOOM))
            canvas = page.locator("#canvas")

            def answered(act) -> None:
                nonlocal actions
                count = page.evaluate("window.solved")
                started = time.perf_counter()
                act()
                page.wait_for_function(f"window.solved > {count}", timeout=60_000)
                latencies.append(time.perf_counter() - started)
                actions += 1

            def click(x: float, y: float) -> None:
                canvas.click(position={"x": x * ZOOM, "y": y * ZOOM})

            for x1, y1, x2, y2 in clicks_along:
                click(x1, y1)
                answered(lambda x=x2, y=y2: click(x, y))
            answered(lambda: page.check("#level"))
            answered(lambda: page.select_option("#focal_from", "distances"))
            page.click("button[data-tool=distances]")
            for metres, (a, b) in distances:
                page.fill("#metres", str(metres))
                click(*a)
                answered(lambda b=b: click(*b))
            page.wait_for_function("document.getElementById('message').className === 'ok'", timeout=60_000)
            page.click("#save")
            page.wait_for_function(
                "document.getElementById('message').textContent.startsWith('saved')", timeout=60_000
            )
            chromium.close()
    finally:
        server.should_exit = True
    camera, _ = read_camera_yaml(session.camera_path)
    clicks = 2 * (len(clicks_along) + len(distances))
    return {
        "clicks": clicks,
        "settings": 2,  # the level horizon, the focal length from distances
        "answers": actions,
        "answer_latency_s": {
            "median": round(statistics.median(latencies), 3),
            "max": round(max(latencies), 3),
        },
        "focal_px": round(float(camera.K[0, 0]), 2),
        "camera_height_m": round(float(camera.centre_m[2]), 3),
    }


def bench_labeller(shared: Path, configs: Path, out: Path, browser: str | None = None) -> dict:
    browser = browser or shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        raise ConfigError("bench labeller needs Chromium: apt-get install chromium, or --chromium PATH")
    video = shared / "data" / "videos" / "motorway_cctv_320x240.avi"
    hand_lines = yaml.safe_load((configs / "cameras" / "motorway-cctv-lines.yaml").read_text())
    hand, _ = read_camera_yaml(configs / "cameras" / "motorway-cctv.yaml")
    distances = [
        (18.0, hand_lines["scale"]["points_px"]),
        (3.65, hand_lines["across_distance"]["points_px"]),
    ]
    result: dict = {"video": str(video), "hand_focal_px": round(float(hand.K[0, 0]), 2)}
    result["hand_camera_height_m"] = round(float(hand.centre_m[2]), 3)
    with tempfile.TemporaryDirectory(prefix="traffic3d-bench-labeller-") as folder:
        work = Path(folder)
        started = time.perf_counter()
        traffic = label_session(work / "auto.yaml", work / "auto-camera.yaml", None, 0, 60.0, traffic=video)
        traffic_s = time.perf_counter() - started
        auto = _labelled(browser, traffic, [], distances)
        auto["traffic_s"] = round(traffic_s, 2)
        auto["along_from_traffic"] = len(traffic.initial["along"])
        frame = read_frame(video, 0)
        empty = LabelSession(frame, work / "hand.yaml", work / "hand-camera.yaml", str(video), 60.0)
        by_hand = _labelled(browser, empty, hand_lines["along"], distances)
    for name, entry in (("auto", auto), ("by_hand", by_hand)):
        entry["focal_rel_error"] = round(abs(entry["focal_px"] / hand.K[0, 0] - 1), 5)
        entry["height_rel_error"] = round(abs(entry["camera_height_m"] / hand.centre_m[2] - 1), 5)
        result[name] = entry
    return write_result(out, "labeller", result)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--chromium", help="the browser (default: chromium on the PATH)")
    add_shared(parser)
    add_configs(parser)


def main(args: argparse.Namespace) -> int:
    bench_labeller(args.shared, args.configs, args.output, args.chromium)
    return 0
