"""ActEV JSON files: system output, reference, file index and activity index.

System output and reference share one shape; the system's activities also carry
`presenceConf`. Each activity names exactly one file in its `localization`.
"""

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from traffic3d.core.actev.signals import Segments, format_signal, parse_signal
from traffic3d.core.errors import FormatError
from traffic3d.core.formats.text_file import read_json


@dataclass
class Instance:
    """One activity instance of a reference or a system output: its activity, its id, the file it is in, the
    frames it spans (half-open segments) and, for a system's, its presence confidence."""

    activity: str
    activity_id: int
    file: str
    segments: Segments
    conf: float | None = None  # None in a reference

    @property
    def presence(self) -> float:
        """A system instance's presence confidence (the reader requires one of each)."""
        if self.conf is None:
            raise ValueError(
                f"activity {self.activity_id} in {self.file} is a reference: it has no presenceConf"
            )
        return self.conf


@dataclass
class FileEntry:
    """One file of a file index: its frame rate and the frames selected for scoring."""

    framerate: float
    selected: Segments


def _load(path: Path) -> Any:
    return read_json(path, "ActEV")


def read_instances(path: Path, system: bool) -> tuple[list[Instance], list[str]]:
    """Activities and the processed file list of a system output (`system`) or a reference."""
    data = _load(path)
    if not isinstance(data, dict) or not isinstance(data.get("activities"), list):
        raise FormatError(f"{path}: expected an object with an 'activities' list")
    report = data.get("processingReport") or {}
    files = list(report.get("fileStatuses", {}) or data.get("filesProcessed") or [])
    out = []
    for i, item in enumerate(data["activities"]):
        where = f"{path} activities[{i}]"
        try:
            name, activity_id, localization = item["activity"], item["activityID"], item["localization"]
        except (KeyError, TypeError):
            raise FormatError(f"{where}: needs activity, activityID and localization") from None
        if not isinstance(name, str) or not name:
            raise FormatError(f"{where}: activity must be a name (a string)")
        if not isinstance(activity_id, int) or isinstance(activity_id, bool):
            raise FormatError(f"{where}: activityID must be an integer")
        if not isinstance(localization, dict) or len(localization) != 1:
            raise FormatError(f"{where}: localization must name exactly one file")
        ((file, signal),) = localization.items()
        conf = None
        if system:
            conf = item.get("presenceConf")
            if not isinstance(conf, int | float) or isinstance(conf, bool) or not math.isfinite(conf):
                raise FormatError(f"{where}: presenceConf must be a finite number")
            conf = float(conf)
        out.append(Instance(name, activity_id, file, parse_signal(signal, where), conf))
    return out, files


def read_file_index(path: Path) -> dict[str, FileEntry]:
    """A file index (`file-index.json`): each file's frame rate and selected frames; a malformed entry names
    the file and the key."""
    data = _load(path)
    if not isinstance(data, dict):
        raise FormatError(f"{path}: expected an object of file names")
    out = {}
    for name, entry in data.items():
        try:
            framerate, selected = entry["framerate"], entry["selected"]
        except (KeyError, TypeError):
            raise FormatError(f"{path} {name}: needs framerate and selected") from None
        if isinstance(framerate, bool) or not isinstance(framerate, int | float):
            raise FormatError(f"{path} {name}.framerate: must be a number")
        if not math.isfinite(framerate) or framerate <= 0:
            raise FormatError(f"{path} {name}.framerate: {framerate} is not a positive frame rate")
        out[name] = FileEntry(float(framerate), parse_signal(selected, f"{path} {name}.selected"))
    return out


def read_activity_index(path: Path) -> list[str]:
    """An activity index (`activity-index.json`): the names of the activities to score."""
    data = _load(path)
    if not isinstance(data, dict):
        raise FormatError(f"{path}: expected an object of activity names")
    return list(data)


def system_output(instances: list[Instance], files: list[str]) -> dict[str, Any]:
    """The system-output JSON for these instances (every file reported as processed)."""
    return {
        "filesProcessed": files,
        "processingReport": {
            "fileStatuses": {f: {"status": "success", "message": ""} for f in files},
            "siteSpecific": {},
        },
        "activities": [_activity(i) for i in instances],
    }


def reference(instances: list[Instance], files: list[str]) -> dict[str, Any]:
    """A reference document (`filesProcessed` and `activities`) of these instances."""
    return {"filesProcessed": files, "activities": [_activity(i) for i in instances]}


def _activity(instance: Instance) -> dict[str, Any]:
    out: dict[str, Any] = {
        "activity": instance.activity,
        "activityID": instance.activity_id,
        "localization": {instance.file: format_signal(instance.segments)},
    }
    if instance.conf is not None:
        out["presenceConf"] = instance.conf
    return out


def file_index(entries: dict[str, FileEntry]) -> dict[str, Any]:
    """A file index document of these files, as `read_file_index` reads it."""
    return {
        name: {"framerate": e.framerate, "selected": format_signal(e.selected)} for name, e in entries.items()
    }


def activity_index(names: list[str]) -> dict[str, Any]:
    """An activity index document naming these activities."""
    return {name: {} for name in names}


def write_json(path: Path, data: Any) -> None:
    """Write an ActEV document as JSON, indented as the official tools write theirs."""
    path.write_text(json.dumps(data, indent=1))
