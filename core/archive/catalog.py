"""The runs of an archive folder.

An archive is any folder holding run directories at any depth (each with its `manifest.json`).
A run's camera is the first folder under the archive when runs are laid out as
`<camera>/<anything>/<run>` (what `traffic3d fleet` writes: `<camera>/<YYYY-MM-DD>/<run>`), else
the run folder's own name. Only completed runs are queryable: their logs are Arrow IPC files;
the others are listed with their status and left out.

A run whose manifest cannot be read (damaged, or written by a traffic3d of another record schema
version) does not stop the archive: `scan_archive` lists it apart with its reason, and
`find_runs` leaves it out with a one-line warning naming it, so that one bad run of years of
them neither hides the others nor goes unsaid.
"""

import warnings
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from traffic3d.core.errors import ConfigError, FormatError, Traffic3dWarning
from traffic3d.core.runtime.manifest import MANIFEST, Manifest, RunStatus, read_manifest


@dataclass(frozen=True)
class ArchivedRun:
    """A run of an archive whose manifest could be read: its id (its folder relative to the archive), its
    camera and its manifest."""

    run_id: str  # the run directory relative to the archive, with / between folders
    camera: str
    directory: Path
    manifest: Manifest

    @property
    def completed(self) -> bool:
        """Whether the run completed (its logs are whole Arrow files)."""
        return self.manifest.status == RunStatus.COMPLETED

    @property
    def started_at(self) -> datetime:
        """When the run started, from its manifest."""
        return datetime.fromisoformat(self.manifest.started_at)


@dataclass(frozen=True)
class UnreadableRun:
    """A run of an archive whose manifest could not be read, and why: left out of queries and pages, listed
    with its problem."""

    run_id: str
    camera: str
    directory: Path
    reason: str  # the manifest's error, one line


def scan_archive(archive: Path, allow_empty: bool = False) -> tuple[list[ArchivedRun], list[UnreadableRun]]:
    """Every run directory below `archive`: those whose manifest reads, and those whose does not
    (none at all is an error unless `allow_empty`: a page waiting for a fleet's first runs)."""
    archive = Path(archive)
    if not archive.is_dir():
        raise ConfigError(f"archive {archive} is not a folder")
    runs, unreadable = [], []
    for manifest_path in sorted(archive.rglob(MANIFEST)):
        directory = manifest_path.parent
        relative = directory.relative_to(archive)
        parts = relative.parts or (directory.name,)
        run_id, camera = "/".join(parts), parts[0] if len(parts) >= 2 else parts[-1]
        try:
            runs.append(ArchivedRun(run_id, camera, directory, read_manifest(directory)))
        except FormatError as exc:
            unreadable.append(UnreadableRun(run_id, camera, directory, str(exc)))
    if not runs and not unreadable and not allow_empty:
        raise ConfigError(f"archive {archive} holds no run directory (no {MANIFEST} below it)")
    return runs, unreadable


def open_archive(archive: Path, allow_empty: bool = False) -> tuple[list[ArchivedRun], list[UnreadableRun]]:
    """`scan_archive`, with a warning for each run left out; an archive with no readable run is an
    error naming the first one's reason (unless `allow_empty`)."""
    runs, unreadable = scan_archive(archive, allow_empty)
    for run in unreadable:
        warnings.warn(f"run {run.run_id} left out: {run.reason}", Traffic3dWarning, stacklevel=3)
    if not runs and not allow_empty:
        raise ConfigError(
            f"archive {archive}: no run can be read ({len(unreadable)} tried; {unreadable[0].reason})"
        )
    return runs, unreadable


def find_runs(archive: Path, allow_empty: bool = False) -> list[ArchivedRun]:
    """The runs of `archive` whose manifest reads (`open_archive`)."""
    return open_archive(archive, allow_empty)[0]
