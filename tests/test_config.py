"""Run configs: validation, plugin settings, overrides, and the one-line errors."""

import textwrap
from pathlib import Path

import pytest

from traffic3d.core.errors import ConfigError, PluginError
from traffic3d.core.runtime.config import apply_overrides, load_config, validate_config
from traffic3d.core.runtime.stages import TRACKER

from .conftest import PLUGINS, chain_config, write_yaml


def test_plugin_settings_are_validated_with_their_defaults(config_file):
    loaded = load_config(config_file)
    (tracker,) = loaded.for_stage(TRACKER)
    assert tracker.settings.radius_px == 30.0
    assert loaded.resolved()["events"]["dwell"] == {"frames": 15}


def test_override_is_typed_by_the_plugin_model(config_file):
    loaded = load_config(config_file, ["tracker.nearest.radius_px=12.5", "events.dwell.frames=3"])
    (tracker,) = loaded.for_stage(TRACKER)
    assert tracker.settings.radius_px == 12.5
    assert loaded.resolved()["events"]["dwell"]["frames"] == 3


def test_override_of_a_list_is_parsed_as_yaml():
    raw = apply_overrides({"events": {}}, ["events.plugins=[a, b]"])
    assert raw["events"]["plugins"] == ["a", "b"]


def test_relative_paths_resolve_against_the_config_folder(tmp_path):
    video = tmp_path / "clips" / "a.mp4"
    config = chain_config(tmp_path / "run")
    config["source"] = {"kind": "video", "path": "clips/a.mp4"}
    loaded = load_config(write_yaml(tmp_path / "run.yaml", config))
    assert loaded.config.source.path == video


def test_stage_hashes_chain_downstream_of_a_change(config_file):
    before = load_config(config_file).stage_hashes()
    after = load_config(config_file, ["tracker.nearest.radius_px=5"]).stage_hashes()
    assert before["detector"] == after["detector"]
    assert before["tracker"] != after["tracker"]
    assert before["events"] != after["events"]


def _error(tmp_path: Path, config: dict | str, overrides=()) -> str:
    path = tmp_path / "bad.yaml"
    if isinstance(config, str):
        path.write_text(textwrap.dedent(config))
    else:
        write_yaml(path, config)
    with pytest.raises((ConfigError, PluginError)) as info:
        load_config(path, list(overrides))
    message = str(info.value)
    assert "\n" not in message
    return message


def _with(key: str, value: object) -> dict:
    config = chain_config(Path("/tmp/run"))
    node = config
    parts = key.split(".")
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = value
    return config


BAD_CONFIGS = [
    pytest.param(_with("colour", "red"), "colour: unknown key", id="an unknown top-level key is named"),
    pytest.param(
        _with("source.fps_typo", 3),
        "source.synthetic.fps_typo: unknown key",
        id="an unknown source key is named",
    ),
    pytest.param(
        _with("tracker.nearest", {"radius": 3}),
        "tracker.nearest.radius: unknown key",
        id="an unknown plugin setting is named with its path",
    ),
    pytest.param(
        _with("tracker.nearest", {"radius_px": -1}),
        "tracker.nearest.radius_px",
        id="an out-of-range plugin setting is named",
    ),
    pytest.param(
        _with("tracker.other", {}),
        "tracker.other: unknown key",
        id="settings for a plugin the stage does not run are refused",
    ),
    pytest.param(
        _with("detector.plugin", "no_such_plugin"),
        "unknown plugin 'no_such_plugin' (known detector plugins: bgsub, kpf_detections, maskrcnn, none, ray_pool, replay, yolox;",
        id="an unknown plugin lists the known ones of its stage",
    ),
    pytest.param(
        _with("tracker.plugin", "no_such_plugin"),
        "(known tracker plugins: deepsort, iou, kpf_tracks;",
        id="an unknown tracker lists the trackers, not every plugin",
    ),
    pytest.param(_with("source.kind", "tape"), "source", id="an unknown source kind is refused"),
    pytest.param(
        _with("tracker.plugin", str(PLUGINS / "bright_blobs.py")),
        "implements no traffic3d_track hook",
        id="a plugin for the wrong stage is refused",
    ),
    pytest.param(
        _with("tracker.plugin", "/nonexistent/tracker.py"),
        "does not exist",
        id="a missing plugin file is named",
    ),
]


@pytest.mark.parametrize(("config", "expected"), BAD_CONFIGS)
def test_bad_config_gives_one_line_naming_the_key(tmp_path, config, expected):
    message = _error(tmp_path, config)
    assert expected in message
    assert "bad.yaml" in message or "plugin" in message


def test_plugin_file_that_fails_to_import_shows_the_import_error(tmp_path):
    broken = tmp_path / "broken.py"
    broken.write_text("import no_such_module_here\n")
    message = _error(tmp_path, _with("tracker.plugin", str(broken)))
    assert "failed to import" in message and "ModuleNotFoundError" in message


def test_malformed_yaml_names_the_line(tmp_path):
    message = _error(tmp_path, "source:\n  kind: synthetic\n  frames: [1, 2\n")
    assert "bad.yaml" in message and "line" in message and "malformed YAML" in message


def test_missing_config_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.yaml")


def test_override_without_equals_is_refused(config_file):
    with pytest.raises(ConfigError, match=r"expected key\.path=value"):
        load_config(config_file, ["tracker.nearest.radius_px"])


def test_single_stage_needs_exactly_one_plugin(tmp_path):
    config = chain_config(tmp_path / "run")
    config["tracker"] = {"plugins": [str(PLUGINS / "nearest_tracker.py")] * 2}
    with pytest.raises(ConfigError, match="tracker: needs exactly one 'plugin'"):
        validate_config(config, "x.yaml", tmp_path)
