"""Run configs: YAML to pydantic, `--set stage.key=value` overrides, and plugin settings.

A run config names its source, the plugin of each stage with that plugin's settings under the
plugin's name, and the output:

    source:   {kind: video, path: clip.mp4}
    detector: {plugin: bgsub, bgsub: {min_area_px: 150}}
    tracker:  {plugin: iou}
    projector: {plugin: ground, ground: {camera: camera.yaml}}
    events:   {plugins: [kinematic, collision]}
    output:   {dir: runs/clip}

Unknown keys anywhere are errors that name the key path and the file.
"""

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from traffic3d.core.errors import ConfigError, PluginError
from traffic3d.core.formats.text_file import read_text
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.core.runtime.loader import PluginSpec, resolve_for_stage
from traffic3d.core.runtime.stages import STAGES, Stage
from traffic3d.core.sources import SourceConfig


class StageConfig(BaseModel):
    """One stage: the plugin it runs, and under each plugin's name that plugin's settings."""

    model_config = ConfigDict(extra="allow")
    plugin: str | None = None
    plugins: list[str] | None = None
    workers: int = Field(1, ge=1, le=64, description="detector only: worker processes running the detector")

    def plugin_refs(self) -> list[str]:
        """The stage's plugins, as named (`plugin` for one, `plugins` for several)."""
        if self.plugin is not None and self.plugins is not None:
            raise ValueError("give 'plugin' or 'plugins', not both")
        if self.plugins is not None:
            return list(self.plugins)
        return [self.plugin] if self.plugin is not None else []

    def settings(self) -> dict[str, Any]:
        """The settings given under each plugin's name."""
        return dict(self.model_extra or {})


class StillsConfig(BaseModel):
    """Which frames a run keeps as JPEG stills for its page (`core/runtime/stills.py`)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    keep: Literal["live", "always", "never"] = Field(
        "live", description="live: for a camera or stream, which cannot be read again as a file can"
    )
    every_s: float = Field(0.5, gt=0, le=60, description="one still this often")
    held_s: float = Field(
        60.0, gt=0, le=3600, description="how long a still is kept (an event's for good): the rules' wait"
    )
    width_px: int = Field(640, ge=64, le=4096, description="stills wider than this are shrunk to it")


class OutputConfig(BaseModel):
    """Where a run writes (its directory), how many frames go in each Arrow record batch, and which
    frames it keeps as stills."""

    model_config = ConfigDict(extra="forbid")
    dir: ConfigPath | None = Field(None, description="the run directory; `-o` overrides it")
    batch_frames: int = Field(32, ge=1, description="frames per Arrow record batch")
    stills: StillsConfig = Field(default_factory=StillsConfig)


class RunConfig(BaseModel):
    """A run config: its source, one plugin each for detector, tracker and projector, any number of event
    plugins, and its output."""

    model_config = ConfigDict(extra="forbid")
    source: SourceConfig
    detector: StageConfig
    tracker: StageConfig
    projector: StageConfig
    events: StageConfig = Field(default_factory=lambda: StageConfig(plugins=[]))
    output: OutputConfig = Field(default_factory=OutputConfig)

    @model_validator(mode="after")
    def _one_plugin_per_single_stage(self) -> "RunConfig":
        for stage in STAGES:
            block = getattr(self, stage.name)
            refs = block.plugin_refs()
            if not stage.many and len(refs) != 1:
                raise ValueError(f"{stage.name}: needs exactly one 'plugin'")
            if stage.name != "detector" and block.workers != 1:
                raise ValueError(f"{stage.name}.workers: only the detector runs in worker processes")
        return self


@dataclass
class ChosenPlugin:
    """A plugin as a run uses it: resolved, with its validated settings."""

    stage: Stage
    spec: PluginSpec
    settings: BaseModel

    def settings_json(self) -> dict[str, Any]:
        """The plugin's validated settings as JSON values, defaults filled in."""
        return self.settings.model_dump(mode="json")


def _error_lines(error: ValidationError, prefix: str = "") -> str:
    parts = []
    for e in error.errors():
        loc = ".".join(str(p) for p in (prefix, *e["loc"]) if p != "")
        message = e["msg"]
        if e["type"] == "extra_forbidden":
            message = "unknown key"
        parts.append(f"{loc}: {message}" if loc else message)
    return "; ".join(parts)


def parse_override(text: str) -> tuple[list[str], Any]:
    """`a.b.c=value` to (["a", "b", "c"], value). A value that looks like a YAML list or map is
    parsed as one; anything else stays a string for the model to type."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {text!r}: expected key.path=value")
    parsed: Any = value
    if value.strip().startswith(("[", "{")) or value.strip() in ("null", "~"):
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ConfigError(f"--set {key}: value is not valid YAML: {exc}".splitlines()[0]) from exc
    return [p for p in key.strip().split(".")], parsed


def paths_from(overrides: list[str], base: Path) -> list[str]:
    """`--set` values that name paths, made absolute against `base` (the working directory for
    a command line, the fleet file's folder for a fleet): a relative value holding a `/` (not
    a URL) or naming something that exists there. Other values are left to the config's folder,
    as the config's own paths are."""
    out = []
    for text in overrides:
        key, sep, value = text.partition("=")
        looks_like_path = ("/" in value and "://" not in value) or (value and (base / value).exists())
        if (
            sep
            and value
            and not Path(value).is_absolute()
            and looks_like_path
            and not value.lstrip().startswith(("[", "{"))
        ):
            text = f"{key}={(base / value).resolve()}"
        out.append(text)
    return out


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """The raw config with each `--set key.path=value` applied (the value read as YAML); a path through a
    non-mapping is named."""
    for text in overrides:
        path, value = parse_override(text)
        node = raw
        for i, part in enumerate(path[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"--set {'.'.join(path)}: {'.'.join(path[: i + 1])} is not a mapping")
            node = child
        node[path[-1]] = value
    return raw


def read_yaml(path: Path) -> dict[str, Any]:
    """A YAML config file as a mapping; malformed YAML names the file and line."""
    text = read_text(path, "config", ConfigError)
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"config file {path}{where}: malformed YAML: {problem}") from exc
    if raw is None:
        raise ConfigError(f"config file {path} is empty")
    if not isinstance(raw, dict):
        raise ConfigError(f"config file {path}: expected a mapping at the top, got {type(raw).__name__}")
    return raw


@dataclass
class LoadedConfig:
    """A validated run config with its plugins resolved and their settings validated."""

    config: RunConfig
    plugins: list[ChosenPlugin]
    origin: str  # the file it came from, for messages
    base_dir: Path

    def for_stage(self, stage: Stage) -> list[ChosenPlugin]:
        """The plugins chosen for a stage, in the config's order."""
        return [p for p in self.plugins if p.stage == stage]

    def resolved(self) -> dict[str, Any]:
        """The config with every default filled in and every path absolute (for the manifest)."""
        data = self.config.model_dump(mode="json", exclude_none=True)
        for stage in STAGES:
            chosen_list = self.for_stage(stage)
            refs = [c.spec.canonical_ref for c in chosen_list]
            block: dict[str, Any] = {"plugins": refs} if stage.many else {"plugin": refs[0]}
            if stage.name == "detector" and self.config.detector.workers != 1:
                block["workers"] = self.config.detector.workers
            for chosen in chosen_list:
                block[chosen.spec.name] = chosen.settings_json()
            data[stage.name] = block
        return data

    def stage_hashes(self) -> dict[str, str]:
        """A hash per stage over its plugins, their versions and settings, chained to the
        upstream stage's hash: equal hashes mean a log may be reused."""
        source = json.dumps(self.resolved()["source"], sort_keys=True)
        upstream = hashlib.sha256(source.encode()).hexdigest()
        hashes = {"source": upstream}
        for stage in STAGES:
            body: list = [
                (c.spec.canonical_ref, c.spec.version, c.settings_json())
                + ((c.spec.code_sha256,) if c.spec.code_sha256 else ())
                for c in self.for_stage(stage)
            ]
            if stage.name == "detector" and self.config.detector.workers != 1:
                body.append(
                    ("workers", self.config.detector.workers)
                )  # a stateful detector sees a subsampled stream
            text = json.dumps([upstream, body], sort_keys=True)
            upstream = hashlib.sha256(text.encode()).hexdigest()
            hashes[stage.name] = upstream
        return hashes


def _require_finite(value: Any, where: str) -> None:
    """Settings are physical quantities: infinity or NaN is a typo, never a setting."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where}: {value} is not a finite number")
    items = (
        value.items()
        if isinstance(value, dict)
        else enumerate(value)
        if isinstance(value, list | tuple)
        else ()
    )
    for key, item in items:
        _require_finite(item, f"{where}.{key}")


def choose_plugin(
    stage: Stage, ref: str, settings: dict[str, Any], origin: str, base_dir: Path
) -> ChosenPlugin:
    """The plugin `ref` of `stage`, resolved, with its own block of the stage's `settings`
    validated by its config model: one entry of a run config, as `validate_config` reads it."""
    try:
        spec = resolve_for_stage(ref, stage, base_dir)
    except PluginError as exc:
        raise PluginError(f"{origin}: {stage.name}: {exc}") from None
    own = settings.get(spec.name, {})
    if not isinstance(own, dict):
        raise ConfigError(f"{origin}: {stage.name}.{spec.name}: expected a mapping of settings")
    try:
        model = spec.config_model.model_validate(own, context={"base_dir": base_dir})
    except ValidationError as exc:
        raise ConfigError(f"{origin}: {_error_lines(exc, f'{stage.name}.{spec.name}')}") from None
    _require_finite(model.model_dump(), f"{origin}: {stage.name}.{spec.name}")
    return ChosenPlugin(stage, spec, model)


def validate_config(raw: dict[str, Any], origin: str, base_dir: Path) -> LoadedConfig:
    """Validate a raw config dict; resolve every plugin and validate its settings."""
    context = {"base_dir": base_dir}
    try:
        config = RunConfig.model_validate(raw, context=context)
    except ValidationError as exc:
        raise ConfigError(f"{origin}: {_error_lines(exc)}") from None
    chosen: list[ChosenPlugin] = []
    for stage in STAGES:
        block: StageConfig = getattr(config, stage.name)
        try:
            refs = block.plugin_refs()
        except ValueError as exc:
            raise ConfigError(f"{origin}: {stage.name}: {exc}") from None
        settings = block.settings()
        used: set[str] = set()
        for ref in refs:
            plugin = choose_plugin(stage, ref, settings, origin, base_dir)
            if plugin.spec.name in used:
                raise ConfigError(f"{origin}: {stage.name}: plugin '{plugin.spec.name}' is named twice")
            used.add(plugin.spec.name)
            chosen.append(plugin)
        for key in settings:
            if key not in used:
                known = ", ".join(["plugin" if not stage.many else "plugins", *sorted(used)])
                raise ConfigError(f"{origin}: {stage.name}.{key}: unknown key (known: {known})")
    return LoadedConfig(config, chosen, origin, base_dir)


def load_config(path: Path, overrides: list[str] | None = None) -> LoadedConfig:
    """Read, override and validate a run config file."""
    raw = apply_overrides(read_yaml(path), overrides or [])
    return validate_config(raw, str(path), path.resolve().parent)
