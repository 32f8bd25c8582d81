"""`traffic3d bench speed-accuracy --brno DIR -o OUT`: speed accuracy against LiDAR
(BrnoCompSpeed), with the published calibrations and with ours.

1. **Reproduced**: every published system's own result file through our rewrite of the official
   evaluation (`core/brnocompspeed/scoring.py`), in both modes, against `anchors.json` when the
   folder has it.
2. **Calibrations**, each scored on the same published image tracks with our geometry
   (`Camera.back_project`), median mode:
   - `published`: the published OptCalib calibration converted into our camera model;
   - `assisted`: `traffic3d calibrate` on the lines the dataset's authors labelled on the still
     (lane dividers, surveyed segments; scale and focal length from every surveyed distance);
   - `auto`: `calibrate_from_traffic` on the first `minutes` of tracks and the still, nothing
     else (scale from the lanes at `LANE_WIDTH_M`); cameras where the evidence is not enough are
     refused, with the reason, and count as recall 0;
   - `auto_level_one_distance`: the same with the horizon taken as level and the scale from one
     surveyed distance along the road (the issue's "one known distance if the user gives it");
   - `auto_level_two_distances`: the same with one surveyed distance along the road and one
     across it, which fix the focal length too (what `calibrate --auto --level --known A --known
     B` does);
   - `auto_surveyed_distances`: the tracks and the still with every surveyed distance (what the
     assisted calibration has besides its labelled lines), no horizon assumed: the distances fit
     the focal length, and where the still's edges give no horizon, its angle too.

Writes `OUT/speed-accuracy.json` and, per calibration and video, a result file in the dataset's
format (`OUT/results/<calibration>/<video>/system_traffic3d.json`) that any BrnoCompSpeed
evaluation can score.
"""

import argparse
import json
import time
from functools import partial
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.bench import add_dataset
from traffic3d.core.brnocompspeed.assisted import lines_from_ground_truth
from traffic3d.core.brnocompspeed.files import (
    GroundTruth,
    SystemCar,
    SystemResult,
    image_size,
    published_systems,
    read_ground_truth,
    read_system,
    video_dirs,
    write_system,
)
from traffic3d.core.brnocompspeed.road_plane import brno_from_camera, camera_from_brno, road_points_m
from traffic3d.core.brnocompspeed.scoring import MODES, VideoScore, score_video, statistics
from traffic3d.core.calibration.from_lines import calibrate
from traffic3d.core.calibration.from_traffic import LANE_WIDTH_M, Trajectory, calibrate_from_traffic
from traffic3d.core.calibration.known_distances import Distance
from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.camera import Camera

CALIBRATIONS = (
    "published",
    "assisted",
    "auto",
    "auto_level_one_distance",
    "auto_level_two_distances",
    "auto_surveyed_distances",
)


def _summary(stats: dict) -> dict:
    errors = stats["abs_kmh"] or [None] * 4
    return {
        "mean_abs_error_kmh": errors[0],
        "median_abs_error_kmh": errors[1],
        "p95_abs_error_kmh": errors[2],
        "worst_abs_error_kmh": errors[3],
        "n": stats["n"],
        "recall": stats["recall"],
        "precision": stats["precision"],
        "false_positives": stats["false_positives"],
    }


def _agrees(ours: float, theirs: float) -> bool:
    return float(f"{ours:.3g}") == float(f"{theirs:.3g}")


def _against_anchor(stats: dict, anchor: dict) -> bool:
    ours = [*stats["abs_kmh"], stats["recall"], stats["precision"], stats["false_positives"], stats["n"]]
    theirs = [*anchor["abs"], anchor["recall"], anchor["precision"], anchor["fp"], anchor["n"]]
    return all(_agrees(a, b) for a, b in zip(ours, theirs, strict=True))


def _reproduce(videos: list[Path], anchors: dict | None) -> dict:
    """Each published system through our scorer, per mode; with `anchors`, whether every video
    and (when the folder holds exactly the anchors' videos) the total agree to three significant
    digits (errors, recall, precision, false positives, n)."""
    out: dict = {}
    names = sorted({name for v in videos for name in published_systems(v)})
    for name in names:
        out[name] = {}
        for mode in MODES:
            scores = {}
            for video in videos:
                path = published_systems(video).get(name)
                if path is None:
                    continue
                system = read_system(path)
                calibration = system.camera_calibration
                scores[video.name] = score_video(
                    read_ground_truth(video),
                    system.cars,
                    partial(road_points_m, calibration),
                    image_size(video),
                    mode,
                )
            total = statistics(list(scores.values()))
            result = _summary(total)
            official = ((anchors or {}).get(name) or {}).get(mode)
            if official:
                agreeing = [
                    v
                    for v, s in scores.items()
                    if v in official["videos"] and _against_anchor(statistics([s]), official["videos"][v])
                ]
                result["videos_agreeing_with_official"] = f"{len(agreeing)} of {len(scores)}"
                if set(scores) == set(official["videos"]):
                    anchor = official["total_over_listed_videos"]
                    result["official_mean_abs_error_kmh"] = anchor["abs"][0]
                    result["total_agrees_with_official"] = _against_anchor(total, anchor)
            out[name][mode] = result
    return out


def _angle_deg(a_px: np.ndarray, b_px: np.ndarray, camera: Camera) -> float:
    """The angle between the viewing rays of two image points, through `camera`'s K."""
    Kinv = np.linalg.inv(camera.K)
    a, b = Kinv @ np.append(a_px, 1.0), Kinv @ np.append(b_px, 1.0)
    return float(np.degrees(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))))


def _vp1(camera: Camera) -> np.ndarray:
    v = camera.vanishing_point(np.array([1.0, 0.0, 0.0]))
    return v[:2] / v[2]


def _trajectories(cars: list[SystemCar], fps: float, minutes: float) -> list[Trajectory]:
    return [
        Trajectory(car.id, np.array(car.frames), np.column_stack([car.posX, car.posY]))
        for car in cars
        if car.frames and car.frames[0] / fps < minutes * 60
    ]


def _road_points(camera: Camera, pixels: np.ndarray) -> np.ndarray:
    return camera.back_project(pixels)[0]


def _calibrate(
    name: str,
    video: Path,
    gt: GroundTruth,
    cars: list[SystemCar],
    size: tuple[int, int],
    minutes: float,
    published: Camera,
) -> tuple[Camera, dict]:
    if name == "published":
        return published, {}
    if name == "assisted":
        return calibrate(lines_from_ground_truth(gt, size))
    trajectories = _trajectories(cars, gt.fps, minutes)
    frame = cv2.imread(str(video / "screen.png"))
    if name == "auto":
        return calibrate_from_traffic(trajectories, size[0], size[1], frame=frame, lane_width_m=LANE_WIDTH_M)
    if name == "auto_surveyed_distances":
        every = [
            Distance(f"surveyed {i}", m.p1[:2], m.p2[:2], m.distance)
            for i, m in enumerate(gt.distanceMeasurement)
        ]
        return calibrate_from_traffic(trajectories, size[0], size[1], frame=frame, known_distances=every)
    known = [_surveyed(gt, along=True)]
    if name == "auto_level_two_distances":
        known.append(_surveyed(gt, along=False))
    return calibrate_from_traffic(
        trajectories, size[0], size[1], frame=frame, known_distances=known, level=True
    )


def _result(camera: Camera, cars: list[SystemCar]) -> SystemResult:
    """A calibration's result file in the dataset's own form. That form has no lens distortion,
    so where the camera has one, the tracks' points are written where a lens without it would
    have put them, which the distortion-free calibration then measures as the camera does."""
    if camera.has_distortion:
        ideal = Camera(camera.K, camera.R, camera.t, np.zeros(5), camera.width_px, camera.height_px)
        moved = []
        for car in cars:
            points = camera.undistort_pixels(np.column_stack([car.posX, car.posY]))
            moved.append(
                car.model_copy(update={"posX": points[:, 0].tolist(), "posY": points[:, 1].tolist()})
            )
        camera, cars = ideal, moved
    return SystemResult(camera_calibration=brno_from_camera(camera), cars=cars)


def _surveyed(gt: GroundTruth, along: bool) -> Distance:
    """The video's first surveyed distance along the road (or across it)."""
    found = [m for m in gt.distanceMeasurement if m.toVP1 == along]
    if not found:
        raise CalibrationError(
            f"the video has no surveyed distance {'along' if along else 'across'} the road"
        )
    way = "along" if along else "across"
    return Distance(f"surveyed {way}", found[0].p1[:2], found[0].p2[:2], found[0].distance)


def bench_speed_accuracy(brno: Path, out: Path, minutes: float = 5.0) -> dict:
    """`traffic3d bench speed-accuracy`: the BrnoCompSpeed evaluation reproduced on the published systems,
    then our geometry with each calibration (published, assisted, automatic) on the published tracks; writes
    `out/speed-accuracy.json` and the result files in the dataset's format."""
    videos = video_dirs(brno)
    anchors_path = Path(brno) / "anchors.json"
    anchors = json.loads(anchors_path.read_text())["systems"] if anchors_path.is_file() else None
    result: dict = {"videos": [v.name for v in videos], "reproduced": _reproduce(videos, anchors)}
    scores: dict[str, dict[str, VideoScore | None]] = {name: {} for name in CALIBRATIONS}
    per_camera: dict[str, dict] = {name: {} for name in CALIBRATIONS}
    seconds: dict[str, list[float]] = {name: [] for name in CALIBRATIONS}
    for video in videos:
        systems = published_systems(video)
        chosen = next((n for n in systems if "optimal" in n), next(iter(systems), None))
        if chosen is None:
            raise CalibrationError(
                f"{video}: no published system file (system_*.json[.gz]) to take tracks from"
            )
        system = read_system(systems[chosen])
        gt, size = read_ground_truth(video), image_size(video)
        published = camera_from_brno(system.camera_calibration, *size)
        for name in CALIBRATIONS:
            started = time.perf_counter()
            try:
                camera, report = _calibrate(name, video, gt, system.cars, size, minutes, published)
            except CalibrationError as exc:
                scores[name][video.name] = None
                per_camera[name][video.name] = {"refused": str(exc), "recall": 0.0}
                continue
            seconds[name].append(time.perf_counter() - started)
            score = score_video(gt, system.cars, partial(_road_points, camera), size)
            scores[name][video.name] = score
            entry = _summary(statistics([score]))
            entry["vp1_error_deg"] = round(_angle_deg(_vp1(camera), _vp1(published), published), 4)
            entry["focal_rel_error"] = round(abs(camera.K[0, 0] / published.K[0, 0] - 1), 4)
            entry["calibration"] = {
                k: report[k] for k in ("focal_from", "focal_rel_spread", "scale_from") if k in report
            }
            per_camera[name][video.name] = entry
            write_system(
                out / "results" / name / video.name / "system_traffic3d.json", _result(camera, system.cars)
            )
    result["calibrations"] = {}
    for name in CALIBRATIONS:
        done = [s for s in scores[name].values() if s is not None]
        overall = _summary(statistics(done)) if done else {"mean_abs_error_kmh": None}
        overall["recall"] = float(
            np.mean([s.recall if s is not None else 0.0 for s in scores[name].values()])
        )
        cameras = [c for c in per_camera[name].values() if "refused" not in c]
        for key in ("vp1_error_deg", "focal_rel_error"):
            overall[key] = (
                float(np.mean([c[key] for c in cameras])) if cameras and name != "published" else None
            )
        overall["calibrated_cameras"] = len(done)
        overall["seconds_per_camera"] = float(np.mean(seconds[name])) if seconds[name] else None
        result["calibrations"][name] = {"overall": overall, "per_camera": per_camera[name]}
    result["notes"] = {
        "tracks": "the published Dubska et al. tracks (identical in both published files)",
        "auto_minutes_of_tracks": minutes,
        "lane_width_m": LANE_WIDTH_M,
        "recall": "mean over videos; a refused camera counts 0",
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "speed-accuracy.json").write_text(json.dumps(result, indent=2))
    _print(result)
    return result


def _print(result: dict) -> None:
    for name, modes in result["reproduced"].items():
        for mode, r in modes.items():
            anchor = r.get("official_mean_abs_error_kmh")
            print(
                f"reproduced {name:24s} {mode:6s} mean {r['mean_abs_error_kmh']:.3f} km/h"
                + (
                    f", videos agreeing with the official figures: {r['videos_agreeing_with_official']}"
                    if "videos_agreeing_with_official" in r
                    else ""
                )
                + (f", total {anchor:.3f} agrees: {r['total_agrees_with_official']}" if anchor else "")
            )
    for name, c in result["calibrations"].items():
        o = c["overall"]
        mean = (
            "refused everywhere"
            if o["mean_abs_error_kmh"] is None
            else f"mean {o['mean_abs_error_kmh']:.2f} km/h"
        )
        print(f"calibration {name:24s} {mean}, recall {o['recall']:.3f}, {o['calibrated_cameras']} cameras")


HELP = "BrnoCompSpeed: speeds against LiDAR with published, assisted and automatic calibrations"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench speed-accuracy`."""
    add_dataset(parser, "brno", "brnocompspeed")
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument(
        "--minutes", type=float, default=5.0, help="minutes of tracks the automatic calibration uses"
    )


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench speed-accuracy` with the parsed arguments; returns the exit code."""
    bench_speed_accuracy(args.brno, args.output, args.minutes)
    return 0
