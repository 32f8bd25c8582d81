"""Runs, reruns and resumes: the same config gives the same records by every path."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from traffic3d.core.errors import ConfigError
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.eventlog import read_table
from traffic3d.core.runtime.manifest import RunStatus, read_manifest
from traffic3d.core.runtime.runner import rerun, resume, run
from traffic3d.core.runtime.stages import STAGES
from traffic3d.schemas import FrameMeta

from .conftest import chain_config, write_yaml

LOGS = [("frames", FrameMeta)] + [(s.log, s.record) for s in STAGES]


def logs_of(run_dir) -> dict[str, list[dict]]:
    return {name: read_table(run_dir / f"{name}.arrow", model).to_pylist() for name, model in LOGS}


@pytest.fixture
def full_run(tmp_path, config_file):
    run_dir = tmp_path / "full"
    manifest = run(load_config(config_file), run_dir)
    return run_dir, manifest


def test_a_run_writes_every_log_and_a_complete_manifest(full_run):
    run_dir, manifest = full_run
    logs = logs_of(run_dir)
    assert manifest.status == RunStatus.COMPLETED
    assert len(logs["frames"]) == 120 and manifest.committed_frame == 119
    assert len(logs["detections"]) == 360  # three squares in each frame
    assert {e["event_type"] for e in logs["events"]} == {"dwell", "track_open_at_end"}
    on_disk = read_manifest(run_dir)
    assert on_disk.counts == {name: len(rows) for name, rows in logs.items()}
    assert set(on_disk.stage_hashes) == {"source", "detector", "tracker", "projector", "events"}
    assert on_disk.plugins["tracker"][0].name == "nearest"


@pytest.mark.parametrize("stage", ["tracker", "projector", "events"], ids=lambda s: f"rerun from {s}")
def test_rerun_with_the_same_config_gives_the_same_records(full_run, tmp_path, stage):
    run_dir, _ = full_run
    rerun(run_dir, stage, tmp_path / f"re-{stage}", [])
    assert logs_of(tmp_path / f"re-{stage}") == logs_of(run_dir)


def test_rerun_with_new_settings_equals_a_full_run_with_them(full_run, tmp_path, config_file):
    run_dir, _ = full_run
    overrides = ["events.dwell.frames=40"]
    rerun(run_dir, "events", tmp_path / "re", overrides)
    run(load_config(config_file, overrides), tmp_path / "direct")
    assert logs_of(tmp_path / "re") == logs_of(tmp_path / "direct")
    assert logs_of(tmp_path / "re")["events"] != logs_of(run_dir)["events"]


def test_rerun_refuses_overrides_of_an_upstream_stage(full_run, tmp_path):
    run_dir, _ = full_run
    with pytest.raises(ConfigError, match="change the tracker stage"):
        rerun(run_dir, "projector", tmp_path / "re", ["tracker.nearest.radius_px=3"])


def test_a_second_run_into_the_same_directory_is_refused(full_run, config_file):
    run_dir, _ = full_run
    with pytest.raises(ConfigError, match="already holds a run"):
        run(load_config(config_file), run_dir)


def _cli(*args, **kwargs):
    return subprocess.Popen(
        [sys.executable, "-m", "traffic3d.core.cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def _slow_config(tmp_path, frames=400):
    config = chain_config(tmp_path / "unused", frames=frames)
    config["source"]["delay_s"] = 0.004
    return write_yaml(tmp_path / "slow.yaml", config)


def _wait_for_commit(run_dir, at_least: int, timeout_s: float = 60):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            manifest = json.loads((run_dir / "manifest.json").read_text())
            if (manifest.get("committed_frame") or -1) >= at_least:
                return
        except (FileNotFoundError, json.JSONDecodeError):
            pass
        time.sleep(0.02)
    raise AssertionError(f"{run_dir} committed no frame {at_least} in {timeout_s} s")


def test_after_sigkill_every_batch_is_readable_and_resume_loses_and_repeats_nothing(tmp_path):
    config = _slow_config(tmp_path)
    killed, reference = tmp_path / "killed", tmp_path / "reference"
    process = _cli("run", config, "-o", killed)
    _wait_for_commit(killed, 60)
    process.send_signal(signal.SIGKILL)
    process.wait()
    partial = logs_of(killed)  # every complete batch reads back
    assert 60 < len(partial["frames"]) < 400
    assert read_manifest(killed).status == RunStatus.RUNNING

    resume(killed)
    run(load_config(config), reference)
    assert logs_of(killed) == logs_of(reference)
    frames = [row["frame"] for row in logs_of(killed)["frames"]]
    assert frames == list(range(400))
    assert (killed / "events.jsonl").read_text() == (reference / "events.jsonl").read_text()
    assert read_manifest(killed).status == RunStatus.COMPLETED


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_closes_the_logs_and_exits_non_zero(tmp_path, signum):
    config = _slow_config(tmp_path)
    run_dir = tmp_path / "stopped"
    process = _cli("run", config, "-o", run_dir)
    _wait_for_commit(run_dir, 30)
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + signum
    assert f"interrupted by {signal.Signals(signum).name}" in stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1
    manifest = read_manifest(run_dir)
    assert manifest.status == RunStatus.INTERRUPTED
    assert len(logs_of(run_dir)["frames"]) == manifest.committed_frame + 1

    resume(run_dir)
    run(load_config(config), tmp_path / "reference")
    assert logs_of(run_dir) == logs_of(tmp_path / "reference")


def test_a_completed_run_cannot_be_resumed(full_run):
    run_dir, _ = full_run
    with pytest.raises(ConfigError, match="complete"):
        resume(run_dir)


def test_a_resumed_rerun_equals_the_rerun(full_run, tmp_path):
    run_dir, _ = full_run
    rerun(run_dir, "tracker", tmp_path / "whole", [])
    partial = tmp_path / "partial"
    rerun(run_dir, "tracker", partial, [])
    manifest_path = partial / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest.update(status="interrupted", committed_frame=50)
    manifest_path.write_text(json.dumps(manifest))
    resume(partial)
    assert logs_of(partial) == logs_of(tmp_path / "whole")
    assert os.path.samefile(partial / "detections.arrow", run_dir / "detections.arrow")
