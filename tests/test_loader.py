"""The plugin loader: built-in names, entry points and files, one mechanism."""

import sys
import textwrap

import pytest

from traffic3d.core.errors import PluginError
from traffic3d.core.runtime import loader
from traffic3d.core.runtime.loader import builtin_names, resolve, resolve_for_stage
from traffic3d.core.runtime.stages import DETECTOR, TRACKER

from .conftest import PLUGINS

ENTRY_PLUGIN = '''
from traffic3d.core.hooks import hookimpl

class EchoTracker:
    """Continues nothing: every detection starts a new track."""
    name = "echo"

    def __init__(self, config):
        pass

    @hookimpl
    def traffic3d_track(self, frame, detections):
        return []
'''


@pytest.fixture
def installed_entry_point(tmp_path, monkeypatch):
    """A real distribution on sys.path whose metadata declares a traffic3d.plugins entry point."""
    (tmp_path / "echo_plugin.py").write_text(ENTRY_PLUGIN)
    dist = tmp_path / "echo_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: echo-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[traffic3d.plugins]\necho = echo_plugin:EchoTracker\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield
    sys.modules.pop("echo_plugin", None)


def test_entry_point_plugin_is_found_by_its_name(installed_entry_point):
    spec = resolve_for_stage("echo", TRACKER)
    assert spec.name == "echo" and "echo-plugin" in spec.origin
    assert spec.stages == ["tracker"]


def test_file_plugin_is_found_by_path_relative_to_the_config():
    spec = resolve("bright_blobs.py", base_dir=PLUGINS)
    assert spec.name == "bright_blobs" and spec.implements(DETECTOR)
    assert spec.canonical_ref == str(PLUGINS / "bright_blobs.py")


def test_file_with_several_plugins_names_one_by_class(tmp_path):
    source = textwrap.dedent(ENTRY_PLUGIN) + "\nclass Other(EchoTracker):\n    name = 'other'\n"
    (tmp_path / "two.py").write_text(source)
    assert resolve(f"{tmp_path / 'two.py'}:Other").name == "other"


def test_file_without_plugin_class_is_refused(tmp_path):
    (tmp_path / "empty.py").write_text("x = 1\n")
    with pytest.raises(PluginError, match="defines no plugin class"):
        resolve(str(tmp_path / "empty.py"))


def test_builtin_names_are_the_files_of_the_plugins_folder():
    from pathlib import Path

    import traffic3d.plugins as package

    files = sorted(p.stem for p in Path(package.__file__).parent.glob("*.py") if not p.stem.startswith("_"))
    assert builtin_names() == files


def test_a_builtin_plugin_resolves_without_reading_the_entry_points(monkeypatch):
    """Every run resolves its plugins: the scan of the installed distributions' entry points
    (tens of milliseconds) is for names that are not built in."""

    def no_scan():
        raise AssertionError("entry points read for a built-in plugin")

    monkeypatch.setattr(loader, "_entry_points", no_scan)
    assert resolve_for_stage("iou", TRACKER).cls.__name__ == "IouTracker"


def test_an_unknown_plugin_lists_the_plugins_of_its_stage():
    with pytest.raises(PluginError, match=r"known tracker plugins: deepsort, iou, kpf_tracks;"):
        resolve_for_stage("no_such_tracker", TRACKER)
