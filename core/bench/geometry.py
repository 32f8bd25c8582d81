"""`traffic3d bench geometry`: how well the cameras put vehicles on the road.

* MEVA: every ground-truth vehicle track's box bottom centres back-projected through its clip's
  camera (with the per-camera settings of the MEVA config): invalid fraction, speeds (least-squares
  slope over 0.5 s), and the speeds of tracks that take part in no motion activity ("parked").
* Cross camera: G300 and G639 film the same place at the same time. Tracks of same-time clips are
  paired by time overlap (at least 1 s) and then by mean ground distance over the overlap
  (Hungarian assignment, pairs farther than 20 m apart left unpaired).
* People: the statures of the annotated people standing on each camera's road, and the road
  plane's height that makes them adults' (`core/geometry/stature.py`): a check of the plane the
  camera file's site-wide frame puts the road on (MEVA's z = 0 is "roughly the ground"). A
  camera's `road_height_m` in the config's `cameras:` moves its road, here and in `bench meva`.
* Synthetic: round trips, calibration from exact vanishing points, the noise figure of a 50 m
  distance with 1 px of noise on labelled segments, and 3D boxes through the `ground` projector.
"""

import argparse
import json
import math
import re
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.signal import savgol_filter

from traffic3d.core.actev.names import MOTION_ACTIVITIES
from traffic3d.core.bench import add_dataset, configs_default
from traffic3d.core.bench.meva_calibration import by_camera, camera_people
from traffic3d.core.bench.meva_clips import FPS, discover
from traffic3d.core.bench.one_stage import stage_chain, stage_step
from traffic3d.core.errors import CalibrationError, FormatError
from traffic3d.core.formats.camera_yaml import load_camera, write_camera_yaml
from traffic3d.core.formats.kpf import read_activities, read_geom, read_types
from traffic3d.core.geometry.box3d import Box3D, fit_box
from traffic3d.core.geometry.calibration import camera_from_vanishing_points
from traffic3d.core.geometry.camera import Camera, Invalid
from traffic3d.core.geometry.stature import STATURE_M, road_height_m, standing, statures_m
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.geometry.vanishing import vanishing_point
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.config import read_yaml
from traffic3d.core.runtime.stages import PROJECTOR
from traffic3d.schemas import FrameMeta, GroundState, Track, TrackState

MAX_RANGE_M = 250.0
PAIR_GATE_M = 20.0
SPEED_WINDOW = 15  # frames: 0.5 s
PEOPLE_EVERY = 10  # a person's boxes taken every this many frames (a third of a second)


def _speeds(xy: np.ndarray) -> np.ndarray:
    if len(xy) < SPEED_WINDOW:
        return np.empty(0)
    v = savgol_filter(xy, SPEED_WINDOW, 1, deriv=1, delta=1 / FPS, axis=0)
    return np.hypot(v[:, 0], v[:, 1])


def _camera(clip, settings: dict, turns: int):
    """The clip's KRTD camera for its annotations' image (turned `turns` times), its road
    where the camera's settings put it (`road_height_m`, else z = 0)."""
    w, h = (clip.width_px, clip.height_px) if turns % 2 == 0 else (clip.height_px, clip.width_px)
    camera = load_camera(clip.folder / "camera.krtd", turns, w, h)
    return camera.with_road_at(float(settings.get("road_height_m", 0.0)))


def _clip_ground(clip, cameras_cfg: dict, quarter_turns: int | None = None):
    """Per vehicle track: frames, ground xy, valid mask; and the ids in motion activities."""
    settings = cameras_cfg.get(clip.camera, {})
    turns = settings.get("quarter_turns", 0) if quarter_turns is None else quarter_turns
    camera = _camera(clip, settings, turns)
    types = read_types(clip.folder / "types.yml")
    moving = {
        a.track_id
        for act in read_activities(clip.folder / "activities.yml")
        if act.name in MOTION_ACTIVITIES
        for a in act.actors
    }
    tracks = {}
    foot = camera.centre_m[:2]
    for track_id, track in read_geom(clip.folder / "geom.yml").items():
        if types.get(track_id) != "vehicle":
            continue
        full = track.interpolated()
        bottoms = np.column_stack([(full.boxes[:, 0] + full.boxes[:, 2]) / 2, full.boxes[:, 3]])
        points, codes = camera.back_project(bottoms)
        valid = (codes == Invalid.OK) & (np.hypot(*(points[:, :2] - foot).T) <= MAX_RANGE_M)
        tracks[track_id] = (full.frames, points[:, :2], valid)
    return tracks, moving


def meva_cameras(data: Path, config: Path) -> tuple[dict, dict]:
    """Each MEVA camera's annotated tracks through its KRTD camera: speeds of moving and parked vehicles and
    the share of points with no road position; also each clip's tracks on the road."""
    cameras_cfg = read_yaml(config).get("cameras") or {}
    stats: dict[str, dict] = {}
    per_clip = {}
    for clip in discover(data):
        tracks, moving = _clip_ground(clip, cameras_cfg)
        per_clip[clip.name] = (clip, tracks)
        s = stats.setdefault(clip.camera, {"points": 0, "invalid": 0, "speeds": [], "parked": []})
        for track_id, (_, xy, valid) in tracks.items():
            s["points"] += len(valid)
            s["invalid"] += int((~valid).sum())
            speeds = (
                _speeds(xy[valid])
                if valid.all()
                else np.concatenate([_speeds(seg) for seg in _segments(xy, valid)] or [np.empty(0)])
            )
            s["speeds"].append(speeds)
            if track_id not in moving:
                s["parked"].append(speeds)
    out = {}
    for camera, s in sorted(stats.items()):
        speeds = np.concatenate(s["speeds"]) if s["speeds"] else np.empty(0)
        parked = np.concatenate(s["parked"]) if s["parked"] else np.empty(0)
        out[camera] = {
            "points": s["points"],
            "invalid_frac": round(s["invalid"] / max(s["points"], 1), 4),
            "speed_median_mps": round(float(np.median(speeds)), 3) if len(speeds) else None,
            "speed_p99_mps": round(float(np.percentile(speeds, 99)), 3) if len(speeds) else None,
            "parked_median_mps": round(float(np.median(parked)), 3) if len(parked) else None,
        }
    return out, per_clip


def people(data: Path, config: Path, every: int = PEOPLE_EVERY) -> dict:
    """Per camera, the statures its people come out at through it (`core/geometry/stature.py`):
    every `every`-th box of each annotated person that stands whole in the frame, pooled over
    the camera's clips, on its road as configured; and the road plane's height (in the camera
    file's frame) that makes their median `STATURE_M`, with the camera's height above each."""
    cameras_cfg = read_yaml(config).get("cameras") or {}
    boxes: dict[str, np.ndarray] = {}
    cameras: dict[str, Camera] = {}
    for name, clips in by_camera(discover(data)).items():
        settings = cameras_cfg.get(name, {})
        camera = cameras[name] = _camera(clips[0], settings, settings.get("quarter_turns", 0))
        size = camera.image_size("finding its standing people")
        every_box = np.vstack([np.zeros((0, 4)), *camera_people(clips, every)])
        boxes[name] = every_box[standing(every_box, *size)]
    out = {}
    for name, camera in sorted(cameras.items()):
        b = boxes[name]
        heights = statures_m(camera, b)
        entry: dict = {"boxes": len(b), "camera_height_m": round(float(camera.centre_m[2]), 2)}
        if len(heights):
            p10, p50, p90 = np.percentile(heights, [10, 50, 90])
            entry.update(
                stature_median_m=round(p50, 3), stature_p10_m=round(p10, 3), stature_p90_m=round(p90, 3)
            )
        try:
            road = road_height_m(camera, b)
            entry["road_height_m_for_people"] = round(road, 2)
            entry["camera_height_above_it_m"] = round(float(camera.centre_m[2]) - road, 2)
        except CalibrationError as exc:
            entry["road_height_m_for_people"] = None
            entry["refused"] = str(exc)
        out[name] = entry
    return {"stature_m": STATURE_M, "every_nth_box": every, "cameras": out}


def _segments(xy: np.ndarray, valid: np.ndarray) -> list[np.ndarray]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], valid.astype(int), [0]])))
    return [xy[a:b] for a, b in zip(edges[::2], edges[1::2], strict=True)]


_START = re.compile(r"^(\d{4}-\d\d-\d\d)\.(\d\d)-(\d\d)-(\d\d)\.")


def _start_s(name: str) -> tuple[str, int]:
    m = _START.match(name)
    if m is None:
        raise FormatError(f"MEVA clip {name}: its name does not start with the date and time")
    return m.group(1), int(m.group(2)) * 3600 + int(m.group(3)) * 60 + int(m.group(4))


def cross_camera(data: Path, config: Path, pair=("G300", "G639"), rotate: bool = True) -> dict:
    """How far apart two overlapping MEVA cameras place the same vehicles, in metres, with or without
    `pair[1]`'s quarter turn (clips that start within a minute of each other; tracks seen together
    1 s or more, paired by the Hungarian method)."""
    cameras_cfg = read_yaml(config).get("cameras") or {}
    clips = {c.name: c for c in discover(data)}
    a_clips = [c for c in clips.values() if c.camera == pair[0]]
    b_clips = [c for c in clips.values() if c.camera == pair[1]]
    distances, clip_pairs = [], 0
    for a in a_clips:
        day_a, start_a = _start_s(a.name)
        for b in b_clips:
            day_b, start_b = _start_s(b.name)
            if day_a != day_b or abs(start_a - start_b) > 60:
                continue
            clip_pairs += 1
            offset = round((start_b - start_a) * FPS)  # frame f of b is frame f + offset of a
            ta, _ = _clip_ground(a, cameras_cfg)
            tb, _ = _clip_ground(b, cameras_cfg, None if rotate else 0)
            ids_a, ids_b = list(ta), list(tb)
            cost = np.full((len(ids_a), len(ids_b)), 1e6)
            for i, ia in enumerate(ids_a):
                fa, xa, va = ta[ia]
                for j, ib in enumerate(ids_b):
                    fb, xb, vb = tb[ib]
                    _, pa, pb = np.intersect1d(fa, fb + offset, return_indices=True)
                    keep = va[pa] & vb[pb]
                    if keep.sum() >= FPS:
                        cost[i, j] = float(np.mean(np.linalg.norm(xa[pa][keep] - xb[pb][keep], axis=1)))
            rows, cols = linear_sum_assignment(cost)
            distances += [cost[r, c] for r, c in zip(rows, cols, strict=True) if cost[r, c] <= PAIR_GATE_M]
    return {
        "pair": list(pair),
        "clip_pairs": clip_pairs,
        "matched_tracks": len(distances),
        "median_distance_m": round(float(np.median(distances)), 3) if distances else None,
        "pairing": f"same-time clips; tracks overlapping >= 1 s; Hungarian on mean ground distance, gate {PAIR_GATE_M:g} m",
    }


def synthetic(seed: int = 3) -> dict:
    """Random cameras: the round trip image to road to image, the focal length from two vanishing points, the
    road error a pixel of noise makes at 50 m, and the 3D boxes."""
    rng = np.random.default_rng(seed)
    roundtrip, focal = 0.0, 0.0
    noise_errors = []
    for _ in range(200):
        camera = look_at_camera(
            np.array([0, 0, rng.uniform(4, 30)]),
            rng.uniform(-np.pi, np.pi),
            rng.uniform(0.2, 1.0),
            rng.uniform(600, 2500),
            1280,
            720,
            distortion=np.array([rng.uniform(-0.3, 0), rng.uniform(0, 0.1), 0, 0, 0]),
        )
        pixels = rng.uniform([0, 0], [1279, 719], size=(50, 2))
        points, codes = camera.back_project(pixels)
        good = codes == Invalid.OK
        again, _ = camera.project(points[good])
        back, _ = camera.back_project(again)
        roundtrip = max(roundtrip, float(np.abs(back - points[good]).max(initial=0)))
    for _ in range(200):
        height, yaw, pitch, f = (
            rng.uniform(4, 30),
            rng.uniform(-np.pi, np.pi),
            rng.uniform(0.2, 1.0),
            rng.uniform(600, 2500),
        )
        camera = look_at_camera(np.array([0, 0, height]), yaw, pitch, f, 1280, 720)
        road = yaw + rng.uniform(0.3, 1.2)
        u = camera.vanishing_point(np.array([math.cos(road), math.sin(road), 0.0]))
        v = camera.vanishing_point(np.array([-math.sin(road), math.cos(road), 0.0]))
        if min(abs(u[2]), abs(v[2])) < 1e-3:
            continue
        fitted = camera_from_vanishing_points(u[:2] / u[2], v[:2] / v[2], 1280, 720, camera_height_m=height)
        focal = max(focal, abs(fitted.K[0, 0] - f) / f)
    noise_errors = _noise_figure(rng)
    footprint, heading = _projector_boxes()
    return {
        "roundtrip_m_max": roundtrip,
        "calibration_focal_rel_err_max": focal,
        "distance_50m_err_1px_noise_median_m": round(float(np.median(noise_errors)), 3),
        "distance_50m_err_1px_noise_p95_m": round(float(np.percentile(noise_errors, 95)), 3),
        "footprint_err_m_max": _exact_boxes(rng),
        "heading_err_deg_max": 0.0,  # the heading is an input of the box construction
        "projector_footprint_err_m_max": round(footprint, 4),
        "projector_heading_err_deg_max": round(heading, 3),
    }


def _noise_figure(rng) -> list[float]:
    """Calibrate from six 8 m road segments along and six across, their end points moved by
    1 px of Gaussian noise; the error of a 50 m distance along the road, over 200 draws."""
    truth = look_at_camera(np.array([0, 0, 10.0]), 0.2, 0.3, 1200, 1280, 720)
    along = np.array([math.cos(0.6), math.sin(0.6), 0.0])
    across = np.array([-along[1], along[0], 0.0])
    errors: list[float] = []
    for _ in range(200):
        sets = []
        for direction in (along, across):
            found = []
            for ahead, side in rng.uniform([15, -8], [45, 8], size=(6, 2)):
                p0 = ahead * along + side * across
                ends, _ = truth.project(np.array([p0, p0 + 8 * direction]))
                found.append([*ends[0], *ends[1]])
            segs = np.array(found)
            sets.append(segs + rng.normal(0, 1.0, segs.shape))
        cam = camera_from_vanishing_points(
            vanishing_point(sets[0]).pixel, vanishing_point(sets[1]).pixel, 1280, 720, camera_height_m=10.0
        )
        pix, _ = truth.project(np.array([15 * along, 65 * along]))
        back, codes = cam.back_project(pix)
        if not codes.any():
            errors.append(abs(float(np.linalg.norm(back[0] - back[1])) - 50.0))
    return errors


def _exact_boxes(rng) -> float:
    """Boxes at random poses and sizes, exact silhouettes, the true heading: worst corner error."""
    camera = look_at_camera(
        np.array([0, 0, 9.0]), 0.0, 0.35, 1000, 1280, 720, distortion=np.array([-0.25, 0.06, 0, 0, 0])
    )
    worst = 0.0
    for _ in range(500):
        heading = rng.uniform(-math.pi, math.pi)
        box = Box3D(
            rng.uniform([8, -12], [45, 12]),
            heading,
            rng.uniform(3.5, 12),
            rng.uniform(1.6, 2.6),
            rng.uniform(1.3, 3.5),
        )
        pixels, _ = camera.project(box.corners())
        fitted = fit_box(camera, pixels, heading)
        if fitted is None:
            raise CalibrationError(f"no 3D box fits the image of the box at {box.centre_m}")
        worst = max(worst, float(np.abs(fitted.footprint() - box.footprint()).max()))
    return worst


def _projector_boxes() -> tuple[float, float]:
    """Drive boxes straight at many headings past a distorted camera; run the `ground` projector
    on their exact silhouettes and image velocities; worst footprint corner and heading errors
    once the velocity window has filled."""
    camera = look_at_camera(
        np.array([0, 0, 9.0]), 0.0, 0.35, 1000, 1280, 720, distortion=np.array([-0.2, 0.04, 0, 0, 0])
    )
    worst_foot = worst_heading = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "camera.yaml"
        write_camera_yaml(path, camera, "synthetic")
        for heading in np.linspace(-math.pi, math.pi, 24, endpoint=False):
            projector = stage_chain(
                PROJECTOR,
                {"ground": {"camera": str(path)}},
                StreamInfo("bench", FPS, 1280, 720),
                "bench geometry",
            )
            direction = np.array([math.cos(heading), math.sin(heading)])
            previous: np.ndarray | None = None
            for f in range(40):
                box = Box3D(
                    np.array([22.0, 0.0]) + direction * 8.0 * (f - 20) / FPS, float(heading), 4.5, 1.8, 1.5
                )
                pixels, _ = camera.project(box.corners())
                x1, y1 = pixels.min(axis=0)
                x2, y2 = pixels.max(axis=0)
                bottom = np.array([(x1 + x2) / 2, y2])
                velocity: tuple[float, float] | None = None
                if previous is not None:
                    vx, vy = (bottom - previous) * FPS
                    velocity = (float(vx), float(vy))
                previous = bottom
                track = Track(
                    frame=f,
                    track_id=1,
                    box_px=(x1, y1, x2, y2),
                    state=TrackState.CONFIRMED,
                    class_name="car",
                    velocity_pxps=velocity,
                    contour_px=[tuple(map(float, p)) for p in pixels],
                )
                meta = FrameMeta(frame=f, source="bench", timestamp_s=f / FPS, width_px=1280, height_px=720)
                (state,) = stage_step(projector, meta, [track], GroundState)
                if f >= 20 and state.footprint_m is not None:
                    worst_foot = max(
                        worst_foot, float(np.abs(np.array(state.footprint_m) - box.footprint()).max())
                    )
                    error = math.degrees(abs(math.remainder(state.heading_rad - heading, math.tau)))
                    worst_heading = max(worst_heading, error)
    return worst_foot, worst_heading


def bench_geometry(meva: Path, out: Path, config: Path) -> dict:
    """`traffic3d bench geometry`: MEVA's cameras, its overlapping pair, the standing people's heights, and
    the synthetic checks, written to `out/geometry.json`."""
    start = time.perf_counter()
    meva = meva.resolve()
    cameras, _ = meva_cameras(meva, config)
    result: dict[str, object] = {
        "cameras": cameras,
        "cross_camera": cross_camera(meva, config),
        "cross_camera_without_rotation": cross_camera(meva, config, rotate=False),
        "people": people(meva, config),
        "synthetic": synthetic(),
    }
    result["seconds"] = round(time.perf_counter() - start, 2)
    out.mkdir(parents=True, exist_ok=True)
    (out / "geometry.json").write_text(json.dumps(result, indent=2))
    return result


HELP = "MEVA cameras, cross-camera agreement, synthetic geometry"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench geometry`."""
    add_dataset(parser, "meva", "meva")
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument(
        "--config", type=Path, default=configs_default() / "meva.yaml", help="per-camera settings"
    )


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench geometry` with the parsed arguments; returns the exit code."""
    print(json.dumps(bench_geometry(args.meva, args.output, args.config), indent=2))
    return 0
