"""A resumed run gives the records of the uninterrupted run, for a stateful detector (a
background model) on a real clip, in one process and with two workers, killed at any frame;
its latency log and percentiles cover both parts; a run killed before any stage wrote a batch
resumes; a file plugin's code is checked before it runs again."""

import json
import shutil

import pyarrow.compute as pc
import pytest

from traffic3d.core.errors import ConfigError
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.eventlog import read_table
from traffic3d.core.runtime.manifest import RunStatus, read_manifest
from traffic3d.core.runtime.runner import resume, run
from traffic3d.schemas import FrameLatency

from .conftest import PLUGINS, chain_config
from .test_runner import LOGS, logs_of


def motorway_config(shared, run_dir, workers=1) -> dict:
    """bgsub and the IoU tracker on the motorway CCTV clip (750 frames of 320x240)."""
    config = chain_config(run_dir)
    config["source"] = {"kind": "video", "path": str(shared / "data/videos/motorway_cctv_320x240.avi")}
    config["detector"] = {
        "plugin": "bgsub",
        "workers": workers,
        "bgsub": {"min_area_px": 80, "warmup_frames": 50},
    }
    config["tracker"] = {"plugin": "iou"}
    config["output"]["batch_frames"] = 16
    return config


def killed_at(run_dir, copy, frame: int):
    """`copy`: `run_dir` as a SIGKILL would have left it with `frame` the last committed one
    (logs may hold batches past it that the manifest did not yet name)."""
    shutil.copytree(run_dir, copy)
    path = copy / "manifest.json"
    manifest = json.loads(path.read_text())
    counts = {}
    for name, model in LOGS:
        table = read_table(copy / f"{name}.arrow", model)
        counts[name] = int(pc.sum(pc.less_equal(table.column("frame"), frame)).as_py() or 0)
    manifest.update(status="running", committed_frame=frame, counts=counts, ended_at=None, runtime={})
    path.write_text(json.dumps(manifest))
    return copy


@pytest.fixture(scope="module")
def motorway_runs(shared, tmp_path_factory):
    root = tmp_path_factory.mktemp("motorway")
    runs = {}
    for workers in (1, 2):
        config = validate_config(motorway_config(shared, root / f"w{workers}", workers), "test", root)
        run(config, root / f"w{workers}", quiet=True)
        runs[workers] = root / f"w{workers}"
    return runs


@pytest.mark.parametrize(("workers", "frame"), [(1, 70), (1, 401), (2, 233)], ids=lambda v: str(v))
def test_a_background_model_resumes_to_the_uninterrupted_records(motorway_runs, tmp_path, workers, frame):
    full = motorway_runs[workers]
    killed = killed_at(full, tmp_path / "killed", frame)
    resume(killed)
    assert read_manifest(killed).status == RunStatus.COMPLETED
    assert logs_of(killed) == logs_of(full)
    assert read_manifest(killed).counts == read_manifest(full).counts


def test_two_workers_resume_in_the_layout_of_the_first_part(motorway_runs, tmp_path):
    killed = killed_at(motorway_runs[2], tmp_path / "killed", 120)
    resume(killed)
    assert read_manifest(killed).runtime["workers"] == 2


def test_a_resume_keeps_the_first_parts_latencies_and_measures_the_rest(tmp_path, config_file):
    from traffic3d.core.runtime.config import load_config

    full = tmp_path / "full"
    run(load_config(config_file), full)
    killed = killed_at(full, tmp_path / "killed", 50)
    first_part = read_table(killed / "latency.arrow", FrameLatency).to_pylist()
    resume(killed)
    latencies = read_table(killed / "latency.arrow", FrameLatency).to_pylist()
    assert [r["frame"] for r in latencies] == list(range(120))
    assert latencies[:51] == first_part[:51]
    runtime = read_manifest(killed).runtime
    assert 0 < runtime["latency_p50_s"] <= runtime["latency_p95_s"] <= runtime["latency_max_s"]


def test_a_run_killed_before_any_batch_resumes(tmp_path):
    config = chain_config(tmp_path / "run", frames=40)
    config["events"] = {"plugins": [str(PLUGINS / "dwell_events.py")], "dwell": {"frames": 1000}}
    loaded = validate_config(config, "test", tmp_path)
    run(loaded, tmp_path / "full")
    killed = killed_at(tmp_path / "full", tmp_path / "killed", -1)
    for name, _ in LOGS:  # as the logs were before their first batch: the schema only
        path = killed / f"{name}.arrow"
        from traffic3d.core.runtime.eventlog import LogWriter

        model = dict(LOGS)[name]
        LogWriter(path, model)
    manifest = json.loads((killed / "manifest.json").read_text())
    manifest.update(committed_frame=None)
    (killed / "manifest.json").write_text(json.dumps(manifest))
    resume(killed)
    assert logs_of(killed) == logs_of(tmp_path / "full")


def test_an_edited_plugin_file_is_refused_before_it_is_imported(tmp_path):
    plugin = tmp_path / "events.py"
    plugin.write_text((PLUGINS / "dwell_events.py").read_text())
    config = chain_config(tmp_path / "run", frames=40)
    config["events"] = {"plugins": [str(plugin)], "dwell": {"frames": 15}}
    run(validate_config(config, "test", tmp_path), tmp_path / "full")
    killed = killed_at(tmp_path / "full", tmp_path / "killed", 20)
    marker = tmp_path / "imported"
    plugin.write_text(plugin.read_text() + f"\nopen({str(marker)!r}, 'w').close()\n")
    with pytest.raises(ConfigError, match=r"events plugin file .*events.py changed since the run started"):
        resume(killed)
    assert not marker.exists()
