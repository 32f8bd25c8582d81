"""KPF annotations (MEVA): per-frame boxes (`geom.yml`), object types (`types.yml`) and
activities (`activities.yml`), in both dialects MEVA uses:

    kitware (flow style):   - { geom: {id1: 5022, id0: 1, ts0: 1511, ts1: 50.37, g0: 682 425 713 511, keyframe: true } }
    training (dict style):  - {'geom': {'g0': '144 913 813 1079', 'id0': 1, 'id1': 12, 'keyframe': True, 'ts0': 889}}

Box files run to tens of thousands of lines, so `geom` lines are read with one regular
expression per field rather than a YAML parser; types and activities are small and go through
PyYAML. Frames (`ts0`) count from 0, as in the project.
"""

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from traffic3d.core.actev.names import canonical
from traffic3d.core.errors import FormatError
from traffic3d.core.formats.frame_numbers import frame_number
from traffic3d.core.formats.text_file import read_text

_KEY = r"['\"]?{}['\"]?\s*:\s*"
_ID1 = re.compile(_KEY.format("id1") + r"['\"]?(-?\d+)")
_TS0 = re.compile(_KEY.format("ts0") + r"['\"]?(-?\d+)")
_G0 = re.compile(_KEY.format("g0") + r"['\"]?\s*(-?[\d.]+)\s+(-?[\d.]+)\s+(-?[\d.]+)\s+(-?[\d.]+)")
_IS_GEOM = re.compile(r"^\s*-\s*\{\s*['\"]?geom['\"]?\s*:")


@dataclass
class BoxTrack:
    """One annotated object: its frames (increasing) and boxes x1 y1 x2 y2 in pixels."""

    track_id: int
    frames: np.ndarray  # (N,) int64
    boxes: np.ndarray  # (N, 4) float64

    def interpolated(self) -> "BoxTrack":
        """Boxes on every frame from the first to the last, linearly between annotated ones."""
        every = np.arange(self.frames[0], self.frames[-1] + 1)
        if len(every) == len(self.frames):
            return self
        boxes = np.column_stack([np.interp(every, self.frames, self.boxes[:, k]) for k in range(4)])
        return BoxTrack(self.track_id, every, boxes)


@dataclass
class Actor:
    """One actor of a KPF activity: its track and the frames it takes part in (inclusive)."""

    track_id: int
    start_frame: int
    end_frame: int


@dataclass
class Activity:
    """One KPF activity: its id, canonical ActEV name, inclusive frame span and actors."""

    activity_id: int
    name: str  # canonical ActEV name
    start_frame: int  # inclusive
    end_frame: int  # inclusive
    actors: list[Actor] = field(default_factory=list)


def read_geom(path: Path) -> dict[int, BoxTrack]:
    """Every object's boxes, sorted by frame (a frame annotated twice keeps its last box)."""
    ids, frames, boxes = [], [], []
    for number, line in enumerate(read_text(path, "KPF").splitlines(), 1):
        if not _IS_GEOM.match(line):
            continue
        id1, ts0, g0 = _ID1.search(line), _TS0.search(line), _G0.search(line)
        if not (id1 and ts0 and g0):
            missing = [k for k, m in (("id1", id1), ("ts0", ts0), ("g0", g0)) if not m]
            raise FormatError(f"{path} line {number}: geom record without {', '.join(missing)}")
        where = f"{path} line {number}"
        ids.append(int(id1.group(1)))
        frames.append(frame_number(int(ts0.group(1)), f"{where} ts0"))
        try:
            box = [float(g) for g in g0.groups()]
        except ValueError:
            box = [math.nan]
        if not all(math.isfinite(v) for v in box):
            raise FormatError(f"{where}: g0 is not four finite numbers")
        boxes.append(box)
    if not ids:
        return {}
    ids_a, frames_a, boxes_a = np.array(ids, np.int64), np.array(frames, np.int64), np.array(boxes)
    order = np.lexsort((frames_a, ids_a))
    ids_a, frames_a, boxes_a = ids_a[order], frames_a[order], boxes_a[order]
    tracks = {}
    for track_id, start, count in zip(*np.unique(ids_a, return_index=True, return_counts=True), strict=True):
        f, b = frames_a[start : start + count], boxes_a[start : start + count]
        keep = np.append(f[1:] != f[:-1], True)  # last of repeated frames
        tracks[int(track_id)] = BoxTrack(int(track_id), f[keep], b[keep])
    return tracks


def _records(path: Path, key: str) -> list[tuple[int, dict]]:
    out = []
    for number, line in enumerate(read_text(path, "KPF").splitlines(), 1):
        text = line.strip()
        if not text.startswith("-"):
            continue
        try:
            item = yaml.safe_load(text)
        except yaml.YAMLError:
            raise FormatError(f"{path} line {number}: not a KPF record") from None
        if isinstance(item, list) and item and isinstance(item[0], dict) and key in item[0]:
            out.append((number, item[0][key]))
    return out


def read_types(path: Path) -> dict[int, str]:
    """Object id to its most likely type (`cset3`), e.g. 'vehicle' or 'person'."""
    types = {}
    for number, record in _records(path, "types"):
        try:
            cset = record["cset3"]
            types[int(record["id1"])] = max(cset, key=cset.get)
        except (KeyError, TypeError, ValueError, OverflowError):
            raise FormatError(f"{path} line {number}: types record without id1 and cset3") from None
    return types


def _span(timespan, where: str) -> tuple[int, int]:
    try:
        start, end = timespan[0]["tsr0"]
    except (KeyError, TypeError, ValueError, IndexError):
        raise FormatError(f"{where}: timespan without tsr0 [start, end]") from None
    start, end = frame_number(start, f"{where} tsr0"), frame_number(end, f"{where} tsr0")
    if end < start:
        raise FormatError(f"{where}: timespan tsr0 [{start}, {end}] ends before it starts")
    return start, end


def read_activities(path: Path) -> list[Activity]:
    """Every activity of a KPF `activities.yml`, named by its most likely label; a malformed record names the
    file and line."""
    activities = []
    for number, record in _records(path, "act"):
        where = f"{path} line {number}"
        try:
            names = record["act2"]
            name = canonical(max(names, key=names.get))
            activity_id = int(record["id2"])
        except (KeyError, TypeError, ValueError, OverflowError):
            raise FormatError(f"{where}: activity without act2 and id2") from None
        start, end = _span(record.get("timespan"), where)
        actors = []
        for a in record.get("actors") or []:
            if not isinstance(a, dict) or not isinstance(a.get("id1"), int) or isinstance(a.get("id1"), bool):
                raise FormatError(f"{where}: actor without an integer id1")
            actors.append(Actor(a["id1"], *_span(a.get("timespan"), where)))
        activities.append(Activity(activity_id, name, start, end, actors))
    return activities


def boxes_by_frame(
    geom: Path, types: Path, object_types: set[str]
) -> dict[int, list[tuple[int, tuple[float, float, float, float]]]]:
    """Every annotated object of these types, frame -> [(id, box)], boxes linearly interpolated
    between the annotated frames."""
    kinds = read_types(types)
    out: dict[int, list[tuple[int, tuple[float, float, float, float]]]] = {}
    for track_id, track in read_geom(geom).items():
        if kinds.get(track_id) not in object_types:
            continue
        full = track.interpolated()
        for frame, box in zip(full.frames.tolist(), full.boxes.tolist(), strict=True):
            out.setdefault(frame, []).append((track_id, tuple(box)))
    return out
