"""Each MEVA camera calibrated from what its clips show (`bench meva --calibration auto|people`,
`bench calibration`). From its traffic: the annotated vehicle tracks of all its clips pooled (each
box's bottom centre, where the vehicle meets the road, with the boxes for the vehicles' widths)
and, where the folder has it, the camera's frame (`frames/<camera>.png`) for its vertical edges
and road lines, through `calibrate_from_traffic`. From its people: the annotated people of all
its clips, through `calibrate_from_people` with the KRTD model's lens. The result is written as
`<camera>.yaml` and compared with the KRTD model of the camera's first clip; a camera the
evidence does not calibrate keeps its reason."""

import time
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.bench.meva_clips import Clip
from traffic3d.core.calibration.against_truth import compare
from traffic3d.core.calibration.from_people import calibrate_from_people
from traffic3d.core.calibration.from_traffic import Trajectory, calibrate_from_traffic
from traffic3d.core.errors import CalibrationError, ConfigError, FormatError
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.formats.kpf import read_geom, read_types
from traffic3d.core.formats.krtd import read_krtd
from traffic3d.core.geometry.stature import road_height_m, standing


def by_camera(clips: Sequence[Clip]) -> dict[str, list[Clip]]:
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


EVIDENCE = ("traffic", "people")
REPORTED = {  # what each calibration's report gives the bench's entry
    "traffic": ("focal_from", "focal_rel_spread", "scale_from", "usable_trajectories"),
    "people": ("people", "boxes", "focal_rel_spread", "stature_iqr_m"),
}


def camera_people(clips: Sequence[Clip], every: int = 10) -> list[np.ndarray]:
    """Every annotated person of the clips as their boxes, every `every`-th frame."""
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
    data: Path,
    clips: Sequence[Clip],
    out: Path,
    settings: Mapping[str, Mapping] | None = None,
    evidence: str = "traffic",
) -> dict[str, dict]:
    """Camera name -> what its calibration gave: `camera_file` (written under `out`) with the
    figures against its KRTD model, or `refused` with the reason; both with the evidence used.

    `evidence` "traffic": the vehicle tracks and the frame (`calibrate_from_traffic`); "people":
    the people standing in the annotations (`calibrate_from_people`), through the KRTD model's
    lens (what three straight edges clicked on the labelling page give: within 0.5 % of it on
    G638 and G328, README), whose height is also compared with the plane that makes the people
    1.70 m through the KRTD model (`people_plane_height_m`: MEVA's z = 0 is not every camera's road).

    `settings` are a MEVA template's per-camera ground settings (`cameras:`). A camera whose
    annotations are on its KRTD image turned clockwise `quarter_turns` times (MEVA's G639, filmed
    sideways and annotated upright) is calibrated on the annotations' image: its frame is turned
    to match, and so is its KRTD model before the comparison."""
    if evidence not in EVIDENCE:
        raise ConfigError(f"calibration evidence {evidence!r}: one of {', '.join(EVIDENCE)}")
    out.mkdir(parents=True, exist_ok=True)
    result = {}
    for name, clips_of_camera in sorted(by_camera(clips).items()):
        first = clips_of_camera[0]
        turns = int((settings or {}).get(name, {}).get("quarter_turns", 0))
        sideways = (first.height_px, first.width_px) if turns % 2 else (first.width_px, first.height_px)
        truth = read_krtd(first.folder / "camera.krtd", *sideways).rotated(turns)
        started = time.perf_counter()
        try:
            if evidence == "people":
                people = camera_people(clips_of_camera)
                entry: dict = {"clips": len(clips_of_camera), "people_tracks": len(people)}
                camera, report = calibrate_from_people(
                    people, first.width_px, first.height_px, truth.distortion
                )
                source, notes = f"{report['boxes']} boxes of {report['people']} annotated people", None
            else:
                trajectories = camera_trajectories(clips_of_camera)
                frame = camera_frame(data, name, turns)
                entry = {
                    "clips": len(clips_of_camera),
                    "vehicle_tracks": len(trajectories),
                    "frame": frame is not None,
                }
                camera, report = calibrate_from_traffic(trajectories, first.width_px, first.height_px, frame)
                source, notes = f"{len(trajectories)} annotated vehicle tracks", report.get("scale_from")
        except CalibrationError as exc:
            result[name] = {"refused": str(exc), **entry}
            continue
        path = out / f"{name}.yaml"
        write_camera_yaml(path, camera, evidence, source=source, notes=notes)
        result[name] = {
            "camera_file": str(path),
            **entry,
            "seconds": round(time.perf_counter() - started, 3),
            **{k: report.get(k) for k in REPORTED[evidence]},
            **compare(truth, camera),
        }
        if evidence == "people":
            result[name].update(_against_people_plane(truth, camera, people, first))
    return result


def _against_people_plane(truth, camera, people: list[np.ndarray], clip: Clip) -> dict:
    """The height of the KRTD camera above the plane that makes its people 1.70 m, and the
    calibrated camera's height against it (None where no plane does)."""
    boxes = np.vstack([b[standing(b, clip.width_px, clip.height_px)] for b in people])
    try:
        plane = float(truth.centre_m[2]) - road_height_m(truth, boxes)
    except CalibrationError:
        return {"people_plane_height_m": None, "height_rel_error_vs_people_plane": None}
    return {
        "people_plane_height_m": round(plane, 3),
        "height_rel_error_vs_people_plane": round(abs(camera.centre_m[2] / plane - 1), 4),
    }
