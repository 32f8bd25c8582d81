"""The run directory's `manifest.json`: what ran, with what, how far it got.

Rewritten atomically (write then rename) after every committed chunk, so after a crash it
always names the last frame whose records are in every log.
"""

import json
import os
from datetime import UTC, datetime
from enum import StrEnum
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from traffic3d.core import __version__
from traffic3d.core.errors import FormatError, validation_line
from traffic3d.core.formats.text_file import read_json
from traffic3d.schemas import SCHEMA_VERSION

MANIFEST = "manifest.json"


class RunStatus(StrEnum):
    """Where a run stands: running, completed, interrupted (Ctrl-C or a signal) or failed."""

    RUNNING = "running"
    COMPLETED = "completed"
    INTERRUPTED = "interrupted"
    FAILED = "failed"


class PluginEntry(BaseModel):
    """A plugin as a run used it: how it was named, its name, version and origin, and for a file plugin the
    hash of its code."""

    ref: str
    name: str
    version: str
    origin: str
    code_sha256: str | None = Field(None, description="a file plugin's code, as the run imported it")


class SourceEntry(BaseModel):
    """The source as a run read it: its description, frame rate, size, and whether it is live."""

    model_config = ConfigDict(allow_inf_nan=False)
    description: str
    fps: float
    width_px: int
    height_px: int
    live: bool


class Manifest(BaseModel):
    """A run directory's `manifest.json`: the resolved config, the plugins, each stage's config hash, the
    source, the last committed frame, the counts and the run's status."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    traffic3d_version: str = __version__
    schema_version: int = SCHEMA_VERSION
    config: dict[str, Any]
    config_file: str
    plugins: dict[str, list[PluginEntry]]
    stage_hashes: dict[str, str]
    first_stage: str = Field(
        "detector", description="the stage this run computed from; logs before it were reused"
    )
    reused_from: str | None = Field(None, description="the run directory whose upstream logs were reused")
    source: SourceEntry | None = None
    started_at: str = Field(default_factory=lambda: datetime.now(UTC).isoformat())
    ended_at: str | None = None
    status: RunStatus = RunStatus.RUNNING
    committed_frame: int | None = Field(None, description="last frame whose records are in every log")
    frames: int = 0
    counts: dict[str, int] = Field(default_factory=dict)
    seconds: float = 0.0
    runtime: dict[str, Any] = Field(
        default_factory=dict, description="latency percentiles, dropped and failed frames, workers"
    )

    def finish(self, status: RunStatus) -> None:
        """Mark the run ended with `status`, now."""
        self.status = status
        self.ended_at = datetime.now(UTC).isoformat()


def write_manifest(run_dir: Path, manifest: Manifest) -> None:
    """Write the manifest through a temporary file renamed over the old one, so that a crash never leaves half
    a manifest."""
    path = run_dir / MANIFEST
    tmp = path.with_suffix(".json.tmp")
    try:
        tmp.write_text(json.dumps(manifest.model_dump(mode="json"), indent=2))
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise FormatError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def read_manifest(run_dir: Path) -> Manifest:
    """The manifest of a run directory; a missing, malformed or other-version manifest names the file."""
    path = run_dir / MANIFEST
    if not path.is_file():
        raise FormatError(f"{run_dir} is not a run directory (no {MANIFEST})")
    data = read_json(path, "manifest")
    if not isinstance(data, dict):
        raise FormatError(f"{path}: expected a JSON object")
    version = data.get("schema_version")
    if version != SCHEMA_VERSION or isinstance(version, bool):
        if version is None:
            written = "no schema_version"
        elif isinstance(version, int) and not isinstance(version, bool):
            written = f"record schema version {version}"
        else:
            written = f"schema_version {json.dumps(version)} (not an integer)"
        raise FormatError(
            f"{path}: written with {written}, this traffic3d reads record schema version {SCHEMA_VERSION}"
        )
    try:
        return Manifest.model_validate(data)
    except ValidationError as exc:
        raise FormatError(f"{path}: {validation_line(exc)}") from None
