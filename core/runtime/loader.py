"""One loader for three kinds of plugin name.

* a built-in short name: a file `plugins/<name>.py` of this package;
* an installed entry point in the group `traffic3d.plugins`;
* a path to a Python file (anything ending in `.py` or containing a `/`), optionally followed by
  `:ClassName` when the file holds several plugin classes.

A plugin module exposes its plugin class as `traffic3d_plugin`; an entry point may name the
class or the module. A plugin class has a `name`, an optional `config_model` (a pydantic model,
its settings in the run config), an optional `version`, and hook implementations.
"""

import hashlib
import importlib
import importlib.metadata
import importlib.resources
import importlib.util
import inspect
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from pydantic import BaseModel, ConfigDict

from traffic3d.core import __version__
from traffic3d.core.errors import PluginError
from traffic3d.core.hooks import PROJECT
from traffic3d.core.runtime.stages import STAGES, Stage

ENTRY_POINT_GROUP = "traffic3d.plugins"
MODULE_ATTRIBUTE = "traffic3d_plugin"


class NoSettings(BaseModel):
    """The settings of a plugin that has none."""

    model_config = ConfigDict(extra="forbid")


@dataclass(frozen=True)
class PluginSpec:
    """A resolved plugin: its class, where it came from, and the stages it implements."""

    ref: str  # the name as written in the config
    cls: type
    origin: str  # "builtin", "entry point <dist>" or the file path
    code_sha256: str | None = None  # a file plugin's code, as imported: part of its stage's hash

    @property
    def name(self) -> str:
        """The plugin's name."""
        name: str = getattr(self.cls, "name")  # noqa: B009 - checked by _class_of
        return name

    @property
    def canonical_ref(self) -> str:
        """The name to write in a manifest: a file plugin's absolute path, else the short name."""
        return self.origin if _is_path(self.ref) else self.ref

    @property
    def version(self) -> str:
        """The plugin's version (traffic3d's, for a plugin that states none)."""
        return str(getattr(self.cls, "version", None) or __version__)

    @property
    def config_model(self) -> type[BaseModel]:
        """The pydantic model of the plugin's settings (none: no settings)."""
        return getattr(self.cls, "config_model", None) or NoSettings

    def implements(self, stage: Stage) -> bool:
        """Whether the plugin implements the stage's hook."""
        return hasattr(getattr(self.cls, stage.hook, None), f"{PROJECT}_impl")

    @property
    def stages(self) -> list[str]:
        """The stages whose hooks the plugin implements."""
        return [s.name for s in STAGES if self.implements(s)]


def builtin_names() -> list[str]:
    """Short names of the plugins shipped in `traffic3d/plugins/`."""
    root = importlib.resources.files("traffic3d.plugins")
    return sorted(
        p.name[:-3] for p in root.iterdir() if p.name.endswith(".py") and not p.name.startswith("_")
    )


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def known_names() -> list[str]:
    """Every plugin name the loader can resolve: the built-in ones and those installed as entry points."""
    return sorted(set(builtin_names()) | set(_entry_points()))


def _is_path(ref: str) -> bool:
    return ".py" in ref or "/" in ref or "\\" in ref


def split_attribute(ref: str) -> tuple[str, str | None]:
    """'plugins.py:Tracker' to ('plugins.py', 'Tracker'); a plain path keeps no attribute."""
    head, sep, tail = ref.rpartition(":")
    if sep and head.endswith(".py") and tail.isidentifier():
        return head, tail
    return ref, None


def file_sha256(path: Path) -> str:
    """The SHA-256 of a plugin file's bytes; PluginError when it cannot be read."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise PluginError(f"plugin file {path} cannot be read ({exc.strerror or exc})") from None


def _import_file(path: Path) -> ModuleType:
    if not path.is_file():
        raise PluginError(f"plugin file {path} does not exist")
    module_name = f"traffic3d_fileplugin_{abs(hash(str(path.resolve())))}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"plugin file {path} cannot be imported as Python")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[module_name]
        raise PluginError(f"plugin file {path} failed to import: {type(exc).__name__}: {exc}") from exc
    return module


def _class_of(obj: object, where: str, attribute: str = MODULE_ATTRIBUTE) -> type:
    cls = getattr(obj, attribute, None) if isinstance(obj, ModuleType) else obj
    if not isinstance(cls, type):
        raise PluginError(f"{where} defines no plugin class (expected a module attribute '{attribute}')")
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name:
        raise PluginError(f"{where}: plugin class {cls.__name__} has no 'name'")
    return cls


class UnknownPluginError(PluginError):
    """A plugin named by a short name that no built-in plugin or entry point has."""


def resolve(ref: str, base_dir: Path | None = None) -> PluginSpec:
    """Find the plugin a config names, or fail with a one-line error."""
    if _is_path(ref):
        file_ref, attribute = split_attribute(ref)
        path = Path(file_ref).expanduser()
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        code = file_sha256(path) if path.is_file() else None
        module = _import_file(path)
        cls = _class_of(module, f"plugin file {path}", attribute or MODULE_ATTRIBUTE)
        origin = str(path.resolve()) + (f":{attribute}" if attribute else "")
        return PluginSpec(ref, cls, origin, code)
    if ref in builtin_names():
        try:
            module = importlib.import_module(f"traffic3d.plugins.{ref}")
        except Exception as exc:
            raise PluginError(
                f"built-in plugin '{ref}' failed to import: {type(exc).__name__}: {exc}"
            ) from exc
        return PluginSpec(ref, _class_of(module, f"built-in plugin '{ref}'"), "builtin")
    entry_points = _entry_points()
    if ref in entry_points:
        ep = entry_points[ref]
        try:
            obj = ep.load()
        except Exception as exc:
            raise PluginError(
                f"entry point plugin '{ref}' ({ep.value}) failed to import: {type(exc).__name__}: {exc}"
            ) from exc
        dist = ep.dist.name if ep.dist else "?"
        return PluginSpec(ref, _class_of(obj, f"entry point plugin '{ref}'"), f"entry point of {dist}")
    known = ", ".join(known_names()) or "none"
    raise UnknownPluginError(f"unknown plugin '{ref}' (known: {known}; or give a path to a .py file)")


def names_for_stage(stage: Stage) -> list[str]:
    """The known plugins (built in or installed) that implement the stage's hook; those that
    fail to import are left out (naming them is an error of its own)."""
    out = []
    for name in known_names():
        try:
            if resolve(name).implements(stage):
                out.append(name)
        except PluginError:
            continue
    return out


def resolve_for_stage(ref: str, stage: Stage, base_dir: Path | None = None) -> PluginSpec:
    """Resolve a plugin and check that it implements the hook of the stage it is named for."""
    try:
        spec = resolve(ref, base_dir)
    except UnknownPluginError:
        known = ", ".join(names_for_stage(stage)) or "none"
        raise UnknownPluginError(
            f"unknown plugin '{ref}' (known {stage.name} plugins: {known}; or give a path to a .py file)"
        ) from None
    if not spec.implements(stage):
        raise PluginError(
            f"plugin '{ref}' is named for the {stage.name} stage but implements no {stage.hook} hook"
        )
    _check_protocol(spec, stage)
    return spec


def _check_protocol(spec: PluginSpec, stage: Stage) -> None:
    """The plugin's hook asks only for arguments its stage's Protocol gives."""
    from traffic3d.core.plugin import STAGE_PROTOCOLS

    def arguments(function) -> list[str]:
        return [p for p in inspect.signature(function).parameters if p != "self"]

    given = arguments(getattr(STAGE_PROTOCOLS[stage.name], stage.hook))
    asked = arguments(getattr(spec.cls, stage.hook))
    unknown = [a for a in asked if a not in given]
    if unknown:
        raise PluginError(
            f"plugin '{spec.name}' ({spec.origin}): its {stage.hook} asks for {', '.join(unknown)}; "
            f"the {stage.name} stage gives {', '.join(given)}"
        )
