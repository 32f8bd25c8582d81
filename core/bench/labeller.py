"""`traffic3d bench labeller -o OUT`: a camera labelled by clicks in a real browser, timed.

The motorway clip of the shared data, labelled as a new user labels it on the page of
`traffic3d calibrate LINES.yaml --label` (served here, opened in headless Chromium: Debian's
`chromium`, or `--chromium`), twice:
(a) `--auto VIDEO`: its first 30 s tracked, the lines along the road labelled from its traffic;
    the user then sets a level horizon and the focal length from distances, and clicks the
    hand calibration's two facts as distances (two 9 m dash cycles, 18 m, along the road; a
    3.65 m lane across it);
(b) from an empty file: the hand file's three lines along the road clicked too;
(c) a lens: BrnoCompSpeed's `session0_center` still seen through a barrel lens of k1 = -0.25
    (`core/synth/lens_warp.py`; as wide as MEVA's), its authors' labelled lines and distances
    moved through the same lens (as if labelled on it); the user picks the `edge` tool and
    clicks three traced edges that are straight in the world (the three longest that the true
    lens straightens: what a person sees at once as a barrier, a kerb, a lane's edge line);
    reported: the lens found against the true one, the focal length against the same lines
    on the still without the lens, the seconds the edges took to trace.
Each click that completes something is timed from the click to the page's answer (its
overlay redrawn: the page's `window.solved` count), which includes the page's 150 ms wait for
a next click. Reports the clicks and settings to a camera, the answers' latency (median and
max), the focal length and height against the hand calibration (`configs/cameras/
motorway-cctv.yaml`), and the seconds the traffic took. Writes `OUT/labeller.json`.
"""

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from traffic3d.core.bench import add_configs, add_shared, write_result
from traffic3d.core.bench.browser import chromium_page, free_port, serve_in_thread
from traffic3d.core.brnocompspeed.assisted import lines_from_ground_truth
from traffic3d.core.brnocompspeed.files import image_size, read_ground_truth
from traffic3d.core.calibration.from_lines import calibrate
from traffic3d.core.calibration.labelling import LabelSession
from traffic3d.core.calibration.lens_distortion import off_a_line_rms_px
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import read_camera_yaml
from traffic3d.core.serve.labeller_app import make_labeller_app
from traffic3d.core.sources.still import read_frame
from traffic3d.core.synth.lens_warp import through_lens, through_lens_points, without_lens_points
from traffic3d.core.tools.label import label_session

ZOOM = 2  # the page's zoom the clicks are made at (half-pixel clicks)
LENS_CAMERA = "session0_center"
LENS_K1 = -0.25  # in the lens fit's reference normalisation (radii over the image diagonal)
LENS_EDGES = 3
HELP = "a camera labelled by clicks in headless Chromium: clicks to a camera, each answer's latency"


class _Page:
    """The session's page in headless Chromium at ZOOM, each completing action timed from the
    action to the page's answer."""

    def __init__(self, page):
        self.page = page
        self.latencies: list[float] = []
        page.wait_for_function("window.solved >= 1", timeout=60_000)
        page.select_option("#zoom", str(ZOOM))
        self.canvas = page.locator("#canvas")

    def answered(self, act) -> None:
        count = self.page.evaluate("window.solved")
        started = time.perf_counter()
        act()
        self.page.wait_for_function(f"window.solved > {count}", timeout=60_000)
        self.latencies.append(time.perf_counter() - started)

    def click(self, x: float, y: float) -> None:
        self.canvas.click(position={"x": x * ZOOM, "y": y * ZOOM})

    def save(self) -> None:
        self.page.wait_for_function("document.getElementById('message').className === 'ok'", timeout=60_000)
        self.page.click("#save")
        self.page.wait_for_function(
            "document.getElementById('message').textContent.startsWith('saved')", timeout=60_000
        )

    def latency(self) -> dict:
        return {"median": round(statistics.median(self.latencies), 3), "max": round(max(self.latencies), 3)}


def _in_browser(browser: str, session: LabelSession, label) -> _Page:
    """Serve the session, open its page and run `label(page)` on it."""
    port = free_port()
    server = serve_in_thread(make_labeller_app(session), port, "labeller-server")
    try:
        with chromium_page(browser, 1800, 1000) as page:
            page.goto(f"http://127.0.0.1:{port}/")
            labelled = _Page(page)
            label(labelled)
            labelled.save()
    finally:
        server.should_exit = True
    return labelled


def _labelled(browser: str, session: LabelSession, clicks_along: list, distances: list) -> dict:
    """Label the session's file by clicks: `clicks_along` segments, a level horizon, the focal
    length from distances, then `distances` (metres, two points); each answer timed."""

    def label(page: _Page) -> None:
        for x1, y1, x2, y2 in clicks_along:
            page.click(x1, y1)
            page.answered(lambda x=x2, y=y2: page.click(x, y))
        page.answered(lambda: page.page.check("#level"))
        page.answered(lambda: page.page.select_option("#focal_from", "distances"))
        page.page.click("button[data-tool=distances]")
        for metres, (a, b) in distances:
            page.page.fill("#metres", str(metres))
            page.click(*a)
            page.answered(lambda b=b: page.click(*b))

    labelled = _in_browser(browser, session, label)
    camera, _ = read_camera_yaml(session.camera_path)
    return {
        "clicks": 2 * (len(clicks_along) + len(distances)),
        "settings": 2,  # the level horizon, the focal length from distances
        "answers": len(labelled.latencies),
        "answer_latency_s": labelled.latency(),
        "focal_px": round(float(camera.K[0, 0]), 2),
        "camera_height_m": round(float(camera.centre_m[2]), 3),
    }


def _through_lens_lines(raw: dict, width: int, height: int) -> dict:
    """A lines file's segments and distances as they lie in the frame through the lens."""

    def moved(points) -> list:
        return np.round(through_lens_points(np.array(points, float), LENS_K1, width, height), 2).tolist()

    def segment(values: list) -> list:
        return [v for point in moved(np.reshape(values, (2, 2))) for v in point]

    out = {**raw, "along": [segment(s) for s in raw["along"]]}
    out["across"] = [segment(s) for s in raw.get("across", [])]
    out["distances"] = [{**d, "points_px": moved(d["points_px"])} for d in raw["distances"]]
    return out


def _straight_in_the_world(edge: list, width: int, height: int) -> bool:
    """Whether the true lens straightens a traced edge (to 0.5 px rms): the edges a person
    picks as a barrier, a kerb or a lane's edge line."""
    return off_a_line_rms_px(without_lens_points(np.array(edge, float), LENS_K1, width, height)) < 0.5


def _lens(browser: str, shared: Path, work: Path) -> dict:
    """(c): a real still through a barrel lens, its lines labelled, three traced edges clicked."""
    camera_dir = shared / "data" / "brnocompspeed" / LENS_CAMERA
    still = read_frame(camera_dir / "screen.png")
    height, width = still.shape[:2]
    lines = lines_from_ground_truth(read_ground_truth(camera_dir), image_size(camera_dir))
    without_lens, _ = calibrate(lines)
    raw = _through_lens_lines(lines.model_dump(mode="json", exclude_none=True), width, height)
    (work / "lens.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    seen = f"{camera_dir / 'screen.png'} through a lens of k1 {LENS_K1} (core/synth/lens_warp.py)"
    session = LabelSession(
        through_lens(still, LENS_K1), work / "lens.yaml", work / "lens-camera.yaml", seen, 60.0
    )
    started = time.perf_counter()
    edges = session.edges()
    trace_s = time.perf_counter() - started
    picked = [e for e in edges if _straight_in_the_world(e, width, height)][:LENS_EDGES]

    def label(page: _Page) -> None:
        page.page.keyboard.press("e")
        page.page.wait_for_function(
            "document.getElementById('message').textContent.includes('edges traced')", timeout=60_000
        )
        for edge in picked:
            x, y = edge[len(edge) // 2]
            page.answered(lambda x=x, y=y: page.click(x, y))

    labelled = _in_browser(browser, session, label)
    camera, _ = read_camera_yaml(session.camera_path)
    focal = float(camera.K[0, 0])
    k1_reference = float(camera.distortion[0]) * (float(np.hypot(width, height)) / focal) ** 2
    return {
        "still": str(camera_dir / "screen.png"),
        "true_k1_reference": LENS_K1,
        "edges_traced": len(edges),
        "trace_s": round(trace_s, 3),
        "clicks": len(picked),
        "answer_latency_s": labelled.latency(),
        "k1_reference": round(k1_reference, 4),
        "k1_rel_error": round(abs(k1_reference / LENS_K1 - 1), 4),
        "focal_px": round(focal, 1),
        "focal_px_without_lens": round(float(without_lens.K[0, 0]), 1),
        "focal_rel_error": round(abs(focal / without_lens.K[0, 0] - 1), 4),
    }


def bench_labeller(shared: Path, configs: Path, out: Path, browser: str | None = None) -> dict:
    """`traffic3d bench labeller`: the labelling page in headless Chromium, clicked as a user would (the
    motorway clip, and a BrnoCompSpeed still through a lens); the cameras it gives against the hand
    calibrations, and each click's answer time."""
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
        result["lens"] = _lens(browser, shared, work)
    for name, entry in (("auto", auto), ("by_hand", by_hand)):
        entry["focal_rel_error"] = round(abs(entry["focal_px"] / hand.K[0, 0] - 1), 5)
        entry["height_rel_error"] = round(abs(entry["camera_height_m"] / hand.centre_m[2] - 1), 5)
        result[name] = entry
    return write_result(out, "labeller", result)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench labeller`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--chromium", help="the browser (default: chromium on the PATH)")
    add_shared(parser)
    add_configs(parser)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench labeller` with the parsed arguments; returns the exit code."""
    bench_labeller(args.shared, args.configs, args.output, args.chromium)
    return 0
