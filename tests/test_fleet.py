"""`traffic3d fleet`: cameras as Ray actors; an actor killed mid-run is restarted and its run
resumes to the logs an uninterrupted run writes; the fleet file's one-line errors."""

import json
import shutil
import time

import pytest
import ray

from traffic3d.core.errors import ConfigError
from traffic3d.core.fleet.fleet_file import read_fleet
from traffic3d.core.fleet.runner import start_fleet
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.eventlog import read_table
from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.runner import run
from traffic3d.core.runtime.stages import FRAME_RECORD, FRAMES_LOG, STAGES

from .conftest import chain_config, write_yaml

LOGS = {FRAMES_LOG: FRAME_RECORD, **{s.log: s.record for s in STAGES}}


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray for the module's fleets (they join it rather than start their own)."""
    ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR", log_to_driver=False)
    yield ray
    ray.shutdown()


def _wait_for_frames(run_dir, frames, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            manifest = read_manifest(run_dir)
            if (manifest.committed_frame or -1) >= frames:
                return manifest
        except Exception:
            pass
        time.sleep(0.02)
    raise AssertionError(f"{run_dir} never reached frame {frames}")


def test_a_killed_camera_actor_is_restarted_and_its_run_resumes_to_the_uninterrupted_logs(
    tmp_path, local_ray
):
    base = write_yaml(tmp_path / "base.yaml", chain_config(tmp_path / "unused", frames=4000))
    fleet_path = write_yaml(
        tmp_path / "fleet.yaml",
        {
            "archive": str(tmp_path / "archive"),
            "base": str(base),
            "cameras": [{"name": "north"}, {"name": "south", "set": ["source.frames=500"]}],
            "engine": {"local_cpus": 2, "max_restarts": 2},
        },
    )
    fleet = start_fleet(fleet_path)
    seen = _wait_for_frames(fleet.run_dirs["north"], 300)
    assert seen.status == "running"
    ray.kill(fleet.actors["north"], no_restart=False)
    result = fleet.wait(quiet=True)
    north = result["cameras"]["north"]
    assert north["status"] == "completed" and north["frames"] == 4000, north
    assert result["cameras"]["south"]["frames"] == 500
    reference = tmp_path / "reference"
    run(load_config(base, [f"output.dir={reference}"]), reference, quiet=True)
    for name, model in LOGS.items():
        ours = read_table(fleet.run_dirs["north"] / f"{name}.arrow", model)
        theirs = read_table(reference / f"{name}.arrow", model)
        assert ours.num_rows == theirs.num_rows and ours.equals(theirs), name
    assert (tmp_path / "archive" / "fleet.json").is_file()


@pytest.mark.parametrize(
    "fleet, message",
    [
        ({"archive": "a", "cameras": [{"name": "x"}]}, "a camera without its own config needs a base config"),
        ({"archive": "a", "base": "base.yaml", "cameras": [{"name": "no/slash"}]}, "camera name 'no/slash'"),
        (
            {"archive": "a", "base": "base.yaml", "cameras": [{"name": "x"}, {"name": "x"}]},
            "camera 'x' is named twice",
        ),
        ({"archive": "a", "base": "base.yaml", "inputs": ["*.nothing"]}, "matches no file"),
        ({"archive": "a", "base": "base.yaml"}, "no camera"),
        (
            {"archive": "a", "base": "base.yaml", "cameras": [], "engine": {"gpus": 1}},
            "engine.gpus: Extra inputs",
        ),
    ],
)
def test_a_bad_fleet_file_is_one_line_naming_it(tmp_path, fleet, message):
    write_yaml(tmp_path / "base.yaml", chain_config(tmp_path / "run"))
    path = write_yaml(tmp_path / "fleet.yaml", fleet)
    with pytest.raises(ConfigError, match=message):
        read_fleet(path)


def test_run_over_many_inputs_then_rerun_the_archive_from_events(tmp_path):
    import cv2
    import numpy as np

    from .test_cli import cli

    for name in ("east", "west"):
        writer = cv2.VideoWriter(
            str(tmp_path / f"{name}.avi"), cv2.VideoWriter.fourcc(*"MJPG"), 10, (160, 120)
        )
        for k in range(60):
            frame = np.zeros((120, 160, 3), np.uint8)
            cv2.circle(frame, (20 + 2 * k, 60), 8, (255, 255, 255), -1)
            writer.write(frame)
        writer.release()
    config = chain_config(tmp_path / "unused")
    config["source"] = {"kind": "video", "path": str(tmp_path / "east.avi")}
    write_yaml(tmp_path / "run.yaml", config)
    code, _, err = cli(
        "run", tmp_path / "run.yaml", "--inputs", str(tmp_path / "*.avi"), "-o", tmp_path / "out"
    )
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["east", "west"]
    assert read_manifest(tmp_path / "out" / "west").source.description.endswith("west.avi")
    code, _, err = cli(
        "rerun", tmp_path / "out", "--from", "events", "--set", "events.dwell.frames=5", "-o", tmp_path / "re"
    )
    assert code == 0, err
    for name in ("east", "west"):
        manifest = read_manifest(tmp_path / "re" / name)
        assert manifest.first_stage == "events" and manifest.config["events"]["dwell"]["frames"] == 5
    # the same batches again into the same folders: refused run by run, then replaced with --force
    inputs = ["--inputs", str(tmp_path / "*.avi"), "-o", tmp_path / "out"]
    code, out, _ = cli("run", tmp_path / "run.yaml", *inputs)
    assert code == 1 and out.count("already holds a run") == 2
    code, _, err = cli("run", tmp_path / "run.yaml", *inputs, "--force")
    assert code == 0, err
    again = ["rerun", tmp_path / "out", "--from", "events", "-o", tmp_path / "re"]
    assert cli(*again)[0] == 1 and cli(*again, "--force")[0] == 0
    code, _, err = cli(
        "run", tmp_path / "run.yaml", "--inputs", str(tmp_path / "*.mp4"), "-o", tmp_path / "none"
    )
    assert code == 2 and "matches no file" in err
    # a completed run that holds no frame (an empty input) is left out with a warning
    shutil.copytree(tmp_path / "out" / "west", tmp_path / "out" / "empty")
    manifest = json.loads((tmp_path / "out" / "empty" / "manifest.json").read_text())
    (tmp_path / "out" / "empty" / "manifest.json").write_text(
        json.dumps({**manifest, "committed_frame": None})
    )
    code, _, err = cli("rerun", tmp_path / "out", "--from", "events", "-o", tmp_path / "again")
    assert code == 0 and "1 completed run(s) hold no frame" in err and "empty" in err
    assert sorted(p.name for p in (tmp_path / "again").iterdir()) == ["east", "west"]
    # one run that fails does not stop the batch: it is reported with its reason, the others run
    ground = tmp_path / "out" / "east" / "ground.arrow"
    ground.write_bytes(ground.read_bytes()[:100])
    code, out, err = cli("rerun", tmp_path / "out", "--from", "events", "-o", tmp_path / "damaged")
    assert code == 1 and err.splitlines()[-1] == "traffic3d: 1 of 2 runs failed", err
    # after our words, pyarrow's own reason, whose wording changes between its versions
    assert out.splitlines()[0].startswith(
        f"{tmp_path / 'damaged' / 'east'}: failed: {ground}: not a whole Arrow file log ("
    )
    assert read_manifest(tmp_path / "damaged" / "west").status == "completed"
    (tmp_path / "broken.avi").write_bytes(b"not a video" * 100)
    code, out, err = cli(
        "run", tmp_path / "run.yaml", "--inputs", str(tmp_path / "*.avi"), "-o", tmp_path / "three"
    )
    assert code == 1 and "traffic3d: 1 of 3 runs failed" in err
    lines = out.splitlines()
    assert lines[0].startswith(f"{tmp_path / 'three' / 'broken'}: failed: ") and "broken.avi" in lines[0], out
    assert [line.split(": ")[1] for line in lines[1:]] == ["completed, 60 frames", "completed, 60 frames"]


def test_two_cameras_share_one_pooled_detector_and_detect_what_they_detect_alone(tmp_path, local_ray):
    from .conftest import PLUGINS

    base_config = chain_config(tmp_path / "unused", frames=150)
    blobs = base_config["detector"]["plugin"]
    base_config["detector"] = {
        "plugin": "ray_pool",
        "ray_pool": {"detector": blobs, "pool": "shared", "size": 1, "num_cpus": 0.5},
    }
    base = write_yaml(tmp_path / "base.yaml", base_config)
    fleet_path = write_yaml(
        tmp_path / "fleet.yaml",
        {
            "archive": str(tmp_path / "archive"),
            "base": str(base),
            "cameras": [{"name": "one"}, {"name": "two", "set": ["source.frames=100"]}],
            "engine": {"local_cpus": 2, "cpus_per_camera": 0.5},
        },
    )
    fleet = start_fleet(fleet_path)  # joins the module's Ray, so the pool can be asked afterwards
    result = fleet.wait(quiet=True)
    served = ray.get(ray.get_actor("traffic3d-detector-shared-0").served.remote())
    assert {c["status"] for c in result["cameras"].values()} == {"completed"}, result
    assert served == 250
    alone = tmp_path / "alone"
    run(load_config(write_yaml(tmp_path / "alone.yaml", chain_config(alone, frames=150))), alone, quiet=True)
    model = LOGS["detections"]
    assert read_table(fleet.run_dirs["one"] / "detections.arrow", model).equals(
        read_table(alone / "detections.arrow", model)
    )
    assert str(PLUGINS) in blobs


@pytest.mark.parametrize("one", ["_run_one", "_rerun_one"])
def test_a_signal_stops_a_batch_but_a_failed_run_does_not(one, tmp_path, monkeypatch):
    import signal

    from traffic3d.core.errors import SourceError
    from traffic3d.core.fleet import batch
    from traffic3d.core.runtime.interrupts import RunInterrupted

    def interrupted(*args, **kwargs):
        raise RunInterrupted(signal.SIGINT, tmp_path / "out", 7)

    def broken(*args, **kwargs):
        raise SourceError("video broken.avi cannot be opened")

    monkeypatch.setattr(batch, "load_config", lambda *args, **kwargs: None)
    job = (
        (str(tmp_path / "c.yaml"), [], str(tmp_path / "out"), False)
        if one == "_run_one"
        else (str(tmp_path), "events", str(tmp_path / "out"), [], False)
    )
    name = "run" if one == "_run_one" else "rerun"
    monkeypatch.setattr(batch, name, broken)
    assert getattr(batch, one)(job) == {
        "camera": "out",
        "run_dir": str(tmp_path / "out"),
        "status": "failed",
        "frames": 0,
        "error": "video broken.avi cannot be opened",
    }
    monkeypatch.setattr(batch, name, interrupted)
    with pytest.raises(RunInterrupted):
        getattr(batch, one)(job)
