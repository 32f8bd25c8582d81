"""A URL source over a local HTTP server: frames come, and when the stream ends or drops it is
reopened with backoff and the gap is recorded."""

import http.server
import threading

import cv2
import numpy as np
import pytest

from traffic3d.core.errors import SourceError
from traffic3d.core.sources.capture import LiveCaptureSource, UrlSourceConfig


@pytest.fixture
def stream_url(tmp_path):
    path = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30, (64, 48))
    for i in range(20):
        writer.write(np.full((48, 64, 3), i * 10, np.uint8))
    writer.release()

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(tmp_path), **k)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/clip.mp4", server
    server.shutdown()


def test_a_dropped_stream_is_reopened_and_the_gap_recorded(stream_url):
    url, _ = stream_url
    source = LiveCaptureSource(UrlSourceConfig(kind="url", url=url, reconnect_for_s=5))
    frames = []
    for meta, _ in source.frames():
        frames.append(meta.frame)
        if len(frames) == 30:
            break
    source.close()
    assert source.gaps and source.gaps[0]["after_frame"] >= 0
    assert frames == sorted(frames) and len(set(frames)) == 30


def test_a_stream_that_stays_away_ends_the_source(stream_url):
    url, server = stream_url
    source = LiveCaptureSource(UrlSourceConfig(kind="url", url=url, reconnect_for_s=1.0, backoff_max_s=0.5))
    server.shutdown()
    server.server_close()
    count = sum(1 for _ in source.frames())
    assert count <= 20


def test_a_url_that_cannot_be_opened_is_named():
    with pytest.raises(SourceError, match=r"url:http://127\.0\.0\.1:9/none\.mp4 cannot be opened"):
        LiveCaptureSource(UrlSourceConfig(kind="url", url="http://127.0.0.1:9/none.mp4"))
