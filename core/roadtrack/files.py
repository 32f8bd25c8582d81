"""RoadTrack's files: sequence folders, ground truth of stopped vehicles, and cameras.

    <data>/sequences/{P,N}/<MM-DD_HH_<camera>_<start>>/det.txt   detections (MOT columns)
    <data>/sequences/P/<seq>/gt.txt   frame,id,x,y,w,h,visibility,class (frames from 1)
    <data>/cameras.json               per camera: image_to_bev, bev_px_per_m, ignore_regions_xyxy

Frames are converted to the project's 0-based frames here and nowhere else.

The ground truth runs one frame behind the detections and the video. Its boxes were drawn from
the detections: 104,170 of the 113,485 boxes in gt.txt (92 %) are exactly the box that det.txt
gives one frame earlier (62,446, 55 %, at the same frame: most of these vehicles are at rest).
det.txt itself counts from 1, as the README says: on the one video, YOLOX-nano's boxes of the
moving vehicles match det.txt's at the next frame number (mean IoU 0.62 against 0.34 and 0.39
at the same and the second). Both files are read as they are, frames as written, because that is
how the benchmark scores every method, the published one included; scored one frame later, our
DEV result has one false positive fewer and a latency 0.45 frames longer.
"""

import math
from dataclasses import dataclass
from pathlib import Path

from traffic3d.core.errors import FormatError, validation_line
from traffic3d.core.formats.camera_yaml import ImageSize
from traffic3d.core.formats.frame_numbers import MAX_FRAME
from traffic3d.core.formats.homography_yaml import HomographyFile, Obtained
from traffic3d.core.formats.text_file import read_json, read_text

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class Sequence:
    """One RoadTrack sequence: its folder, its camera, and whether it comes from the positive set (it holds
    stopped vehicles)."""

    name: str
    folder: Path
    camera: str
    positive: bool  # from the P folder: holds stopped vehicles

    @property
    def detections(self) -> Path:
        """The sequence's detections (`det.txt`, MOTChallenge format)."""
        return self.folder / "det.txt"

    @property
    def ground_truth(self) -> Path:
        """The sequence's stopped vehicles (`gt.txt`)."""
        return self.folder / "gt.txt"


def camera_of(name: str) -> str:
    """The camera id (the `K...` part) of a sequence name `MM-DD_HH_<camera>_<start>`."""
    parts = name.split("_")
    if len(parts) != 4 or not parts[2]:
        raise FormatError(f"sequence {name!r} is not named MM-DD_HH_<camera>_<start>")
    return parts[2]


def discover(data: Path) -> list[Sequence]:
    """Every sequence under `data/sequences/{P,N}`, sorted by folder and name."""
    out = []
    for kind in ("P", "N"):
        folder = data / "sequences" / kind
        if not folder.is_dir():
            raise FormatError(f"{data} has no sequences/{kind} folder (a RoadTrack data set has P and N)")
        for seq in sorted(p for p in folder.iterdir() if p.is_dir()):
            if not (seq / "det.txt").is_file():
                raise FormatError(f"{seq} has no det.txt")
            if kind == "P" and not (seq / "gt.txt").is_file():
                raise FormatError(f"{seq} has no gt.txt")
            out.append(Sequence(seq.name, seq, camera_of(seq.name), kind == "P"))
    if not out:
        raise FormatError(f"{data}/sequences holds no sequence folders")
    return out


def _number(path: Path, line_no: int, text: str, value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise FormatError(f"{path} line {line_no}: {value!r} is not a number: {text[:60]!r}") from None
    if not math.isfinite(number):
        raise FormatError(f"{path} line {line_no}: {value!r} is not a finite number")
    return number


def read_ground_truth(path: Path) -> dict[int, dict[int, Box]]:
    """gt.txt as {vehicle id: {frame (0-based): (x1, y1, x2, y2)}}."""
    out: dict[int, dict[int, Box]] = {}
    text = read_text(path, "ground-truth")
    for line_no, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        parts = line.split(",")
        if len(parts) < 6:
            raise FormatError(f"{path} line {line_no}: expected frame,id,x,y,w,h,...: {line[:60]!r}")
        frame, vid, x, y, w, h = (_number(path, line_no, line, v) for v in parts[:6])
        if not (1 <= frame <= MAX_FRAME) or frame != int(frame) or w <= 0 or h <= 0:
            raise FormatError(
                f"{path} line {line_no}: frame must be a whole number in 1..{MAX_FRAME} and the box non-empty"
            )
        out.setdefault(int(vid), {})[int(frame) - 1] = (x, y, x + w, y + h)
    return out


def last_frame(path: Path) -> int:
    """The largest 0-based frame named in a MOT-columns file (det.txt or gt.txt), -1 if empty."""
    last = 0
    for line_no, line in enumerate(read_text(path, "MOT").splitlines(), 1):
        if line.strip():
            frame = _number(path, line_no, line, line.replace(",", " ").split()[0])
            if not (1 <= frame <= MAX_FRAME):
                raise FormatError(f"{path} line {line_no}: frame {frame:g} is outside 1..{MAX_FRAME}")
            last = max(last, int(frame))
    return last - 1


def read_cameras(path: Path, width_px: int, height_px: int) -> dict[str, HomographyFile]:
    """cameras.json as one homography file per camera (an image of width_px x height_px)."""
    raw = read_json(path, "cameras")
    if not isinstance(raw, dict):
        raise FormatError(f"{path}: expected a mapping from camera id to its homography")
    out = {}
    for camera, entry in raw.items():
        try:
            out[camera] = HomographyFile(
                image_to_road=entry["image_to_bev"],
                units_per_m=entry["bev_px_per_m"],
                image=ImageSize(width_px=width_px, height_px=height_px),
                ignore_regions_px=entry.get("ignore_regions_xyxy") or [],
                obtained=Obtained(method="homography", source=f"{path} ({camera})"),
            )
        except (KeyError, TypeError, ValueError) as error:
            raise FormatError(f"{path}: camera {camera}: {validation_line(error)}") from None
    return out
