"""The plugin author's face: the README's hook list is the hookspecs of `core/hooks.py`, its
example plugin imports only `traffic3d.core.plugin` and runs, and that module exports what it
says (datasette's test that plugin hooks are documented, for this project)."""

import inspect
import re

import pluggy

from traffic3d.core import hooks, plugin
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.runner import run

from .conftest import REPO, chain_config

README = (REPO / "README.md").read_text()


def _hookspecs() -> dict[str, list[str]]:
    marker = f"{hooks.PROJECT}_spec"
    return {
        name: list(inspect.signature(fn).parameters)
        for name, fn in vars(hooks).items()
        if callable(fn) and hasattr(fn, marker)
    }


def test_the_readme_lists_every_hook_with_its_arguments():
    paragraph = README[README.index("The hooks (`core/hooks.py`)") :].split("\n\n")[0]
    documented = {
        name: [a.strip() for a in args.split(",") if a.strip()]
        for name, args in re.findall(r"`(traffic3d_\w+)\(([^)]*)\)`", paragraph)
    }
    assert documented == _hookspecs()


def test_every_hookspec_says_when_it_runs_and_what_it_returns():
    for name in _hookspecs():
        doc = inspect.getdoc(getattr(hooks, name)) or ""
        assert "Called" in doc and ("Return" in doc or "return" in doc), name


def test_the_readme_plugin_imports_only_the_plugin_face_and_runs(tmp_path):
    example = README.split("A complete tracker:")[1].split("```python")[1].split("```")[0]
    imports = re.findall(r"^from (traffic3d[\w.]*) import", example, flags=re.M)
    assert imports == ["traffic3d.core.plugin"]
    path = tmp_path / "nearest.py"
    path.write_text(example)
    config = chain_config(tmp_path / "run", frames=30)
    config["tracker"] = {"plugin": str(path), "nearest": {"radius_px": 25}}
    manifest = run(validate_config(config, "readme example", tmp_path), tmp_path / "run", quiet=True)
    assert manifest.counts["tracks"] > 0


def test_the_plugin_face_exports_what_it_lists():
    assert sorted(plugin.__all__) == sorted(set(plugin.__all__))
    for name in plugin.__all__:
        assert getattr(plugin, name) is not None, name
    assert isinstance(plugin.hookimpl, pluggy.HookimplMarker)
