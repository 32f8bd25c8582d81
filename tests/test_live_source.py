"""Live URL sources: a camera that drops is reopened with backoff and each gap recorded, in the
manifest too; a camera that stays away ends the source with a warning; a file served over HTTP
ends at its last frame (no re-reading); opening and reconnecting keep their deadlines."""

import socket
import threading
import time

import cv2
import numpy as np
import pytest

from traffic3d.core.errors import SourceError, Traffic3dWarning
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.runner import run
from traffic3d.core.runtime.stills import kept_frames
from traffic3d.core.sources.capture import LiveCaptureSource, UrlSourceConfig

from .conftest import chain_config, serve_folder, serve_mjpeg


def test_a_dropped_camera_is_reopened_and_the_gap_recorded_then_its_loss_warned():
    with serve_mjpeg([25, 25]) as url:
        source = LiveCaptureSource(
            UrlSourceConfig(kind="url", url=url, reconnect_for_s=1.5, backoff_max_s=0.5)
        )
        with pytest.warns(Traffic3dWarning, match="did not come back within 1.5 s"):
            frames = [meta.frame for meta, _ in source.frames()]
        source.close()
    assert 40 <= len(frames) <= 50 and frames == sorted(set(frames))
    reopened, lost = source.gaps
    assert reopened["reopened"] and reopened["after_frame"] >= 0 and reopened["reconnects"] >= 1
    assert not lost["reopened"] and lost["after_frame"] == frames[-1]


def test_a_live_source_with_seconds_ends_that_long_after_it_opened():
    """A camera at 30 frames/s that would stream for 10 s, read for 1 s: a second of frames."""
    with serve_mjpeg([300]) as url:
        source = LiveCaptureSource(UrlSourceConfig(kind="url", url=url, seconds=1.0))
        started = time.monotonic()
        metas = [meta for meta, _ in source.frames()]
        elapsed = time.monotonic() - started
        source.close()
    assert metas and metas[-1].timestamp_s < 1.0 <= elapsed + 0.2
    assert 10 <= len(metas) <= 40  # about 30 (the server paces its frames, the machine is shared)


def test_gaps_reach_the_manifest_of_a_one_process_run(tmp_path):
    with serve_mjpeg([20, 20]) as url:
        config = chain_config(tmp_path / "run")
        config["source"] = {"kind": "url", "url": url, "reconnect_for_s": 1.0, "backoff_max_s": 0.5}
        with pytest.warns(Traffic3dWarning):
            run(validate_config(config, "test", tmp_path), tmp_path / "run", quiet=True)
    runtime = read_manifest(tmp_path / "run").runtime
    assert runtime["stream_gap_count"] == 2 and runtime["stream_gaps"][0]["reopened"]
    assert kept_frames(tmp_path / "run")  # a stream cannot be read again: its page draws these


def test_a_file_served_over_http_ends_at_its_last_frame(tmp_path):
    path = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 30, (64, 48))
    for i in range(20):
        writer.write(np.full((48, 64, 3), i * 10, np.uint8))
    writer.release()
    with serve_folder(tmp_path) as (base, _):
        source = LiveCaptureSource(UrlSourceConfig(kind="url", url=f"{base}/clip.mp4", reconnect_for_s=5))
        count = sum(1 for _ in source.frames())
        source.close()
    assert count == 20 and source.gaps == []


@pytest.fixture
def silent_server():
    """A server that accepts connections and never answers."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(8)
    held = []

    def accept():
        while True:
            try:
                held.append(listener.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    yield f"http://127.0.0.1:{listener.getsockname()[1]}/camera.mjpg"
    listener.close()


def test_opening_a_silent_server_gives_up_after_the_timeout(silent_server):
    started = time.monotonic()
    with pytest.raises(SourceError, match="cannot be opened"):
        LiveCaptureSource(UrlSourceConfig(kind="url", url=silent_server, timeout_s=1.0))
    assert time.monotonic() - started < 5.0  # FFmpeg's own default would be 30 s


def test_reconnecting_to_a_silent_server_keeps_the_deadline(silent_server):
    with serve_mjpeg([10]) as url:
        source = LiveCaptureSource(
            UrlSourceConfig(kind="url", url=url, reconnect_for_s=2.0, timeout_s=10.0, backoff_max_s=0.5)
        )
    source.target = silent_server  # the camera's address now answers nothing
    started = time.monotonic()
    with pytest.warns(Traffic3dWarning):
        for _ in source.frames():
            started = time.monotonic()
    assert time.monotonic() - started < 2.0 + 1.5


def test_a_url_that_cannot_be_opened_is_named():
    with pytest.raises(SourceError, match=r"url:http://127\.0\.0\.1:9/none\.mp4 cannot be opened"):
        LiveCaptureSource(UrlSourceConfig(kind="url", url="http://127.0.0.1:9/none.mp4"))


def test_an_avi_over_http_whose_index_counts_two_frames_more_ends_without_a_replay(shared):
    """The motorway clip's index says 750 frames, 748 decode: its end, not a drop to reopen
    (which would replay it from the start)."""
    with serve_folder(shared / "data" / "videos") as (base, _):
        url = f"{base}/motorway_cctv_320x240.avi"
        source = LiveCaptureSource(UrlSourceConfig(kind="url", url=url, reconnect_for_s=5))
        count = sum(1 for _ in source.frames())
        source.close()
    assert 745 <= count <= 750 and source.gaps == []
