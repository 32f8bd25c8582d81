"""What the browser benchmarks (`bench page`, `bench labeller`) share: a web app served on
127.0.0.1 from a thread of this process, and a page of headless Chromium (the given browser,
Debian's `chromium`, driven by Playwright: no browser download)."""

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import uvicorn

from traffic3d.core.errors import ConfigError

START_S = 20.0  # how long a server may take to accept requests


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def serve_in_thread(app, port: int, thread_name: str) -> uvicorn.Server:
    """Serve `app` on 127.0.0.1:`port` from a daemon thread named `thread_name` (`bench page`
    reads its CPU by that name), once it accepts requests; `server.should_exit = True` stops it."""
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="error"))
    threading.Thread(target=server.run, daemon=True, name=thread_name).start()
    deadline = time.monotonic() + START_S
    while not server.started:
        if time.monotonic() > deadline:
            raise ConfigError(f"the bench's web server did not start on port {port} within {START_S:g} s")
        time.sleep(0.02)
    return server


@contextmanager
def chromium_page(browser: str, width: int, height: int) -> Iterator:
    """A page of headless Chromium with a viewport of width x height, closed afterwards."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise ConfigError(
            "the browser benches need Playwright for Python: pip install -e '.[bench]'"
        ) from None
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=browser, args=["--no-sandbox"])
        try:
            yield chromium.new_page(viewport={"width": width, "height": height})
        finally:
            chromium.close()
