"""The fleet file of `traffic3d fleet FLEET.yaml`:

    archive: runs/fleet                  # each camera's runs go to <archive>/<camera>/<date>/run
    base: configs/cdnet-highway.yaml     # the run config every camera starts from (optional)
    cameras:
      - name: north
        config: configs/north.yaml       # its own run config instead of the base (optional)
        set: ["source.path=videos/north.mp4", "projector.ground.camera=cameras/north.yaml"]
      - name: south
        set: ["source.path=videos/south.mp4"]
    inputs: ["videos/*.mp4"]             # more cameras: one per file, named by its stem, from base
    engine:
      address: null                      # a Ray cluster to join; default a local Ray
      cpus_per_camera: 1.0
      max_restarts: 3                    # a camera's actor that dies is restarted and resumes

`set` entries are `--set` overrides (KEY=VALUE); relative paths in the fleet file resolve
against its folder.
"""

import re
from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from traffic3d.core.errors import ConfigError, validation_line
from traffic3d.core.formats.text_file import read_text
from traffic3d.core.runtime.config import paths_from
from traffic3d.core.runtime.config_paths import ConfigFile, ConfigPath

CAMERA_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


class CameraEntry(BaseModel):
    """One camera of a fleet: its folder name in the archive, and its own config or overrides of the base
    config."""

    model_config = ConfigDict(extra="forbid")
    name: str = Field(description="the camera's folder in the archive")
    config: ConfigFile | None = None
    set: list[str] = Field(default_factory=list, description="--set overrides of its run config")

    @model_validator(mode="after")
    def _name(self) -> "CameraEntry":
        if not CAMERA_NAME.match(self.name):
            raise ValueError(f"camera name {self.name!r}: letters, digits, '_', '-' and '.', at most 64")
        return self


class EngineConfig(BaseModel):
    """Where and how the fleet runs: a Ray cluster's address or a local Ray, CPUs a camera, and how often a
    dead actor is restarted."""

    model_config = ConfigDict(extra="forbid")
    address: str | None = Field(
        None, description="a Ray cluster to join (ray.init(address)); None: a local Ray"
    )
    cpus_per_camera: float = Field(1.0, gt=0, le=64)
    max_restarts: int = Field(3, ge=0, le=100)
    local_cpus: int | None = Field(None, ge=1, description="CPUs of the local Ray (default: all)")


class FleetFile(BaseModel):
    """A fleet file: the archive folder, the base run config, and the cameras (listed, or one per file matched
    by `inputs`)."""

    model_config = ConfigDict(extra="forbid")
    archive: ConfigPath
    base: ConfigFile | None = None
    cameras: list[CameraEntry] = Field(default_factory=list)
    inputs: list[str] = Field(default_factory=list, description="glob patterns: one camera per file")
    engine: EngineConfig = Field(default_factory=EngineConfig)

    @model_validator(mode="after")
    def _complete(self) -> "FleetFile":
        if any(c.config is None for c in self.cameras) and self.base is None:
            raise ValueError("a camera without its own config needs a base config")
        if self.inputs and self.base is None:
            raise ValueError("inputs need a base config")
        return self


def read_fleet(path: Path) -> tuple[FleetFile, list[CameraEntry]]:
    """The fleet file and every camera it names (the listed ones, then one per input file)."""
    path = Path(path)
    try:
        raw = yaml.safe_load(read_text(path, "fleet", ConfigError))
    except yaml.YAMLError as exc:
        raise ConfigError(f"fleet file {path}: malformed YAML: {str(exc).splitlines()[0]}") from None
    try:
        fleet = FleetFile.model_validate(raw, context={"base_dir": path.resolve().parent})
    except ValidationError as exc:
        raise ConfigError(f"fleet file {path}: {validation_line(exc)}") from None
    folder = path.resolve().parent
    cameras = [c.model_copy(update={"set": paths_from(c.set, folder)}) for c in fleet.cameras]
    for pattern in fleet.inputs:
        matches = (
            sorted(folder.glob(pattern))
            if not Path(pattern).is_absolute()
            else sorted(Path("/").glob(pattern[1:]))
        )
        if not matches:
            raise ConfigError(f"fleet file {path}: inputs: {pattern!r} matches no file")
        for match in matches:
            cameras.append(CameraEntry(name=match.stem, set=[f"source.path={match}"]))
    names = [c.name for c in cameras]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})[0]
        raise ConfigError(f"fleet file {path}: camera {twice!r} is named twice")
    if not cameras:
        raise ConfigError(f"fleet file {path}: no camera (give cameras or inputs)")
    return fleet, cameras
