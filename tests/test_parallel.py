"""Frame-parallel detection: the same records as one process, in frame order; a crashed worker
is replaced and its frame retried; a live source that falls behind drops and counts frames."""

import numpy as np

from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.parallel import ParallelDetector
from traffic3d.core.runtime.process_tree import alive, descendants, shared_memory_segments
from traffic3d.core.runtime.runner import run
from traffic3d.schemas import FrameMeta

from .conftest import PLUGINS, chain_config
from .test_runner import logs_of


def _run(tmp_path, name, workers, detector=None):
    config = chain_config(tmp_path / name, frames=90)
    config["detector"] = detector or {"plugin": str(PLUGINS / "bright_blobs.py")}
    config["detector"]["workers"] = workers
    run(validate_config(config, "test", tmp_path), tmp_path / name)
    return tmp_path / name


def test_two_workers_give_the_records_of_one_process_in_frame_order(tmp_path):
    one = logs_of(_run(tmp_path, "one", 1))
    two = logs_of(_run(tmp_path, "two", 2))
    assert one == two
    assert [r["frame"] for r in two["frames"]] == list(range(90))


def test_a_worker_that_dies_is_replaced_and_its_frame_retried(tmp_path):
    detector = {
        "plugin": str(PLUGINS / "crashing_blobs.py"),
        "crashing_blobs": {"crash_at": 40, "marker": str(tmp_path / "crash-marker")},
    }
    crashed = _run(tmp_path, "crashed", 2, detector)
    runtime = read_manifest(crashed).runtime
    assert (
        runtime["worker_restarts"] == 1 and runtime["retried_frames"] >= 1 and runtime["failed_frames"] == 0
    )
    clean = logs_of(_run(tmp_path, "clean", 1))
    assert logs_of(crashed)["detections"] == clean["detections"]


def test_a_live_source_that_falls_behind_drops_frames_and_counts_them(tmp_path):
    detector = ParallelDetector(
        str(PLUGINS / "crashing_blobs.py"),
        tmp_path,
        {"delay_s": 0.05},
        StreamInfo("live", 30, 64, 48),
        workers=1,
        live=True,
        slots=2,
    )

    def frames():
        for i in range(60):
            yield (
                FrameMeta(frame=i, source="live", timestamp_s=i / 30, width_px=64, height_px=48),
                np.zeros((48, 64, 3), np.uint8),
            )

    out = [meta.frame for meta, _ in detector.run(frames())]
    assert detector.stats.dropped_frames > 0
    assert len(out) + detector.stats.dropped_frames == 60
    assert out == sorted(out)


def test_ctrl_c_to_the_process_group_stops_a_parallel_run_cleanly(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from .conftest import write_yaml

    config = chain_config(tmp_path / "run", frames=2000)
    config["source"]["delay_s"] = 0.005
    config["detector"]["workers"] = 2
    path = write_yaml(tmp_path / "run.yaml", config)
    process = subprocess.Popen(
        [sys.executable, "-m", "traffic3d.core.cli", "run", str(path)],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (tmp_path / "run" / "manifest.json").exists():
        time.sleep(0.1)
    time.sleep(2.0)
    os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C does: every process of the group
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted by SIGINT" in stderr
    manifest = read_manifest(tmp_path / "run")
    assert manifest.status.value == "interrupted"
    assert len(logs_of(tmp_path / "run")["frames"]) == manifest.committed_frame + 1


def test_after_sigkill_of_a_parallel_run_no_worker_nor_shared_memory_is_left(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    from .conftest import write_yaml

    config = chain_config(tmp_path / "run", frames=5000)
    config["source"]["delay_s"] = 0.005
    config["detector"]["workers"] = 2
    path = write_yaml(tmp_path / "run.yaml", config)

    segments_before = shared_memory_segments()
    process = subprocess.Popen(
        [sys.executable, "-m", "traffic3d.core.cli", "run", str(path)],
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    children: set[int] = set()
    while time.monotonic() < deadline and len(children) < 3:  # two workers and the resource tracker
        children = descendants(process.pid)
        time.sleep(0.1)
    time.sleep(1.0)
    children = descendants(process.pid)
    assert len(children) >= 2
    process.send_signal(signal.SIGKILL)
    process.wait()
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and any(alive(c) for c in children):
        time.sleep(0.1)
    assert not [c for c in children if alive(c)], "processes outlived the killed run"
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and shared_memory_segments() - segments_before:
        time.sleep(0.1)
    assert shared_memory_segments() - segments_before == set()
