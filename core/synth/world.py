"""`traffic3d synth`: render a scenario to video and write its camera and its exact truth.

OUT_DIR gets `video.mp4`, `camera.yaml`, and `truth/` with the spine's logs of what a perfect
chain would produce (`frames`, `detections` with exact silhouettes, `tracks`, `ground` and
`events` .arrow) and the events as an ActEV reference with its file and activity indices.
Occlusion is drawn but not reflected in the truth: every vehicle in view has its record.
"""

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.actev.files import FileEntry, activity_index, file_index, reference, write_json
from traffic3d.core.actev.instances import event_instances
from traffic3d.core.actev.names import COLLISION, TARGET_ACTIVITIES
from traffic3d.core.actev.nist_frames import selected_all
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.geometry.box3d import Box3D
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.runtime.eventlog import LogWriter, finish_log
from traffic3d.core.synth.render import draw_vehicle, render_background
from traffic3d.core.synth.scenarios import FPS, SCENARIOS, VAN, Scene
from traffic3d.schemas import Detection, Event, FrameMeta, GroundState, Record, Track, TrackState

VIDEO = "video.mp4"
# the logs of the truth, as a run over the video would write them
TRUTH_LOGS: list[tuple[str, type[Record]]] = [
    ("frames", FrameMeta),
    ("detections", Detection),
    ("tracks", Track),
    ("ground", GroundState),
    ("events", Event),
]


def world_camera(width_px: int = 1280, height_px: int = 720) -> Camera:
    """The synthetic world's camera: 11 m up on a pole at a corner, looking at the crossing."""
    centre = np.array([-26.0, -20.0, 11.0])
    target = np.array([2.0, 0.0, 0.0])
    d = target - centre
    yaw = math.atan2(d[1], d[0])
    pitch = math.atan2(-d[2], math.hypot(d[0], d[1]))
    return look_at_camera(centre, yaw, pitch, 0.72 * width_px, width_px, height_px)


def parse_size(text: str) -> tuple[int, int]:
    """A frame size from `WIDTHxHEIGHT` (at least 64x64); a malformed one is named."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1920x1080") from None
    if w < 64 or h < 64:
        raise ConfigError(f"--size {text!r}: at least 64x64")
    return w, h


@dataclass
class SynthResult:
    """What `synthesize` wrote: where, how many frames and events, and the video's file name."""

    out_dir: Path
    frames: int
    events: int
    file_name: str


def _state_at(vehicle, frame: int):
    tr = vehicle.trajectory
    k = round(frame - tr.t[0] * FPS)
    return k if 0 <= k < len(tr.t) else None


def check_scenario(scenario: str) -> None:
    """Refuse, naming the known ones, a scenario there is none of."""
    if scenario not in SCENARIOS:
        raise ConfigError(f"unknown scenario {scenario!r} (known: {', '.join(SCENARIOS)})")


def synthesize(scenario: str, out_dir: Path, size: tuple[int, int] = (1280, 720)) -> SynthResult:
    """Render a scenario through the synthetic world's camera: the video, the camera file, the truth as Arrow
    logs (frames, detections, tracks, ground states, events) and as an ActEV reference with its indices."""
    check_scenario(scenario)
    scene: Scene = SCENARIOS[scenario]()
    camera = world_camera(*size)
    out_dir.mkdir(parents=True, exist_ok=True)
    truth = out_dir / "truth"
    truth.mkdir(exist_ok=True)
    write_camera_yaml(
        out_dir / "camera.yaml", camera, "synthetic", notes=f"traffic3d synth --scenario {scenario}"
    )
    background = render_background(camera)
    n_frames = round(scene.duration_s * FPS)
    file_name = VIDEO  # the truth names the file a run over it names: synth, run, score in a row
    writer = cv2.VideoWriter(str(out_dir / VIDEO), cv2.VideoWriter.fourcc(*"mp4v"), FPS, size)
    logs = {name: LogWriter(truth / f"{name}.arrow", model) for name, model in TRUTH_LOGS}
    previous_bottom: dict[int, np.ndarray] = {}
    try:
        for f in range(n_frames):
            meta = FrameMeta(
                frame=f,
                source=f"synthetic:{scenario}",
                timestamp_s=f / FPS,
                width_px=size[0],
                height_px=size[1],
            )
            logs["frames"].extend([meta])
            writer.write(_frame(scene, camera, background, meta, logs, previous_bottom))
            for log in logs.values():
                if log.buffered > 2000:
                    log.flush()
        events = true_events(scene)
        logs["events"].extend(events)
    finally:
        writer.release()
        for log in logs.values():
            log.close()
    for log in logs.values():  # whole Arrow files, as a finished run's logs are
        finish_log(log.path, log.model)
    _write_reference(truth, events, file_name, n_frames)
    (out_dir / "scene.json").write_text(
        json.dumps(
            {
                "scenario": scenario,
                "frames": n_frames,
                "fps": FPS,
                "size": list(size),
                "file": file_name,
                "vehicles": len(scene.vehicles),
                "events": [
                    {"type": e.event_type, "tracks": e.track_ids, "start_s": e.start_s, "end_s": e.end_s}
                    for e in scene.events
                ],
            },
            indent=2,
        )
    )
    return SynthResult(out_dir, n_frames, len(events), file_name)


def _frame(
    scene: Scene, camera, background: np.ndarray, meta: FrameMeta, logs, previous_bottom
) -> np.ndarray:
    """Draw one frame, the vehicles far to near so that the near ones hide the far, and log what
    the camera sees of each (its detection, track and ground state)."""
    image = background.copy()
    active = [(v, k) for v in scene.vehicles if (k := _state_at(v, meta.frame)) is not None]
    active.sort(
        key=lambda vk: (
            -np.hypot(
                vk[0].trajectory.x[vk[1]] - camera.centre_m[0], vk[0].trajectory.y[vk[1]] - camera.centre_m[1]
            )
        )
    )
    for vehicle, k in active:
        tr = vehicle.trajectory
        length, width, height = vehicle.size_m
        box = Box3D(np.array([tr.x[k], tr.y[k]]), float(tr.heading[k]), length, width, height)
        pixels = draw_vehicle(image, camera, box, vehicle.colour)
        if pixels is not None:
            _record(logs, meta, vehicle, k, box, pixels, (meta.width_px, meta.height_px), previous_bottom)
    return image


def _write_reference(truth: Path, events: list[Event], file_name: str, n_frames: int) -> None:
    """The true events as an ActEV reference, with its file and activity indices."""
    refs = event_instances(events, file_name)
    for r in refs:
        r.conf = None
    write_json(truth / "ref.json", reference(refs, [file_name]))
    write_json(truth / "file-index.json", file_index({file_name: FileEntry(FPS, selected_all(n_frames))}))
    write_json(truth / "activity-index.json", activity_index([*TARGET_ACTIVITIES, COLLISION]))


def true_state(vehicle, k: int, frame: int) -> GroundState:
    """The exact ground state of a vehicle at sample k of its trajectory."""
    tr = vehicle.trajectory
    speed, heading = float(tr.speed[k]), float(tr.heading[k])
    return GroundState(
        frame=frame,
        track_id=vehicle.track_id,
        valid=True,
        x_m=float(tr.x[k]),
        y_m=float(tr.y[k]),
        vx_mps=speed * math.cos(heading),
        vy_mps=speed * math.sin(heading),
        speed_mps=speed,
        heading_rad=heading,
        footprint_m=[tuple(map(float, c)) for c in vehicle.footprint(k)],
    )


def ground_truth(scene: Scene) -> list[tuple[FrameMeta, list[GroundState]]]:
    """Every frame's true ground states of every vehicle in the scene, in view or not."""
    n_frames = round(scene.duration_s * FPS)
    out = []
    for f in range(n_frames):
        meta = FrameMeta(
            frame=f, source=f"synthetic:{scene.name}", timestamp_s=f / FPS, width_px=1280, height_px=720
        )
        states = []
        for v in scene.vehicles:
            k = _state_at(v, f)
            if k is None:
                continue
            states.append(true_state(v, k, f))
        out.append((meta, states))
    return out


def true_events(scene: Scene) -> list[Event]:
    """The scene's scripted events as event records, clipped to its frames."""
    n_frames = round(scene.duration_s * FPS)
    return [
        Event(
            frame=min(round(e.end_s * FPS), n_frames - 1),
            event_type=e.event_type,
            start_frame=round(e.start_s * FPS),
            end_frame=min(round(e.end_s * FPS), n_frames - 1),
            track_ids=e.track_ids,
            score=1.0,
        )
        for e in scene.events
    ]


def _record(
    logs, meta: FrameMeta, vehicle, k: int, box: Box3D, pixels: np.ndarray, size, previous_bottom
) -> None:
    w, h = size
    x1, y1 = pixels.min(axis=0)
    x2, y2 = pixels.max(axis=0)
    cx1, cy1, cx2, cy2 = max(x1, 0.0), max(y1, 0.0), min(x2, w - 1.0), min(y2, h - 1.0)
    if cx2 - cx1 < 2 or cy2 - cy1 < 2 or (cx2 - cx1) * (cy2 - cy1) < 0.5 * (x2 - x1) * (y2 - y1):
        return  # mostly out of view
    hull = cv2.convexHull(pixels.astype(np.float32)).reshape(-1, 2)
    contour = [(float(u), float(v)) for u, v in hull]
    class_name = "truck" if vehicle.size_m == VAN else "car"
    box_px = (float(cx1), float(cy1), float(cx2), float(cy2))
    logs["detections"].extend(
        [Detection(frame=meta.frame, box_px=box_px, score=1.0, class_name=class_name, contour_px=contour)]
    )
    bottom = np.array([(cx1 + cx2) / 2, cy2])
    prev = previous_bottom.get(vehicle.track_id)
    velocity = None if prev is None else tuple(float(v) for v in (bottom - prev) * FPS)
    previous_bottom[vehicle.track_id] = bottom
    logs["tracks"].extend(
        [
            Track(
                frame=meta.frame,
                track_id=vehicle.track_id,
                box_px=box_px,
                state=TrackState.CONFIRMED,
                class_name=class_name,
                velocity_pxps=velocity,
                contour_px=contour,
            )
        ]
    )
    logs["ground"].extend([true_state(vehicle, k, meta.frame)])
