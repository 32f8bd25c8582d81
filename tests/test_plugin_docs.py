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


def test_every_builtin_plugin_satisfies_its_stages_protocol():
    from traffic3d.core.runtime.loader import builtin_names, resolve
    from traffic3d.core.runtime.stages import BY_NAME

    for name in builtin_names():
        spec = resolve(name)
        stages = [s for s in BY_NAME if spec.implements(BY_NAME[s])]
        assert stages, name
        for stage in stages:
            assert isinstance(spec.cls.__new__(spec.cls), plugin.STAGE_PROTOCOLS[stage]), (name, stage)


def test_a_hook_asking_for_an_argument_its_stage_does_not_give_is_refused_naming_the_file(tmp_path):
    import pytest

    from traffic3d.core.errors import PluginError

    path = tmp_path / "odd.py"
    path.write_text(
        "from traffic3d.core.plugin import hookimpl\n\n"
        "class Odd:\n    name = 'odd'\n\n"
        "    @hookimpl\n    def traffic3d_track(self, frame, boxes):\n        return []\n\n"
        "traffic3d_plugin = Odd\n"
    )
    config = chain_config(tmp_path / "run", frames=5)
    config["tracker"] = {"plugin": str(path)}
    with pytest.raises(
        PluginError,
        match=r"odd\.py\): its traffic3d_track asks for boxes; the tracker stage gives frame, detections",
    ):
        validate_config(config, "test", tmp_path)
