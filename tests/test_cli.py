"""The command line: bad input of every kind is one line on stderr and exit code 2."""

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from traffic3d.core.commands import COMMANDS

from .conftest import PLUGINS, chain_config, write_yaml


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
        "run.yaml: detector: unknown plugin 'nope'",
        id="an unknown plugin, with its file and key",
    ),
    pytest.param(
        lambda t: ["run", write_bytes(t / "latin.yaml", b"source: {kind: synthetic}\n# caf\xe9\n")],
        "config file",
        id="a config that is not UTF-8",
    ),
    pytest.param(lambda t: ["run", t], "is a directory, not a file", id="a directory given as the config"),
    pytest.param(
        lambda t: ["run", _config(t), "-o", write_text(t / "taken", "")],
        "is a file, not a directory",
        id="-o naming a file",
    ),
    pytest.param(
        lambda t: ["run", _config(t), "-o", write_text(t / "folder" / "notes.txt", "mine").parent],
        "holds other files",
        id="-o naming a folder of other files",
    ),
    pytest.param(
        lambda t: ["run", _config(t), "-o", write_text(t / "file", "") / "sub"],
        "cannot write there",
        id="-o under a file",
    ),
    pytest.param(
        lambda t: ["run", _config(t, events={"plugins": [str(PLUGINS / "dwell_events.py")] * 2})],
        "plugin 'dwell' is named twice",
        id="an event plugin named twice",
    ),
    pytest.param(
        lambda t: ["run", _config(t), "--set", "projector.pixel_scale.metres_per_px=inf"],
        "projector.pixel_scale.metres_per_px: inf is not a finite number",
        id="an infinite setting",
    ),
    pytest.param(
        lambda t: ["run", _config(t, detector={"plugin": str(_no_settings_plugin(t))})],
        "cannot be constructed from its settings",
        id="a plugin class that takes no settings",
    ),
    pytest.param(
        lambda t: ["models", "fetch", "yolox-nano", "--url", "notaurl", "--dir", t / "models"],
        "not an http, https or file URL",
        id="a download from something that is not a URL",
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
    pytest.param(
        lambda t: ["run", _config(t), "--engine", "ray"],
        "--engine applies to --inputs",
        id="an engine for a single run (not silently ignored)",
    ),
    pytest.param(
        lambda t: ["run", _config(t), "--workers", "3"],
        "--workers applies to --inputs",
        id="workers for a single run (not silently ignored)",
    ),
    pytest.param(
        lambda t: ["run", "--resume", t, "-o", t / "elsewhere"],
        "--resume takes only the run directory",
        id="an output folder for a resumed run",
    ),
    pytest.param(lambda t: ["inspect", t], "not a run directory", id="inspecting a folder that holds no run"),
    pytest.param(
        lambda t: ["rerun", t, "--from", "events"],
        "not a run directory",
        id="rerunning a folder that holds no run",
    ),
    pytest.param(
        lambda t: ["demo", "--scenario", "nope", "-o", t / "demo"],
        "unknown scenario 'nope'",
        id="a demo of a scenario there is none of (before anything is rendered)",
    ),
    pytest.param(
        lambda t: ["render", _finished_images_run(t), "-o", t / "out.mp4", "--frames", "5000:6000"],
        "the run has 20 frames (0:20)",
        id="rendering frames past a run's end",
    ),
]


def _finished_images_run(tmp_path):
    import cv2
    import numpy as np

    from traffic3d.core.runtime.config import load_config
    from traffic3d.core.runtime.runner import run

    for k in range(20):
        write_bytes(
            tmp_path / "frames" / f"{k:02d}.png",
            cv2.imencode(".png", np.zeros((48, 64, 3), np.uint8))[1].tobytes(),
        )
    config = chain_config(tmp_path / "run", frames=20)
    config["source"] = {"kind": "images", "path": str(tmp_path / "frames"), "fps": 10}
    run(load_config(write_yaml(tmp_path / "run.yaml", config)), tmp_path / "run", quiet=True)
    return tmp_path / "run"


def write_text(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def write_bytes(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def _no_settings_plugin(tmp_path):
    return write_text(
        tmp_path / "odd.py",
        "from traffic3d.core.hooks import hookimpl\n\n"
        "class Odd:\n    name = 'odd'\n\n    def __init__(self):\n        pass\n\n"
        "    @hookimpl\n    def traffic3d_detect(self, frame, image):\n        return []\n\n"
        "traffic3d_plugin = Odd\n",
    )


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
    code, _, stderr = cli(
        "rerun", tmp_path / "run", "--from", "events", "-o", tmp_path / "r2", "--engine", "ray"
    )
    assert code == 2 and "--engine applies to an archive of runs, not to one run" in stderr


def test_plugins_lists_each_builtin_with_its_stage_and_settings():
    code, stdout, stderr = cli("plugins")
    assert code == 0, stderr
    assert "cannot load" not in stdout
    assert "detector.workers: int = 1" in stdout  # the stage's own setting is listed too
    assert "roi_mask: path | None = None" in stdout and "method: 'mog2' | 'knn'" in stdout
    assert "Annotated" not in stdout and "AfterValidator" not in stdout and "typing." not in stdout


def test_the_readme_demo_config_runs(tmp_path):
    from .conftest import REPO

    code, _, stderr = cli("run", REPO / "configs" / "spine-demo.yaml", "-o", tmp_path / "demo")
    assert code == 0, stderr
    manifest = yaml.safe_load((tmp_path / "demo" / "manifest.json").read_text())
    assert manifest["status"] == "completed" and manifest["counts"]["events"] > 0


def test_a_download_that_fails_leaves_no_partial_file(tmp_path):
    code, _, stderr = cli(
        "models", "fetch", "yolox-nano", "--url", "http://127.0.0.1:9/x.onnx", "--dir", tmp_path
    )
    assert code == 2 and "download from" in stderr and "Traceback" not in stderr
    assert list(tmp_path.iterdir()) == []


def test_inspect_into_a_closed_pipe_exits_quietly(tmp_path):
    import os

    assert cli("run", _config(tmp_path))[0] == 0
    read_end, write_end = os.pipe()
    os.close(read_end)  # as `| head` after it has read enough
    result = subprocess.run(
        [sys.executable, "-m", "traffic3d.core.cli", "inspect", "--json", str(tmp_path / "run")],
        stdout=write_end,
        stderr=subprocess.PIPE,
        text=True,
        timeout=60,
    )
    os.close(write_end)
    assert result.returncode == 0 and result.stderr == ""


def test_a_full_disk_is_one_line_and_the_manifest_says_failed(tmp_path):
    import resource
    import signal

    config = chain_config(tmp_path / "run", frames=4000)
    path = write_yaml(tmp_path / "run.yaml", config)

    def small_disk():  # files may not grow past 300 kB: writes beyond fail as on a full disk
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))

    result = subprocess.run(
        [sys.executable, "-m", "traffic3d.core.cli", "run", str(path), "-q"],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=small_disk,
    )
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("traffic3d: error: ") and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "writing the logs failed" in manifest["runtime"]["error"]
    code, stdout, stderr = cli("inspect", tmp_path / "run")  # the torn tail is left out, and said so
    assert code == 0 and "failed" in stdout and "warning" in stderr
    code, _, stderr = cli("run", "--resume", tmp_path / "run", "-q")  # with room again
    assert code == 0, stderr
    assert cli("run", path, "-o", tmp_path / "whole", "-q")[0] == 0
    from .test_runner import logs_of

    assert logs_of(tmp_path / "run") == logs_of(tmp_path / "whole")


def test_every_benchmark_has_its_own_parser_and_entry_point():
    import argparse
    import importlib

    from traffic3d.core.bench import BENCHES, shared_default

    for name, module_name in BENCHES.items():
        module = importlib.import_module(f"traffic3d.core.bench.{module_name}")
        parser = argparse.ArgumentParser(prog=name)
        module.add_arguments(parser)
        assert module.HELP and callable(module.main), name
    assert (shared_default() / "README.md").is_file()  # found from the checkout, not the working directory
    code, out, _ = cli("bench", "junction", "--help", cwd="/")
    assert code == 0 and "usage: traffic3d bench junction" in out


def test_a_path_given_with_set_is_taken_from_the_working_directory(tmp_path):
    """The config lives in one folder, the user types a path relative to where they stand."""
    (tmp_path / "configs").mkdir()
    (tmp_path / "work" / "clips").mkdir(parents=True)
    config = chain_config(tmp_path / "unused", frames=20)
    write_yaml(tmp_path / "configs" / "run.yaml", config)
    code, _, err = cli(
        "run", tmp_path / "configs" / "run.yaml", "--set", "output.dir=out/here", "-q", cwd=tmp_path / "work"
    )
    assert code == 0, err
    assert (tmp_path / "work" / "out" / "here" / "manifest.json").is_file()
    assert not (tmp_path / "configs" / "out").exists()


def test_every_command_module_is_listed_and_has_its_three_parts():
    folder = Path(importlib.import_module("traffic3d.core.commands").__file__).parent
    modules = sorted(p.stem for p in folder.glob("*.py") if p.stem != "__init__")
    assert sorted(COMMANDS) == modules
    for name in COMMANDS:
        module = importlib.import_module(f"traffic3d.core.commands.{name}")
        assert isinstance(module.HELP, str) and module.HELP
        assert callable(module.add_arguments) and callable(module.main)


def test_the_help_lists_every_command_in_order():
    code, out, _ = cli("--help")
    assert code == 0
    listed = out.split("{", 1)[1].split("}", 1)[0].split(",")
    assert listed == list(COMMANDS)


@pytest.mark.parametrize("command", ["run", "rerun", "inspect", "score", "demo", "plugins", "bench"])
def test_a_command_starts_without_the_other_commands_or_their_imports(tmp_path, command):
    """A command imports its own module and what its `main` needs, not every command's: a typo
    in a config is answered in a fraction of a second, not after loading the scorer and OpenCV."""
    argv = {"run": [str(tmp_path / "missing.yaml")], "rerun": [str(tmp_path), "--from", "events"]}
    argv.update({"inspect": [str(tmp_path / "missing")], "bench": ["no-such-bench"]})
    argv.update({"score": ["--help"], "demo": ["--help"], "plugins": ["--help"]})
    probe = (
        "import sys\n"
        "from traffic3d.core.cli import main\n"
        f"try:\n    main({[command, *argv[command]]!r})\nexcept SystemExit:\n    pass\n"
        "print(','.join(sorted(m for m in sys.modules if m.startswith('traffic3d.core.commands.'))))\n"
        "print('scorer' if 'traffic3d.core.actev.scoring' in sys.modules else '')\n"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    commands, scorer = result.stdout.splitlines()[-2:]
    shares = {"rerun": ["run"]}  # rerun prints run's summary line
    assert commands.split(",") == sorted(
        f"traffic3d.core.commands.{c}" for c in [command, *shares.get(command, [])]
    )
    assert scorer == ""


def test_bench_with_no_name_lists_every_benchmark_and_what_it_measures():
    from traffic3d.core.bench import BENCHES

    code, _, err = cli("bench")
    assert code == 2 and err.startswith("traffic3d bench NAME [OPTIONS], NAME one of:")
    listed = {line.split()[0] for line in err.strip().splitlines()[1:]}
    assert listed == set(BENCHES) and all(len(line.split()) > 2 for line in err.strip().splitlines()[1:])
