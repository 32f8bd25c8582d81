"""Each MEVA camera calibrated from its own traffic (`bench meva --calibration auto`, `bench
calibration`): the annotated vehicle tracks of all its clips pooled (each box's bottom centre,
where the vehicle meets the road, with the boxes for the vehicles' widths) and, where the folder
has it, the camera's frame (`frames/<camera>.png`) for its vertical edges and road lines, through
`calibrate_from_traffic`. The result is written as `<camera>.yaml` and compared with the KRTD
model of the camera's first clip; a camera the evidence does not calibrate keeps its reason."""

import time
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.bench.meva_clips import Clip
from traffic3d.core.calibration.against_truth import compare
from traffic3d.core.calibration.from_traffic import Trajectory, calibrate_from_traffic
from traffic3d.core.errors import CalibrationError, FormatError
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.formats.kpf import read_geom, read_types
from traffic3d.core.formats.krtd import read_krtd


def by_camera(clips: Sequence[Clip]) -> dict[str, list[Clip]]:
    """The clips grouped by camera."""
    cameras: dict[str, list[Clip]] = defaultdict(list)
    for clip in clips:
        cameras[clip.camera].append(clip)
    return dict(cameras)


def camera_trajectories(clips: Sequence[Clip]) -> list[Trajectory]:
    """Every annotated vehicle of the clips as a trajectory of its boxes' bottom centres."""
    out: list[Trajectory] = []
    for clip in clips:
        types = read_types(clip.folder / "types.yml")
        for track_id, track in read_geom(clip.folder / "geom.yml").items():
            if types.get(track_id) == "vehicle":
                b = track.boxes
                bottoms = np.column_stack([(b[:, 0] + b[:, 2]) / 2, b[:, 3]])
                out.append(Trajectory(len(out), track.frames, bottoms, b))
    return out


def camera_frame(data: Path, camera: str, quarter_turns: int = 0) -> np.ndarray | None:
    """The camera's frame, `frames/<camera>.png` under the data folder, turned clockwise
    `quarter_turns` times; None where there is none."""
    path = data / "frames" / f"{camera}.png"
    if not path.is_file():
        return None
    frame = cv2.imread(str(path))
    if frame is None:
        raise FormatError(f"{path}: not a readable image")
    for _ in range(quarter_turns % 4):
        frame = cv2.rotate(frame, cv2.ROTATE_90_CLOCKWISE)
    return frame


def camera_people(clips: Sequence[Clip], every: int = 10) -> list[np.ndarray]:
    """Every annotated person of the clips as their boxes, every `every`-th frame (`bench
    geometry` measures the road plane with them)."""
    out = []
    for clip in clips:
        types = read_types(clip.folder / "types.yml")
        out += [
            t.boxes[::every]
            for i, t in read_geom(clip.folder / "geom.yml").items()
            if types.get(i) == "person"
        ]
    return out


def calibrate_cameras(
    data: Path, clips: Sequence[Clip], out: Path, settings: Mapping[str, Mapping] | None = None
) -> dict[str, dict]:
    """Camera name -> what its calibration gave: `camera_file` (written under `out`) with the
    figures against its KRTD model, or `refused` with the reason; both with the evidence used.

    `settings` are a MEVA template's per-camera ground settings (`cameras:`). A camera whose
    annotations are on its KRTD image turned clockwise `quarter_turns` times (MEVA's G639, filmed
    sideways and annotated upright) is calibrated on the annotations' image: its frame is turned
    to match, and so is its KRTD model before the comparison."""
    out.mkdir(parents=True, exist_ok=True)
    result = {}
    for name, clips_of_camera in sorted(by_camera(clips).items()):
        first = clips_of_camera[0]
        turns = int((settings or {}).get(name, {}).get("quarter_turns", 0))
        trajectories = camera_trajectories(clips_of_camera)
        frame = camera_frame(data, name, turns)
        entry: dict = {
            "clips": len(clips_of_camera),
            "vehicle_tracks": len(trajectories),
            "frame": frame is not None,
        }
        started = time.perf_counter()
        try:
            camera, report = calibrate_from_traffic(trajectories, first.width_px, first.height_px, frame)
        except CalibrationError as exc:
            result[name] = {"refused": str(exc), **entry}
            continue
        path = out / f"{name}.yaml"
        write_camera_yaml(
            path,
            camera,
            "traffic",
            source=f"{len(trajectories)} annotated vehicle tracks",
            notes=report.get("scale_from"),
        )
        sideways = (first.height_px, first.width_px) if turns % 2 else (first.width_px, first.height_px)
        truth = read_krtd(first.folder / "camera.krtd", *sideways).rotated(turns)
        result[name] = {
            "camera_file": str(path),
            **entry,
            "seconds": round(time.perf_counter() - started, 3),
            "focal_from": report.get("focal_from"),
            "focal_rel_spread": report.get("focal_rel_spread"),
            "scale_from": report.get("scale_from"),
            "usable_trajectories": report.get("usable_trajectories"),
            **compare(truth, camera),
        }
    return result
