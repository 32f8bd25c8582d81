"""`traffic3d bench calibration -o OUT`: calibration from traffic against known cameras.

(a) **synthetic**: the synthetic world's camera seeing lane traffic on two roads at right
    angles (`core/synth/lane_traffic.py`), at 0 to 2 px of noise, ten draws of the traffic each,
    in light and in busy traffic (20 and 100 vehicles a lane: the vanishing points' precision
    grows with the number of trajectories, so a figure means nothing without the traffic it came
    from); the same with the world's empty road as the frame, whose painted lines on both roads
    refine both vanishing points; the same through a barrel lens, with the lens fitted to the trajectories' bend and
    ignored; and one road with a level horizon and one known distance along it, or one along
    and one across; and the world's `traffic` scenario rendered to video, tracked by bgsub and
    the IoU tracker and calibrated from its pixels as `calibrate --auto VIDEO` does;
(b) **MEVA DEV**: each camera's annotated vehicle tracks (all its clips pooled) and its one
    frame (`frames/<camera>.png`) against its KRTD model (`core/bench/meva_calibration.py`);
(c) **real clips**: each clip run as a user runs it (its config: bgsub, deepsort), then
    `calibrate --auto` on the run with its first frame, against the hand calibration; and the
    same with a level horizon and the hand calibration's two distances (along and across the
    road) given as known distances.

Each comparison gives the focal length's relative error, tilt and roll errors in degrees, the
camera height's relative error, and the ground distance error at 10, 30 and 50 m (a point that
far from the camera's foot along its view, seen by the true camera, measured by the estimate).
Refusals are reported with their reason. Writes `OUT/calibration.json`.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from traffic3d.core.bench import add_configs, add_shared, write_result
from traffic3d.core.bench.clips import CLIPS, run_clip
from traffic3d.core.bench.meva_calibration import calibrate_cameras
from traffic3d.core.bench.meva_clips import discover
from traffic3d.core.calibration.against_truth import GROUND_DISTANCES_M, compare
from traffic3d.core.calibration.from_traffic import calibrate_from_traffic
from traffic3d.core.calibration.known_distances import Distance
from traffic3d.core.calibration.lines_file import LinesFile, read_lines
from traffic3d.core.errors import CalibrationError
from traffic3d.core.formats.camera_yaml import read_camera_yaml
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.runtime.config import read_yaml
from traffic3d.core.sources.pictures import run_picture
from traffic3d.core.synth.lane_traffic import lane_traffic
from traffic3d.core.synth.render import render_background
from traffic3d.core.synth.world import synthesize, world_camera
from traffic3d.core.tools.calibrate import track_video
from traffic3d.core.tools.run_tracks import run_trajectories

NOISE_PX = (0.0, 0.5, 1.0, 2.0)
SEEDS = 3
BARREL_K1 = -0.25  # a wide CCTV lens (MEVA's KRTD models: -0.17 to -0.39)
TWO_ROADS_SEEDS = 10  # the two-road world is quick: more draws, so that the worst case means something
# vehicles per lane in the evidence (3 lanes on one road, 2 on the other): in five minutes of
# tracks, light traffic (240 vehicles an hour a lane) and busy (1,200, a busy urban lane)
TRAFFIC_PER_LANE = {"light": 20, "busy": 100}


def _attempt(truth: Camera | None, calibrate) -> dict:
    started = time.perf_counter()
    try:
        camera, report = calibrate()
    except CalibrationError as exc:
        return {"refused": str(exc)}
    entry = {
        "seconds": round(time.perf_counter() - started, 3),
        "focal_from": report.get("focal_from"),
        "focal_rel_spread": report.get("focal_rel_spread"),
        "scale_from": report.get("scale_from"),
        "usable_trajectories": report.get("usable_trajectories"),
        "lens_k1": report.get("lens", {}).get("k1"),
    }
    if truth is not None:
        entry.update(compare(truth, camera))
    return entry


def synthetic() -> dict:
    """Calibration from traffic in the synthetic world, whose camera is known exactly: two roads in busy and
    light traffic at several pixel noises, one road with known distances, a barrel lens, and the vehicles'
    widths as the scale."""
    truth = world_camera()
    w, h = truth.image_size("the synthetic calibration benchmark")
    out = two_roads(truth)
    out["two_roads_with_the_empty_road"] = two_roads(truth, frame=render_background(truth))
    out["barrel_lens"] = _barrel_lens(truth)
    out["scale_from_vehicle_widths"] = _vehicle_widths(truth)
    rng = np.random.default_rng(100)
    one_road = lane_traffic(truth, rng, across_lanes_m=(), along_per_lane=20, noise_px=0.5)
    a, b = truth.project(np.array([[10.0, 3.5, 0.0], [40.0, 3.5, 0.0]]))[0]
    known = [Distance("30 m of lane", tuple(a), tuple(b), 30.0)]
    out["one_road_level_one_distance"] = _attempt(
        truth, lambda: calibrate_from_traffic(one_road, w, h, known_distances=known, level=True)
    )
    c, d = truth.project(np.array([[20.0, 0.0, 0.0], [20.0, 7.0, 0.0]]))[0]
    both = [*known, Distance("two lanes across", tuple(c), tuple(d), 7.0)]
    out["one_road_level_two_distances"] = _attempt(
        truth, lambda: calibrate_from_traffic(one_road, w, h, known_distances=both, level=True)
    )
    return out


def two_roads(truth: Camera, seeds: int = TWO_ROADS_SEEDS, frame: np.ndarray | None = None) -> dict:
    """Two roads at right angles, at each noise and in each traffic: the worst of `seeds`
    draws of the traffic, and the focal length's median error and how many draws hold it
    within 1 %. With `frame` (the world's empty road, its painted lines on both roads), the
    calibration refines both vanishing points by the frame's lines, as `calibrate --auto` does
    with a run's first frame."""
    w, h = truth.image_size("the synthetic calibration benchmark")
    out: dict = {}
    for traffic, per_lane in TRAFFIC_PER_LANE.items():
        entry: dict = {"vehicles_per_lane": per_lane}
        for noise in NOISE_PX:
            runs = [
                _attempt(
                    truth,
                    lambda s=seed, noise=noise, n=per_lane: calibrate_from_traffic(
                        lane_traffic(
                            truth,
                            np.random.default_rng(s),
                            noise_px=noise,
                            along_per_lane=n,
                            across_per_lane=n,
                        ),
                        w,
                        h,
                        frame,
                    ),
                )
                for seed in range(seeds)
            ]
            entry[f"{noise:g}px"] = _worst(runs)
            focal = [r["focal_rel_error"] for r in runs if "refused" not in r]
            entry[f"{noise:g}px"]["focal_rel_error_median"] = float(np.median(focal)) if focal else None
            entry[f"{noise:g}px"]["focal_within_1_percent"] = int(sum(e < 0.01 for e in focal))
        out[f"{traffic}_traffic"] = entry
    return out


def _barrel_lens(truth: Camera) -> dict:
    """The two roads in light traffic at 0.5 px through a barrel lens (k1 = BARREL_K1): the
    camera with the lens fitted to the trajectories' bend, and with it ignored."""
    w, h = truth.image_size("the synthetic calibration benchmark")
    lens = Camera(truth.K, truth.R, truth.t, np.array([BARREL_K1, 0, 0, 0, 0.0]), w, h)
    out: dict = {"k1": BARREL_K1}
    for name, fit in (("fitted", True), ("ignored", False)):
        runs = []
        for seed in range(SEEDS):
            traffic = lane_traffic(
                lens, np.random.default_rng(seed), noise_px=0.5, along_per_lane=20, across_per_lane=20
            )
            runs.append(
                _attempt(lens, lambda t=traffic, fit=fit: calibrate_from_traffic(t, w, h, fit_lens=fit))
            )
        out[name] = _worst(runs)
        if fit:
            out[name]["k1_found"] = [r.get("lens_k1") for r in runs]
    return out


def _vehicle_widths(truth: Camera) -> dict:
    """The camera height the vehicles' boxes give (cars of a European fleet's spread of sizes,
    lane_traffic's), beside the lanes', at each noise: the worst relative error of the seeds."""
    w, h = truth.image_size("the synthetic calibration benchmark")
    out = {}
    for noise in NOISE_PX:
        errors: dict[str, list[float]] = {"vehicles": [], "lanes": []}
        started = time.perf_counter()
        for seed in range(SEEDS):
            traffic = lane_traffic(
                truth,
                np.random.default_rng(seed),
                noise_px=noise,
                along_per_lane=20,
                across_per_lane=20,
                boxes=True,
            )
            _, report = calibrate_from_traffic(traffic, w, h)
            for name, found in errors.items():
                found.append(abs(report[name]["camera_height_m"] / truth.centre_m[2] - 1))
        out[f"{noise:g}px"] = {
            "height_rel_error_vehicles": round(max(errors["vehicles"]), 4),
            "height_rel_error_lanes": round(max(errors["lanes"]), 4),
            "seconds": round((time.perf_counter() - started) / SEEDS, 2),
        }
    return out


def _worst(runs: list[dict]) -> dict:
    """The worst of each figure over the seeds, and how many were refused."""
    done = [r for r in runs if "refused" not in r]
    worst: dict = {"seeds": len(runs), "refused": len(runs) - len(done)}
    for key in (
        "focal_rel_error",
        "focal_rel_spread",
        "tilt_error_deg",
        "roll_error_deg",
        "height_rel_error",
        "seconds",
    ):
        found = [r[key] for r in done if r.get(key) is not None]
        worst[key] = max(found) if found else None
    worst["ground_distance_error_m"] = {
        d: max((r["ground_distance_error_m"][d] or np.inf) for r in done) if done else None
        for d in (f"{g:g}" for g in GROUND_DISTANCES_M)
    }
    return worst


def synthetic_video(out: Path) -> dict:
    """The synthetic world's `traffic` scenario rendered (two minutes of straight traffic
    through the junction, 1280x720), tracked as `calibrate --auto VIDEO` tracks a video (bgsub,
    the IoU tracker) and calibrated from those tracks, with the video's first frame and
    without one: from pixels to the camera, against the exact camera. Unlike the lane traffic
    above, the road points are the boxes' bottom centres, which slide over each vehicle as its
    view changes, and vehicles side by side merge into one box."""
    world = out / "traffic-world"
    synthesize("traffic", world)
    started = time.perf_counter()
    run_dir = track_video(world / "video.mp4", 5.0, out / "traffic-run")
    tracking_s = time.perf_counter() - started
    trajectories, w, h, seconds = run_trajectories(run_dir, 5.0)
    truth = world_camera(w, h)
    frame = run_picture(run_dir)
    return {
        "seconds_of_video": round(seconds, 1),
        "tracks": len(trajectories),
        "tracking_seconds": round(tracking_s, 1),
        "with_its_first_frame": _attempt(truth, lambda: calibrate_from_traffic(trajectories, w, h, frame)),
        "without_a_frame": _attempt(truth, lambda: calibrate_from_traffic(trajectories, w, h)),
    }


def meva(data: Path, out: Path, configs: Path) -> dict:
    """Each camera from its annotated tracks and its frame, against its KRTD model (the cameras
    written to `out`; `configs/meva.yaml` says which cameras were annotated turned)."""
    settings = read_yaml(configs / "meva.yaml").get("cameras") or {}
    return calibrate_cameras(data, discover(data), out, settings)


def real_clips(configs: Path, shared: Path, out: Path) -> dict:
    """The real clips with hand calibrations: each run's tracks calibrated from traffic (with the hand
    calibration's distances where it needs them), compared with the hand camera."""
    result = {}
    for clip in CLIPS:
        if clip.lines is None:
            continue  # a homography, not a camera, to compare with
        run_dir = out / "runs" / clip.name
        run_clip(clip, configs, shared, run_dir)
        hand, _ = read_camera_yaml(configs / clip.lines.replace("-lines.yaml", ".yaml"))
        trajectories, w, h, seconds = run_trajectories(run_dir, 60.0)
        frame = run_picture(run_dir)
        entry = _attempt(hand, lambda t=trajectories, w=w, h=h, f=frame: calibrate_from_traffic(t, w, h, f))
        entry.update({"seconds_of_video": round(seconds, 1), "tracks": len(trajectories)})
        lines = read_lines(configs / clip.lines)
        entry["level_and_two_known_distances"] = _attempt(
            hand,
            lambda t=trajectories, w=w, h=h, f=frame, lines=lines: calibrate_from_traffic(
                t, w, h, f, known_distances=_hand_distances(lines), level=True
            ),
        )
        result[clip.name] = entry
    return result


def _hand_distances(lines: LinesFile) -> list[Distance]:
    """The hand calibration's distance along the road (its scale) and across it, as a user
    would give them to `calibrate --auto --level --known A --known B`."""
    scale, across = lines.scale, lines.across_distance
    if scale is None or scale.points_px is None or scale.distance_m is None or across is None:
        raise CalibrationError("the hand calibration gives no distance along and across the road")
    return [
        Distance(f"along ({scale.distance_m:g} m)", *scale.points_px, scale.distance_m),
        Distance(f"across ({across.distance_m:g} m)", *across.points_px, across.distance_m),
    ]


def bench_calibration(out: Path, shared: Path, configs: Path) -> dict:
    """`traffic3d bench calibration`: the synthetic world, MEVA's cameras and the real clips, written to
    `out/calibration.json`."""
    result = {
        "synthetic": synthetic(),
        "synthetic_video": synthetic_video(out),
        "meva": meva(shared / "data" / "meva", out / "meva-cameras", configs),
        "real_clips": real_clips(configs, shared, out),
    }
    return write_result(out, "calibration", result)


HELP = "calibration from traffic against synthetic, MEVA and hand cameras"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench calibration`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    add_shared(parser)
    add_configs(parser)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench calibration` with the parsed arguments; returns the exit code."""
    bench_calibration(args.output, args.shared, args.configs)
    return 0
