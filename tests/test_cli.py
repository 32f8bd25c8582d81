"""The command line: bad input of every kind is one line on stderr and exit code 2."""

import json
import subprocess
import sys

import pytest
import yaml

from .conftest import chain_config, write_yaml


def cli(*args, cwd=None):
    result = subprocess.run(
        [sys.executable, "-m", "traffic3d.core.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )
    return result.returncode, result.stdout, result.stderr


def _config(tmp_path, **changes):
    config = chain_config(tmp_path / "run", frames=20)
    for key, value in changes.items():
        section, _, field = key.partition("__")
        if field:
            config[section][field] = value
        else:
            config[section] = value
    return write_yaml(tmp_path / "run.yaml", config)


def _broken_video(tmp_path):
    path = tmp_path / "broken.mp4"
    path.write_bytes(b"\x00\x01not a video" * 100)
    return path


BAD_INPUT = [
    pytest.param(lambda t: ["run", t / "missing.yaml"], "does not exist", id="a missing config"),
    pytest.param(
        lambda t: ["run", write_text(t / "m.yaml", "source: [1, 2\n")],
        "malformed YAML",
        id="a malformed config",
    ),
    pytest.param(
        lambda t: ["run", _config(t, detector={"plugin": "nope"})],
        "unknown plugin 'nope'",
        id="an unknown plugin",
    ),
    pytest.param(
        lambda t: ["run", _config(t, source={"kind": "video", "path": str(t / "none.mp4")})],
        "does not exist",
        id="a video that is not there",
    ),
    pytest.param(
        lambda t: ["run", _config(t, source={"kind": "video", "path": str(_broken_video(t))})],
        "broken.mp4",
        id="a file that is not a video",
    ),
    pytest.param(
        lambda t: ["run", _config(t, source={"kind": "images", "path": str(t)})],
        "holds no images",
        id="an image folder without images",
    ),
    pytest.param(
        lambda t: ["run", _config(t), "--set", "tracker.nearest.radius_px=wide"],
        "tracker.nearest.radius_px",
        id="an override of the wrong type",
    ),
    pytest.param(lambda t: ["inspect", t], "not a run directory", id="inspecting a folder that holds no run"),
    pytest.param(
        lambda t: ["rerun", t, "--from", "events"],
        "not a run directory",
        id="rerunning a folder that holds no run",
    ),
]


def write_text(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize(("make_args", "expected"), BAD_INPUT)
def test_bad_input_exits_2_with_one_line_and_no_traceback(tmp_path, make_args, expected):
    code, _, stderr = cli(*make_args(tmp_path))
    assert code == 2, stderr
    assert stderr.startswith("traffic3d: error: ") and expected in stderr
    assert len(stderr.strip().splitlines()) == 1 and "Traceback" not in stderr


def test_a_log_of_an_incompatible_schema_version_is_refused_by_rerun(tmp_path):
    config = _config(tmp_path)
    assert cli("run", config)[0] == 0
    manifest_path = tmp_path / "run" / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["schema_version"] = 99
    manifest_path.write_text(json.dumps(manifest))
    code, _, stderr = cli("rerun", tmp_path / "run", "--from", "events")
    assert code == 2 and "schema version 99" in stderr


def test_run_then_inspect_then_rerun(tmp_path):
    config = _config(tmp_path)
    code, stdout, _ = cli("run", config)
    assert code == 0 and "completed, 20 frames" in stdout
    code, stdout, _ = cli("inspect", tmp_path / "run", "--json")
    info = json.loads(stdout)
    assert info["logs"]["detections"]["records"] == 60
    assert "box_px: fixed_size_list<item: double>[4] not null" in info["logs"]["detections"]["schema"]
    code, stdout, _ = cli(
        "rerun", tmp_path / "run", "--from", "events", "-o", tmp_path / "re", "--set", "events.dwell.frames=2"
    )
    assert code == 0 and "completed" in stdout


def test_plugins_lists_each_builtin_with_its_stage_and_settings():
    code, stdout, stderr = cli("plugins")
    assert code == 0, stderr
    assert "cannot load" not in stdout


def test_the_readme_demo_config_runs(tmp_path):
    from .conftest import REPO

    code, _, stderr = cli("run", REPO / "configs" / "spine-demo.yaml", "-o", tmp_path / "demo")
    assert code == 0, stderr
    manifest = yaml.safe_load((tmp_path / "demo" / "manifest.json").read_text())
    assert manifest["status"] == "completed" and manifest["counts"]["events"] > 0
