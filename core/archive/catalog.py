"""The runs of an archive folder.

An archive is any folder holding run directories at any depth (each with its `manifest.json`).
A run's camera is the first folder under the archive when runs are laid out as
`<camera>/<anything>/<run>` (what `traffic3d fleet` writes: `<camera>/<YYYY-MM-DD>/<run>`), else
the run folder's own name. Only completed runs are queryable: their logs are Arrow IPC files;
the others are listed with their status and left out.
"""

from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from traffic3d.core.errors import ConfigError
from traffic3d.core.runtime.manifest import MANIFEST, Manifest, RunStatus, read_manifest


@dataclass(frozen=True)
class ArchivedRun:
    run_id: str  # the run directory relative to the archive, with / between folders
    camera: str
    directory: Path
    manifest: Manifest

    @property
    def completed(self) -> bool:
        return self.manifest.status == RunStatus.COMPLETED

    @property
    def started_at(self) -> datetime:
        return datetime.fromisoformat(self.manifest.started_at)


def find_runs(archive: Path) -> list[ArchivedRun]:
    archive = Path(archive)
    if not archive.is_dir():
        raise ConfigError(f"archive {archive} is not a folder")
    runs = []
    for manifest_path in sorted(archive.rglob(MANIFEST)):
        directory = manifest_path.parent
        relative = directory.relative_to(archive)
        parts = relative.parts or (directory.name,)
        camera = parts[0] if len(parts) >= 2 else parts[-1]
        runs.append(ArchivedRun("/".join(parts), camera, directory, read_manifest(directory)))
    if not runs:
        raise ConfigError(f"archive {archive} holds no run directory (no {MANIFEST} below it)")
    return runs
