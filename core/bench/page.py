"""`traffic3d bench page -o OUT`: the operator's page in a real browser, its latency, its cost.

The synthetic intersection (640x360) is run as the demo runs it, then:
(a) the finished run is served and opened in headless Chromium (Debian's `chromium`, found on
    the PATH or given with `--chromium`): a screenshot is kept (`OUT/page.png`) and the page's
    DOM after it has run is read back, counting the events its feed shows against the run's;
(b) the same chain is run again *while* it is served, with a client doing what the page does
    (the run, a frame and the bird's-eye data five times a second, and the event stream):
    each event's latency from its line in events.jsonl to its arrival on the stream; the
    browser itself (which runs on the operator's machine, not the server's) opens the page at
    the end (`OUT/page-live.png`);
(c) the CPU of the chain (a child process: `traffic3d serve CONFIG` runs it as `traffic3d run`
    in a process of its own) alone and while served, and the CPU of the server's own threads
    (uvicorn's loop and its worker threads, read from /proc): the server's cost as a share of
    the chain's, in cores, and the chain's frames/s in each. The page-like client and the
    watcher that times the events.jsonl lines run in processes of their own, so their work is
    not counted. The chain runs flat out on a file (about 10x real time), so the page polls at
    5 frames/s against a chain that makes 100-200: the share is the cost of serving a stream
    ten times faster than a camera.
Writes `OUT/page.json`.
"""

import argparse
import contextlib
import multiprocessing
import os
import resource
import shutil
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import uvicorn
import yaml

from traffic3d.core.bench import write_result
from traffic3d.core.bench.browser import chromium_page, serve_in_thread
from traffic3d.core.errors import ConfigError
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.runner import run
from traffic3d.core.serve.app import make_app
from traffic3d.core.serve.archive_app import make_archive_app
from traffic3d.core.serve.run_view import RunView
from traffic3d.core.serve.server import start_run_process
from traffic3d.core.synth.world import synthesize
from traffic3d.core.tools.demo import demo_config

SIZE = (640, 360)


SERVER_THREADS = {"page-server", "AnyIO worker thread"}


def _serve(run_dir: Path, port: int) -> uvicorn.Server:
    return serve_in_thread(make_app(RunView(run_dir)), port, "page-server")


def _browse(browser: str, url: str, screenshot: Path, events: int, timeout_s: float = 60.0) -> dict:
    """Open the page in headless Chromium (through Playwright, pointed at the given browser: no
    browser download), wait until its feed shows `events` events or the time is up, keep a
    screenshot, and say what the page shows."""
    with chromium_page(browser, 1400, 900) as page:
        from playwright.sync_api import TimeoutError as PlaywrightTimeout

        opened = time.perf_counter()
        page.goto(url)
        with contextlib.suppress(PlaywrightTimeout):  # fewer shown is what it reports, not an error
            page.wait_for_function(
                f"document.querySelectorAll('#feed li').length >= {events}", timeout=timeout_s * 1000
            )
        page.wait_for_function("document.getElementById('video').naturalWidth > 0", timeout=timeout_s * 1000)
        seconds_to_show = round(time.perf_counter() - opened, 2)
        # as an operator would: click the latest collision (else the latest event) to see it
        clicked = page.locator("#feed li.collision").first
        if not clicked.count():
            clicked = page.locator("#feed li").first
        at = clicked.get_attribute("data-frame")  # its thumbnail's frame, the middle of the event
        clicked.click()
        page.wait_for_function(
            f"document.getElementById('frame').textContent === '{at}'", timeout=timeout_s * 1000
        )
        page.wait_for_timeout(500)
        page.screenshot(path=str(screenshot))
        bev = page.locator("#bev")
        shown = {
            "events_on_page": page.locator("#feed li").count(),
            "marks_on_timeline": page.locator("#timeline .mark").count(),
            "video_frame_shown": True,  # waited for above
            "clicked_event": clicked.get_attribute("data-type"),
            "clicked_event_frame": int(at) if at else None,
            "birds_eye_vehicles_there": int(bev.get_attribute("data-vehicles") or 0),
            "birds_eye_conflicts_there": int(bev.get_attribute("data-conflicts") or 0),
            "seconds_to_show": seconds_to_show,
            "screenshot": str(screenshot),
        }
    return shown


def _tiles(browser: str, out: Path, port: int) -> dict:
    """The runs of this bench as an archive: one page, a tile per run."""
    server = serve_in_thread(make_archive_app(out), port, "tiles-server")
    try:
        with chromium_page(browser, 1400, 700) as page:
            page.goto(f"http://127.0.0.1:{port}/")
            page.wait_for_function(
                "[...document.querySelectorAll('.tile img')].every((i) => i.naturalWidth > 0)", timeout=60_000
            )
            page.screenshot(path=str(out / "page-tiles.png"))
            return {"tiles": page.locator(".tile").count(), "screenshot": str(out / "page-tiles.png")}
    finally:
        server.should_exit = True


def _line_times(path: Path, stop, seen) -> None:
    """When each line of events.jsonl appeared (its size polled every millisecond; run in a
    process of its own, so that its polling is not counted as the server's)."""
    count, size = 0, 0
    while not stop.is_set():
        with contextlib.suppress(FileNotFoundError):
            if path.stat().st_size != size:
                data = path.read_bytes()
                now = time.monotonic()
                size, lines = len(data), data.count(b"\n")
                for k in range(count, lines):
                    seen[k] = now
                count = lines
        time.sleep(0.001)


def _thread_cpu_s(names: set[str]) -> dict[str, float] | None:
    """CPU seconds of each of this process's live threads whose Python name is one of `names`,
    by thread id (Linux /proc; None elsewhere)."""
    by_id = {str(t.native_id): t.name for t in threading.enumerate()}
    ticks, out = os.sysconf("SC_CLK_TCK"), {}
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return None
    for tid in tasks:
        if by_id.get(tid) not in names:
            continue
        with contextlib.suppress(OSError):
            stat = Path(f"/proc/self/task/{tid}/stat").read_text()
            fields = stat[stat.rindex(")") + 2 :].split()
            out[tid] = (int(fields[11]) + int(fields[12])) / ticks
    return out


def _page_client(base: str, stop: threading.Event, received: list) -> None:
    """What the page does: poll the run, a frame and the ground five times a second; stream events."""

    def stream():
        with httpx.Client(timeout=None) as client, client.stream("GET", base + "/api/events/stream") as s:
            for line in s.iter_lines():
                if stop.is_set():
                    return
                if line.startswith("data: "):
                    received.append(time.monotonic())

    threading.Thread(target=stream, daemon=True).start()
    with httpx.Client(timeout=10) as client:
        while not stop.is_set():
            info = client.get(base + "/api/run").json()
            frame = max(0, info.get("committed_frame") or 0)
            client.get(f"{base}/api/frame/{frame}.jpg")
            client.get(f"{base}/api/ground/{frame}")
            time.sleep(0.2)


def _chain_process(world: Path, out: Path, name: str) -> tuple[subprocess.Popen, Path]:
    """The demo's chain as `traffic3d run` in a process of its own."""
    run_dir = out / name
    config = out / f"{name}.yaml"
    config.write_text(yaml.safe_dump(demo_config(world, run_dir)))
    if run_dir.exists():
        shutil.rmtree(run_dir)
    command = [sys.executable, "-m", "traffic3d.core.cli", "run", str(config), "-q", "--force"]
    return subprocess.Popen(command, stdout=subprocess.DEVNULL), run_dir


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def bench_page(out: Path, browser: str | None = None, port: int = 8765) -> dict:
    """`traffic3d bench page`: the operator's page in headless Chromium over the demo's run, finished and live
    (events shown, their latency), over an archive, and the server's CPU against the chain's."""
    browser = browser or shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        raise ConfigError("bench page needs Chromium: apt-get install chromium (or --chromium PATH)")
    out = out.resolve()
    world, first = out / "world", out / "run"
    synthesize("intersection", world, SIZE)
    run(validate_config(demo_config(world, first), "bench page", out), first, force=True, quiet=True)
    events = len((first / "events.jsonl").read_text().splitlines())
    server = _serve(first, port)
    try:
        shown = _browse(browser, f"http://127.0.0.1:{port}/", out / "page.png", events)
    finally:
        server.should_exit = True
    # (c) the chain alone, as `traffic3d run` in a process of its own, warm
    cpu = _children_cpu_s()
    chain, alone_dir = _chain_process(world, out, "alone")
    chain.wait()
    alone_cpu_s = _children_cpu_s() - cpu
    alone = RunView(alone_dir).manifest
    # (b) live: the chain as `traffic3d serve CONFIG` runs it (its own process), served from this
    # one; a page-like client and the line watcher in processes of their own
    live_dir = out / "live"
    (out / "live.yaml").write_text(yaml.safe_dump(demo_config(world, live_dir)))
    if live_dir.exists():
        shutil.rmtree(live_dir)
    context = multiprocessing.get_context("spawn")
    manager = context.Manager()
    shared_received, shared_appeared, stop = manager.list(), manager.dict(), manager.Event()
    watcher = context.Process(target=_line_times, args=(live_dir / "events.jsonl", stop, shared_appeared))
    watcher.start()
    threads_before = _thread_cpu_s(SERVER_THREADS) or {}  # the first page's pool may still be alive
    cpu = _children_cpu_s()
    run_dir, chain = start_run_process(out / "live.yaml", force=True)
    server = _serve(run_dir, port + 1)
    client = context.Process(
        target=_page_client, args=(f"http://127.0.0.1:{port + 1}", stop, shared_received)
    )
    client.start()
    chain.wait()
    live_cpu_s = _children_cpu_s() - cpu
    time.sleep(1.0)  # the last events reach the stream
    threads_after = _thread_cpu_s(SERVER_THREADS)
    server_cpu_s = (
        None
        if threads_after is None
        else sum(v - threads_before.get(tid, 0.0) for tid, v in threads_after.items())
    )
    stop.set()
    client.join(timeout=10)
    watcher.join(timeout=10)
    received, appeared = list(shared_received), dict(shared_appeared)
    live_page = _browse(browser, f"http://127.0.0.1:{port + 1}/", out / "page-live.png", 3)
    server.should_exit = True
    tiles = _tiles(browser, out, port + 2)
    live = RunView(run_dir).manifest
    latencies = [received[k] - appeared[k] for k in range(min(len(received), len(appeared)))]
    result = {
        "browser": browser,
        "finished_run": {"events_in_run": events, **shown},
        "live": {
            "events": len(appeared),
            "events_streamed": len(received),
            "latency_s_median": round(statistics.median(latencies), 4) if latencies else None,
            "latency_s_max": round(max(latencies), 4) if latencies else None,
            "page": live_page,
        },
        "tiles": tiles,
        "chain_fps_alone": round(alone.frames / alone.seconds, 1),
        "chain_fps_while_served": round(live.frames / live.seconds, 1),
        "chain_cpu_s_alone": round(alone_cpu_s, 2),
        "chain_cpu_s_while_served": round(live_cpu_s, 2),
        "chain_cpu_change_while_served": round(live_cpu_s / alone_cpu_s - 1.0, 3),
        "server_cpu_s": None if server_cpu_s is None else round(server_cpu_s, 2),
        "server_cpu_share_of_the_chain": None
        if server_cpu_s is None
        else round(server_cpu_s / alone_cpu_s, 3),
        "server_cores_busy": None if server_cpu_s is None else round(server_cpu_s / (live.seconds + 1.0), 3),
    }
    return write_result(out, "page", result)


HELP = "the operator's page in headless Chromium: events shown, event latency, the server's cost"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench page`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--chromium", help="the browser (default: chromium on the PATH)")


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench page` with the parsed arguments; returns the exit code."""
    bench_page(args.output, args.chromium)
    return 0
