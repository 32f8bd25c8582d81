"""`traffic3d bench meva`: the annotated vehicle tracks of every clip through the projector and
the event rules, scored with the ActEV metrics against the clips' annotated activities.

Each clip is an ordinary run (a timeline source, the `none` detector, the `kpf_tracks` tracker,
the `ground` projector, the config's event plugins) in `OUT/runs/<clip>`, so
`traffic3d rerun OUT/runs/<clip> --from events --set ...` works on it. Any folder laid out like
the shared MEVA set works: one folder per clip with `geom.yml`, `types.yml`, `activities.yml`
and `camera.krtd`, and a `clips.csv` with each clip's frame size.

With `--perception degraded` the annotated boxes are given to the chain as a detector would
report them (`kpf_detections`: misses in runs, suppression of overlapping boxes, edge jitter,
false boxes; the model and its measured parameters are in `core/detection/degraded_boxes.py`)
and tracked by `deepsort`, so the events are decided on tracks with the identity switches,
fragments and noise of real perception; everything else, and the scoring, is unchanged.

With `--calibration auto` each camera is calibrated from its own traffic instead of its KRTD
model (`meva_calibration.py`: all its clips' annotated tracks and, where the folder has it,
`frames/<camera>.png`), written to `OUT/cameras/`, with what each gave in `OUT/calibration.json`.
The clips of the cameras it calibrates are run with those cameras and again, in `OUT/krtd/`,
with their KRTD models, and both are scored (`krtd_on_the_same_clips`); a camera it refuses is
left out with its reason, and when it refuses them all the bench stops with the first reason.
"""

import argparse
import json
import os
import time
import zlib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from traffic3d.core.actev.files import (
    FileEntry,
    Instance,
    activity_index,
    file_index,
    reference,
    system_output,
    write_json,
)
from traffic3d.core.actev.instances import activity_instances, event_instances
from traffic3d.core.actev.names import TARGET_ACTIVITIES
from traffic3d.core.actev.nist_frames import selected_all
from traffic3d.core.actev.report import format_summary, summary, write_report
from traffic3d.core.actev.scoring import score
from traffic3d.core.bench import add_dataset, add_template
from traffic3d.core.bench.meva_calibration import calibrate_cameras
from traffic3d.core.bench.meva_clips import FPS, Clip, discover
from traffic3d.core.bench.one_core import on_one_core
from traffic3d.core.errors import CalibrationError, ConfigError, FormatError
from traffic3d.core.formats.kpf import read_activities
from traffic3d.core.runtime.config import apply_overrides, read_yaml, validate_config
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.runtime.runner import run
from traffic3d.schemas import Event

PAPER = {  # DESIGN.md §4: the paper's training-free system on MEVA
    "vehicle_turns_left": (0.36, 0.68, 0.24),
    "vehicle_turns_right": (0.47, 0.85, 0.25),
    "vehicle_makes_u_turn": (0.53, 0.98, 0.40),
    "vehicle_starts": (0.52, 0.43, 0.26),
    "vehicle_stops": (0.68, 0.12, 0.12),
}
PAPER_MEAN_PMISS = 0.60


def clip_config(
    clip: Clip,
    template: dict[str, Any],
    out: Path,
    overrides: list[str],
    perception: str = "clean",
    camera_file: str | None = None,
) -> dict[str, Any]:
    """The clip's run: its camera the KRTD model in its folder, or `camera_file`."""
    run_template = json.loads(json.dumps(template.get("run", {})))
    camera_settings = dict((template.get("cameras") or {}).get(clip.camera, {}))
    config = {
        "source": {
            "kind": "timeline",
            "name": clip.name,
            "frames": clip.frames,
            "fps": FPS,
            "width_px": clip.width_px,
            "height_px": clip.height_px,
        },
        **_perception(clip, perception),
        **run_template,
        "output": {"dir": str(out / "runs" / clip.name), "batch_frames": 900},
    }
    ground = config.setdefault("projector", {"plugin": "ground"}).setdefault("ground", {})
    ground["camera"] = camera_file or str(clip.folder / "camera.krtd")
    ground.update(camera_settings)
    if camera_file:
        ground["quarter_turns"] = 0  # a camera calibrated on the clip's own image
    return apply_overrides(config, overrides)


def _perception(clip: Clip, perception: str) -> dict[str, Any]:
    """The detector and tracker of a clip: the annotated tracks as a perfect tracker reports
    them, or the annotated boxes as a detector reports them (DEGRADED) through Deep SORT."""
    files = {"geom": str(clip.folder / "geom.yml"), "types": str(clip.folder / "types.yml")}
    if perception == "clean":
        return {"detector": {"plugin": "none"}, "tracker": {"plugin": "kpf_tracks", "kpf_tracks": files}}
    seed = zlib.crc32(clip.name.encode())  # each clip its own noise, the same at every run
    return {
        "detector": {"plugin": "kpf_detections", "kpf_detections": {**files, "seed": seed}},
        "tracker": {"plugin": "deepsort"},
    }


def _run_clip(config: dict[str, Any]) -> tuple[list[dict], float, int]:
    loaded = validate_config(config, f"bench meva ({config['source']['name']})", Path.cwd())
    start = time.perf_counter()
    manifest = run(loaded, Path(config["output"]["dir"]), force=True)
    seconds = time.perf_counter() - start
    events = read_records(Path(config["output"]["dir"]) / "events.arrow", Event)
    return [e.model_dump() for e in events], seconds, manifest.counts.get("ground", 0)


def bench_meva(
    data: Path,
    out: Path,
    config_path: Path,
    overrides: list[str],
    workers: int = 2,
    protocol: str = "ActEV19_AD_V2",
    engine: str = "local",
    perception: str = "clean",
    calibration: str = "krtd",
) -> dict:
    """`traffic3d bench meva`: every MEVA clip's annotated tracks (or their boxes as a detector reports them)
    through the projector and the event rules, scored with the ActEV metrics; also the event stage's speed
    alone. Writes `out/scores.json` and `out/table.md`."""
    start = time.perf_counter()
    data, out = data.resolve(), out.resolve()
    template = read_yaml(config_path)
    unknown = set(template) - {"cameras", "run"}
    if unknown:
        raise ConfigError(f"{config_path}: {sorted(unknown)[0]}: unknown key (known: cameras, run)")
    clips = discover(data)
    out.mkdir(parents=True, exist_ok=True)
    cameras: dict[str, dict] = {}
    if calibration == "auto":
        cameras = _auto_cameras(data, clips, out, template.get("cameras") or {})
        clips = [c for c in clips if "camera_file" in cameras[c.camera]]
    configs = [
        clip_config(c, template, out, overrides, perception, cameras.get(c.camera, {}).get("camera_file"))
        for c in clips
    ]
    validate_config(configs[0], str(config_path), config_path.parent)  # fail fast on a bad template
    krtd_out = out / "krtd"
    compared = [clip_config(c, template, krtd_out, overrides, perception) for c in clips] if cameras else []
    everything = configs + compared
    if engine == "ray":
        from traffic3d.core.fleet.tasks import map_on_ray

        results = map_on_ray(_run_clip, everything, local_cpus=workers)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(_run_clip, everything))
    data_summary = _score_runs(data, clips, results[: len(configs)], out, protocol)
    data_summary["seconds"] = round(time.perf_counter() - start, 2)
    data_summary["event_stage"] = event_stage_speed(out, clips, configs)
    data_summary["engine"] = engine
    data_summary["perception"] = perception
    data_summary["calibration"] = calibration
    if cameras:
        krtd = _score_runs(data, clips, results[len(configs) :], krtd_out, protocol)
        data_summary["cameras"] = cameras
        data_summary["krtd_on_the_same_clips"] = {"mean": krtd["mean"], "activities": krtd["activities"]}
    data_summary["config"] = str(config_path)
    data_summary["overrides"] = overrides
    (out / "scores.json").write_text(json.dumps(data_summary, indent=2))
    (out / "table.md").write_text(table_markdown(data_summary))
    return data_summary


def _auto_cameras(data: Path, clips: list[Clip], out: Path, settings: dict) -> dict[str, dict]:
    """Each camera calibrated from its own traffic (`meva_calibration.py`), written to
    `OUT/cameras/` and reported in `OUT/calibration.json`; an error when none calibrates.
    `settings` are the template's per-camera ground settings (their `quarter_turns`)."""
    cameras = calibrate_cameras(data, clips, out / "cameras", settings)
    (out / "calibration.json").write_text(json.dumps(cameras, indent=2))
    if not any("camera_file" in c for c in cameras.values()):
        name, first = next(iter(cameras.items()))
        raise CalibrationError(
            f"{data}: none of its {len(cameras)} cameras calibrates from its traffic "
            f"(every reason in {out / 'calibration.json'}; {name}: {first['refused']})"
        )
    return cameras


def _score_runs(data: Path, clips: list[Clip], results: list, out: Path, protocol: str) -> dict:
    """The clips' events against their annotated activities, with the ActEV metrics: the
    scorer's files and report written to `out`, its summary returned with the runs' counts."""
    names = set(TARGET_ACTIVITIES)
    refs: list[Instance] = []
    systems: list[Instance] = []
    index = {}
    run_seconds = vehicle_frames = 0.0
    in_range = 0
    for clip, (events, seconds, ground_count) in zip(clips, results, strict=True):
        activities = read_activities(clip.folder / "activities.yml")
        in_range += sum(a.name in names and a.start_frame < clip.frames for a in activities)
        refs += activity_instances(activities, clip.name, names, len(refs) + 1)
        systems += event_instances(
            [Event.model_validate(e) for e in events], clip.name, len(systems) + 1, names
        )
        index[clip.name] = FileEntry(FPS, selected_all(clip.frames))
        run_seconds += seconds
        vehicle_frames += ground_count
    if not in_range:
        raise FormatError(
            f"{data}: no reference activity of {', '.join(sorted(names))} lies within its clip's "
            "frames; nothing to score"
        )
    files = list(index)
    write_json(out / "ref.json", reference(refs, files))
    write_json(out / "sys.json", system_output(systems, files))
    write_json(out / "file-index.json", file_index(index))
    write_json(out / "activity-index.json", activity_index(list(TARGET_ACTIVITIES)))
    result = score(refs, systems, index, list(TARGET_ACTIVITIES), protocol, files)
    write_report(result, out / "scoring")
    data_summary = summary(result)
    data_summary["clips"] = len(clips)
    data_summary["vehicle_frames"] = int(vehicle_frames)
    data_summary["run_seconds_summed_over_workers"] = round(run_seconds, 2)
    return data_summary


def event_stage_speed(out: Path, clips: list[Clip], configs: list[dict], repeats: int = 3) -> dict:
    """The event plugins alone, on one pinned core: the median of `repeats` passes."""
    runs = on_one_core(event_stage_pass, out, clips, configs, repeats=repeats)
    seconds = float(np.median([r["seconds"] for r in runs]))
    frames = runs[0]["vehicle_frames"]
    return {
        "vehicle_frames": frames,
        "seconds": round(seconds, 3),
        "vehicle_frames_per_s": round(frames / seconds, 1) if seconds else None,
        "seconds_runs": [r["seconds"] for r in runs],
        "cores": 1,
    }


def event_stage_pass(out: Path, clips: list[Clip], configs: list[dict]) -> dict:
    """One pass of the event plugins alone: every clip's logged ground states fed to them in
    memory (reading and building the records is not timed)."""
    from traffic3d.core.hooks import StreamInfo
    from traffic3d.core.runtime.chain import Chain
    from traffic3d.core.runtime.eventlog import read_table, records_by_frame
    from traffic3d.core.runtime.interrupts import few_collections
    from traffic3d.core.runtime.stages import EVENTS
    from traffic3d.schemas import FrameMeta, GroundState

    seconds = 0.0
    vehicle_frames = 0
    for clip, config in zip(clips, configs, strict=True):
        run_dir = out / "runs" / clip.name
        ground = read_table(run_dir / "ground.arrow", GroundState)
        frames = sorted(set(ground.column("frame").to_pylist()))
        groups = list(records_by_frame(ground, GroundState, frames))
        metas = [
            FrameMeta(
                frame=f,
                source=clip.name,
                timestamp_s=f / FPS,
                width_px=clip.width_px,
                height_px=clip.height_px,
            )
            for f in frames
        ]
        chain = Chain(validate_config(config, clip.name, Path.cwd()).plugins, [EVENTS])
        with few_collections():  # as the runner runs its frame loop
            start = time.perf_counter()
            chain.start(StreamInfo(clip.name, FPS, clip.width_px, clip.height_px))
            for meta, states in zip(metas, groups, strict=True):
                chain.step(meta, states)
            chain.end(metas[-1] if metas else None)
            seconds += time.perf_counter() - start
        vehicle_frames += ground.num_rows
    return {
        "vehicle_frames": vehicle_frames,
        "seconds": round(seconds, 3),
        "vehicle_frames_per_s": round(vehicle_frames / seconds, 1) if seconds else None,
    }


def table_markdown(data: dict) -> str:
    """The MEVA scores as a Markdown table beside the paper's figures."""
    lines = [
        f"MEVA: {data['clips']} clips, {data['minutes']:.1f} min, protocol {data['protocol']}, scored at the lowest threshold (every detection).",
        "",
        "| event | n_ref | n_sys | Pmiss | Rfa (/min) | Tfa | paper Pmiss | paper Rfa | paper Tfa |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, a in data["activities"].items():
        paper = PAPER.get(name, (None, None, None))
        lines.append(
            f"| {name} | {a['n_ref']} | {a['n_sys']} | {a['p_miss']:.2f} | {a['rfa']:.2f} | {a['tfa']:.2f} | "
            + " | ".join("-" if v is None else f"{v:.2f}" for v in paper)
            + " |"
        )
    m = data["mean"]
    lines.append(
        f"| mean | | | {m['p_miss']:.2f} | {m['rfa']:.2f} | {m['tfa']:.2f} | {PAPER_MEAN_PMISS:.2f} | | |"
    )
    return "\n".join(lines) + "\n"


HELP = "annotated MEVA tracks through the projector and event rules, scored"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench meva`."""
    add_dataset(parser, "data", "meva")
    parser.add_argument("-o", "--output", type=Path, required=True)
    add_template(parser, "meva.yaml")
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="clips run in this many processes (or Ray CPUs) (default: one a core)",
    )
    parser.add_argument(
        "--engine", choices=["local", "ray"], default="local", help="ray: each clip a Ray task"
    )
    parser.add_argument(
        "--perception",
        choices=["clean", "degraded"],
        default="clean",
        help="degraded: the annotated boxes as a detector reports them (plugins/kpf_detections.py), tracked by deepsort",
    )
    parser.add_argument(
        "--calibration",
        choices=["krtd", "auto"],
        default="krtd",
        help="auto: each camera calibrated from its own tracks and frame, its clips scored beside the KRTD cameras' (uncalibrated cameras left out)",
    )


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench meva` with the parsed arguments; returns the exit code."""
    result = bench_meva(
        args.data,
        args.output,
        args.config,
        args.overrides,
        args.workers,
        engine=args.engine,
        perception=args.perception,
        calibration=args.calibration,
    )
    print(format_summary(result))
    print(
        f"meva: {result['clips']} clips, {result['minutes']:.1f} min of video, {result['vehicle_frames']} vehicle-frames in {result['seconds']:.1f} s"
    )
    for name, camera in result.get("cameras", {}).items():
        print(
            f"meva: camera {name}: "
            + (f"refused: {camera['refused']}" if "refused" in camera else "calibrated")
        )
    if "krtd_on_the_same_clips" in result:
        krtd = result["krtd_on_the_same_clips"]["mean"]
        print(
            f"meva: the KRTD cameras on the same clips: mean Pmiss {krtd['p_miss']:.3f} at {krtd['rfa']:.3f} false alarms/min"
        )
    stage = result["event_stage"]
    print(
        f"meva: the event stage alone: {stage['vehicle_frames']} vehicle-frames in {stage['seconds']:.2f} s = {stage['vehicle_frames_per_s']:.0f} vehicle-frames/s"
    )
    return 0
