"""The clips of a folder laid out like the shared MEVA set: one folder per clip (`geom.yml`,
`types.yml`, `activities.yml`, `camera.krtd`), a `clips.csv` with each clip's frame size, and
optionally `frames/<camera>.png`, one frame of each camera. A clip's length comes from its name
(date.HH-MM-SS.HH-MM-SS.site.camera) at MEVA's 30 fps."""

import csv
import re
from dataclasses import dataclass
from pathlib import Path

from traffic3d.core.errors import FormatError

FPS = 30.0
_CLIP_TIME = re.compile(r"\.(\d\d)-(\d\d)-(\d\d)\.(\d\d)-(\d\d)-(\d\d)\.")


@dataclass
class Clip:
    """One MEVA clip: its name, folder, camera and frame size and count."""

    name: str
    folder: Path
    camera: str
    width_px: int
    height_px: int
    frames: int


def clip_seconds(name: str) -> float:
    """A clip's length in seconds, from the start and end times in its name."""
    match = _CLIP_TIME.search(name)
    if not match:
        raise FormatError(
            f"clip name {name!r} has no start and end time (date.HH-MM-SS.HH-MM-SS.site.camera)"
        )
    h0, m0, s0, h1, m1, s1 = map(int, match.groups())
    return (h1 * 3600 + m1 * 60 + s1) - (h0 * 3600 + m0 * 60 + s0)


def discover(data: Path) -> list[Clip]:
    """Every clip of a MEVA folder, with its frame size from `clips.csv`; a folder not laid out so is
    named."""
    table = data / "clips.csv"
    if not table.is_file():
        raise FormatError(f"{data} has no clips.csv (one row per clip with its frame_size)")
    sizes = {}
    with table.open() as f:
        for row in csv.DictReader(f):
            match = re.match(r"\s*(\d+)x(\d+)", row.get("frame_size", ""))
            if not match:
                raise FormatError(f"{table}: clip {row.get('clip')} has no frame_size WxH")
            sizes[row["clip"]] = (int(match.group(1)), int(match.group(2)))
    clips = []
    for folder in sorted(p for p in data.iterdir() if (p / "geom.yml").is_file()):
        if folder.name not in sizes:
            raise FormatError(f"{table} has no row for clip {folder.name}")
        width, height = sizes[folder.name]
        frames = round(clip_seconds(folder.name) * FPS)
        clips.append(Clip(folder.name, folder, folder.name.rsplit(".", 1)[-1], width, height, frames))
    if not clips:
        raise FormatError(f"{data} holds no clip folders (with geom.yml)")
    return clips
