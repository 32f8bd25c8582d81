"""What every stateful built-in plugin keeps stays bounded on a long stream: traffic that never
stops coming (a new vehicle every 2 s, each in view for 8 s, every fourth halting for a while),
fed through trackers, projectors and event detectors as a live camera would for months. The
state is counted (items of every container a plugin holds): its largest in the last minute of
8 must be no larger than in the second minute, whatever the stream's length."""

from collections import deque

import numpy as np
import pytest
import yaml

from traffic3d.core.bench.one_stage import stage_chain
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.geometry.box3d import Box3D
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.stages import EVENTS, PROJECTOR, TRACKER
from traffic3d.schemas import Detection, FrameMeta, Track, TrackState

FPS = 10.0
MINUTES = 8
WIDTH, HEIGHT = 1280, 720
CAMERA = look_at_camera(np.array([0.0, 0.0, 9.0]), 0.0, 0.35, 1000, WIDTH, HEIGHT)
STREAM = StreamInfo("long", FPS, WIDTH, HEIGHT)


def state_items(obj, depth: int = 0, seen: set | None = None) -> int:
    """How many items the containers reachable from `obj` hold (arrays count their size)."""
    seen = set() if seen is None else seen
    if depth > 6 or id(obj) in seen or isinstance(obj, str | bytes | int | float | type):
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return int(obj.size)
    if isinstance(obj, dict):
        return len(obj) + sum(state_items(v, depth + 1, seen) for v in obj.values())
    if isinstance(obj, list | tuple | set | frozenset | deque):
        return len(obj) + sum(state_items(v, depth + 1, seen) for v in obj)
    fields = getattr(obj, "__dict__", None)
    if fields is None and hasattr(type(obj), "__slots__"):
        fields = {k: getattr(obj, k, None) for k in type(obj).__slots__}
    return state_items(fields, depth + 1, seen) if fields else 0


def _x_m(age_s: float, halts: bool) -> float:
    """Along the road: 15 m/s; a halting vehicle stops at 40 m for 6 s."""
    if not halts:
        return 10.0 + 15.0 * age_s
    if age_s < 2.0:
        return 10.0 + 15.0 * age_s
    if age_s < 8.0:
        return 40.0
    return 40.0 + 15.0 * (age_s - 8.0)


def stream():
    """Per frame: meta, detections, confirmed tracks (ids from the truth)."""
    stay_s = 8.0
    for f in range(int(MINUTES * 60 * FPS)):
        t = f / FPS
        meta = FrameMeta(frame=f, source="long", timestamp_s=t, width_px=WIDTH, height_px=HEIGHT)
        detections, tracks = [], []
        for k in range(max(0, int((t - 14.0) / 2.0)), int(t / 2.0) + 1):
            halts = k % 4 == 0
            age = t - 2.0 * k
            if not 0 <= age <= stay_s + (6.0 if halts else 0.0):
                continue
            box = Box3D(np.array([_x_m(age, halts), -4.0 + 3.5 * (k % 3)]), 0.0, 4.5, 1.8, 1.5)
            pixels, _ = CAMERA.project(box.corners())
            x1, y1 = pixels.min(axis=0)
            x2, y2 = pixels.max(axis=0)
            if x2 <= 0 or y2 <= 0 or x1 >= WIDTH or y1 >= HEIGHT:
                continue
            xy = (float(x1), float(y1), float(x2), float(y2))
            detections.append(Detection(frame=f, box_px=xy, score=0.9, class_name="car"))
            tracks.append(Track(frame=f, track_id=k, box_px=xy, state=TrackState.CONFIRMED, class_name="car"))
        yield meta, detections, tracks


@pytest.fixture(scope="module")
def frames():
    return list(stream())


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bounded")
    write_camera_yaml(folder / "camera.yaml", CAMERA, "synthetic")
    road_to_image = CAMERA.K @ np.column_stack([CAMERA.R[:, 0], CAMERA.R[:, 1], CAMERA.t])
    homography = {
        "image_to_road": np.linalg.inv(road_to_image).tolist(),
        "image": {"width_px": WIDTH, "height_px": HEIGHT},
    }
    (folder / "homography.yaml").write_text(yaml.safe_dump(homography))
    return folder


def _chain(stage, name: str, settings: dict):
    """The plugin, chosen and called as a run does, alone in its stage's chain."""
    return stage_chain(stage, {name: settings}, STREAM, "test")


def _bounded(chain, feed) -> tuple[int, int]:
    """The largest state in the second minute and in the last one (sampled every second)."""
    (plugin,) = next(iter(chain.plugins.values()))
    early = late = 0
    minute = int(60 * FPS)
    for i, (meta, upstream) in enumerate(feed):
        chain.step(meta, upstream)
        if i % int(FPS):
            continue
        if minute <= i < 2 * minute:
            early = max(early, state_items(plugin))
        if i >= len(feed) - minute:
            late = max(late, state_items(plugin))
    return early, late


@pytest.mark.parametrize(
    ("name", "settings"),
    [("iou", {}), ("deepsort", {})],
)
def test_a_tracker_keeps_bounded_state(frames, name, settings):
    early, late = _bounded(_chain(TRACKER, name, settings), [(m, d) for m, d, _ in frames])
    assert early > 0 and late <= 1.1 * early + 20, (early, late)


@pytest.mark.parametrize("name", ["ground", "homography"])
def test_a_projector_keeps_bounded_state(frames, files, name):
    settings = {
        "ground": {"camera": str(files / "camera.yaml")},
        "homography": {"homography": str(files / "homography.yaml")},
    }
    early, late = _bounded(_chain(PROJECTOR, name, settings[name]), [(m, t) for m, _, t in frames])
    assert early > 0 and late <= 1.1 * early + 20, (early, late)


@pytest.fixture(scope="module")
def states(frames, files):
    settings = {"homography": str(files / "homography.yaml"), "velocity": "positions"}
    projector = _chain(PROJECTOR, "homography", settings)
    return [(m, projector.step(m, t)[0]) for m, _, t in frames]


@pytest.mark.parametrize("name", ["kinematic", "stationary", "collision"])
def test_an_event_detector_keeps_bounded_state(states, name):
    early, late = _bounded(_chain(EVENTS, name, {}), states)
    assert early > 0 and late <= 1.1 * early + 20, (early, late)
