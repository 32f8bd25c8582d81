"""A URL source over a local HTTP server: frames come, and when the stream ends or drops it is
reopened with backoff and the gap is recorded."""

import cv2
import numpy as np
import pytest

from traffic3d.core.errors import SourceError
from traffic3d.core.sources.capture import LiveCaptureSource, UrlSourceConfig

from .conftest import serve_folder


@pytest.fixture
def stream_url(tmp_path):
    path = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30, (64, 48))
    for i in range(20):
        writer.write(np.full((48, 64, 3), i * 10, np.uint8))
    writer.release()

    with serve_folder(tmp_path) as (base, server):
        yield f"{base}/clip.mp4", server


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
    count = sum(1 for _ in source.frames())
    assert count <= 20


def test_a_url_that_cannot_be_opened_is_named():
    with pytest.raises(SourceError, match=r"url:http://127\.0\.0\.1:9/none\.mp4 cannot be opened"):
        LiveCaptureSource(UrlSourceConfig(kind="url", url="http://127.0.0.1:9/none.mp4"))
