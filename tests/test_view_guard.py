"""The view guard (`core/sources/view_guard.py`): known zooms, shifts and turns applied to real
frames are measured; the four real fixed-camera clips never read as moved; a camera that zooms
in and comes back is flagged and cleared with a warning each time, its ground states are
withheld, and a vehicle at rest stays at rest across it."""

import math
import re
import warnings

import cv2
import numpy as np
import pytest
from pydantic import TypeAdapter

from traffic3d.core.errors import Traffic3dWarning
from traffic3d.core.sources import SourceConfig, open_source
from traffic3d.core.sources.view_guard import VIEW_MOVED, ViewGuard, ViewGuardConfig, withheld_states
from traffic3d.core.sources.view_match import ViewFeatures, measure_view
from traffic3d.core.synth.camera_motion import CameraPose, dimmed, moved_view
from traffic3d.core.testing import feed_events
from traffic3d.plugins.stationary import StationaryConfig, StationaryEvents
from traffic3d.schemas import FrameMeta, GroundState, Track, TrackState

CLIPS = (
    "motorway_cctv_320x240.avi",
    "cdnet2014_highway.avi",
    "street_overhead_traffic.mp4",
    "intel_car-detection.mp4",
)


def _first_frame(shared, clip="motorway_cctv_320x240.avi", index=0):
    capture = cv2.VideoCapture(str(shared / "data" / "videos" / clip))
    for _ in range(index + 1):
        ok, image = capture.read()
    capture.release()
    assert ok
    return image


def _moved_view(image, zoom=1.0, rotation_deg=0.0, shift=(0.0, 0.0)):
    return moved_view(image, CameraPose(zoom, rotation_deg, shift))


@pytest.mark.parametrize(
    "zoom, rotation_deg, shift",
    [
        (1.0, 0.0, (0.0, 0.0)),
        (1.1, 0.0, (0.0, 0.0)),
        (0.9, 0.0, (0.0, 0.0)),
        (1.0, 2.0, (0.0, 0.0)),
        (1.0, 0.0, (12.0, -5.0)),
    ],
    ids=["unmoved", "zoomed in 10 %", "zoomed out 10 %", "turned 2 degrees", "panned 12 px, tilted 5 px"],
)
def test_a_known_camera_motion_of_a_real_frame_is_measured(shared, zoom, rotation_deg, shift):
    image = _first_frame(shared)
    check = measure_view(ViewFeatures(image, 320), _moved_view(image, zoom, rotation_deg, shift), 320)
    assert check is not None and check.matches >= 50
    assert check.zoom == pytest.approx(zoom, abs=0.003)
    assert check.rotation_deg == pytest.approx(rotation_deg, abs=0.2)
    assert check.shift_px == pytest.approx(math.hypot(*shift), abs=0.5)


def test_a_burned_in_overlay_that_stays_still_does_not_hide_a_zoom(shared):
    """The motorway camera's text (counters, date, site labels) is drawn on the image and does
    not zoom with the scene: the scene's features outnumber it."""
    image, later = _first_frame(shared), _first_frame(shared, index=100)
    zoomed = _moved_view(later, 1.1)
    for x1, y1, x2, y2 in [(0, 0, 62, 30), (32, 29, 95, 38), (142, 6, 200, 14), (222, 29, 255, 38)]:
        zoomed[y1:y2, x1:x2] = later[y1:y2, x1:x2]
    check = measure_view(ViewFeatures(image, 320), zoomed, 320)
    assert check is not None and check.zoom == pytest.approx(1.1, abs=0.005)


@pytest.mark.parametrize("clip", CLIPS)
def test_no_frame_of_a_real_fixed_camera_reads_as_moved(shared, clip):
    config = TypeAdapter(SourceConfig).validate_python(
        {"kind": "video", "path": shared / "data" / "videos" / clip}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", Traffic3dWarning)  # a move would warn
        with open_source(config) as source:
            metas = [meta for meta, _ in source.frames()]
    assert all(meta.camera_moved is False for meta in metas)
    assert sum(meta.view_zoom is not None for meta in metas) > len(metas) / 2, (
        "most checks find the background"
    )


def test_the_guard_can_be_switched_off_and_a_timeline_has_none(shared):
    path = shared / "data" / "videos" / CLIPS[0]
    off = TypeAdapter(SourceConfig).validate_python(
        {"kind": "video", "path": path, "view_guard": {"enabled": False}}
    )
    with open_source(off) as source:
        assert source.view_guard is None
        meta, _ = next(iter(source.frames()))
    assert meta.camera_moved is None and meta.view_zoom is None
    timeline = TypeAdapter(SourceConfig).validate_python(
        {"kind": "timeline", "name": "t", "frames": 3, "fps": 10.0, "width_px": 64, "height_px": 48}
    )
    with open_source(timeline) as source:
        assert source.view_guard is None


def _zoom_in_and_back(shared, guard: ViewGuard, fps=10.0):
    """Ten seconds of a real frame: held for 3 s, zoomed in 20 % for 4 s (an operator looking
    closer), then back; each frame's meta as the guard stamps it."""
    image = _first_frame(shared)
    zoomed = _moved_view(image, 1.2)
    h, w = image.shape[:2]
    out = []
    for f in range(100):
        meta = FrameMeta(frame=f, source="test", timestamp_s=f / fps, width_px=w, height_px=h)
        out.append(guard.stamp(meta, zoomed if 30 <= f < 70 else image))
    return out


def test_a_camera_zoomed_in_and_back_is_flagged_then_cleared_with_a_warning_each(shared):
    guard = ViewGuard(ViewGuardConfig(every_s=0.5, confirm_checks=2), "video:test.mp4")
    with pytest.warns(Traffic3dWarning) as caught:
        metas = _zoom_in_and_back(shared, guard)
    moved = [m.frame for m in metas if m.camera_moved]
    # checks every 5 frames: the zoom is seen at frames 30 and 35, so flagged from 35 to 74
    assert moved == list(range(35, 75))
    assert metas[50].view_zoom == pytest.approx(1.2, abs=0.01)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2
    assert "video:test.mp4: frame 35 (3.5 s): the camera has moved" in messages[0]
    assert re.search(r"\(zoom 1\.(19|20)\d, shift", messages[0])
    assert "frame 75 (7.5 s): the camera is back" in messages[1]


def _played(shared, clip, change, fps=None):
    """A real clip through a guard, each frame changed by `change(t_s, image)`: the stamped metas."""
    capture = cv2.VideoCapture(str(shared / "data" / "videos" / clip))
    fps = fps or capture.get(cv2.CAP_PROP_FPS)
    guard = ViewGuard(ViewGuardConfig(), clip)
    metas, f = [], 0
    while True:
        ok, image = capture.read()
        if not ok:
            break
        h, w = image.shape[:2]
        meta = FrameMeta(frame=f, source=clip, timestamp_s=f / fps, width_px=w, height_px=h)
        metas.append(guard.stamp(meta, change(f / fps, image)))
        f += 1
    capture.release()
    return metas, guard


@pytest.mark.parametrize("clip", CLIPS)
def test_dusk_is_no_move(shared, clip):
    """The light falls to a tenth over 10 s and stays: on the highway the reference then matches
    by 7-20 features only (at no move), and on the wet car park the frames end up with too few
    corners to tell anything, the cars passing being most of what is seen."""
    metas, _ = _played(shared, clip, lambda t, image: dimmed(image, 1.0 - 0.9 * min(1.0, t / 10.0)))
    assert not any(m.camera_moved for m in metas)


def test_a_change_of_light_the_reference_stops_matching_renews_it(shared):
    """The dark tones crushed over 10 s (a gamma of 1 to 8, as night falls and the lamps take
    over): the highway's frames stop matching the first one but each matches the one before,
    unmoved, so the reference follows the light and nothing reads as moved."""
    curves = [
        np.array([255 * (i / 255) ** (1 + 7 * k / 20) for i in range(256)], np.uint8) for k in range(21)
    ]
    metas, guard = _played(
        shared, "cdnet2014_highway.avi", lambda t, image: cv2.LUT(image, curves[round(20 * min(1.0, t / 10))])
    )
    assert guard.renewed > 0 and not any(m.camera_moved for m in metas)


def test_a_stream_that_begins_black_takes_its_first_visible_frame_as_its_view(shared):
    metas, guard = _played(
        shared, "motorway_cctv_320x240.avi", lambda t, image: image * 0 if t < 1.0 else image
    )
    assert not any(m.camera_moved for m in metas) and guard.reference is not None
    assert len(guard.reference.points) >= ViewGuardConfig().min_matches


def test_a_cut_to_another_road_is_a_move_once_it_lasts_lost_s(shared):
    """From 5 s to 13 s the motorway camera shows another road (a preset); its frames match
    neither the calibrated view nor, across the cut, the frame before."""
    other = cv2.resize(_first_frame(shared, "street_overhead_traffic.mp4"), (320, 240))
    with pytest.warns(Traffic3dWarning) as caught:
        metas, _ = _played(
            shared, "motorway_cctv_320x240.avi", lambda t, image: other if 5 <= t < 13 else image
        )
    moved_s = [m.timestamp_s for m in metas if m.camera_moved]
    lost_s = ViewGuardConfig().lost_s
    assert moved_s and 5 + lost_s - 0.5 <= moved_s[0] <= 5 + lost_s + 0.5 and 13 <= moved_s[-1] < 14
    assert "its view no longer matches the calibrated one" in str(caught[0].message)


def test_a_new_view_held_for_adopt_after_s_becomes_view_1(shared):
    """The camera zooms in 20 % at 3 s and stays: moved from 3.5 s, and 5 s after it holds still
    there the new view is view 1, in which it has not moved."""
    image = _first_frame(shared)
    zoomed = _moved_view(image, 1.2)
    guard = ViewGuard(ViewGuardConfig(adopt_after_s=5.0), "video:ptz.mp4")
    h, w = image.shape[:2]
    with pytest.warns(Traffic3dWarning) as caught:
        metas = [
            guard.stamp(
                FrameMeta(frame=f, source="t", timestamp_s=f / 10, width_px=w, height_px=h),
                zoomed if f >= 30 else image,
            )
            for f in range(150)
        ]
    moved = [m.frame for m in metas if m.camera_moved]
    assert moved[0] == 35 and 80 <= moved[-1] < 95
    assert metas[moved[-1] + 1].view_epoch == 1 and not metas[-1].camera_moved
    assert [m.view_epoch for m in metas[: moved[-1] + 1]] == [0] * (moved[-1] + 1)
    assert "it is view 1 from here on" in str(caught[-1].message)
    without = ViewGuard(ViewGuardConfig(), "video:ptz.mp4")
    with pytest.warns(Traffic3dWarning):
        last = [
            without.stamp(m.model_copy(update={"camera_moved": None}), zoomed if m.frame >= 30 else image)
            for m in metas
        ][-1]
    assert last.camera_moved and last.view_epoch == 0, "by default a moved camera stays moved"


def test_only_the_calibrated_view_is_projected():
    tracks = [
        Track(frame=9, track_id=1, box_px=(10, 10, 30, 30), state=TrackState.CONFIRMED, class_name="car")
    ]
    meta = FrameMeta(frame=9, source="t", timestamp_s=0.9, width_px=64, height_px=64, camera_moved=False)
    assert withheld_states(meta.model_copy(update={"view_epoch": 0}), tracks) is None
    assert withheld_states(meta.model_copy(update={"view_epoch": 1}), tracks)[0].invalid_reason == VIEW_MOVED
    assert withheld_states(meta.model_copy(update={"view_epoch": 1}), tracks, epoch=1) is None


def test_camera_auto_calibrates_a_new_view_afresh(tmp_path):
    from traffic3d.core.hooks import StreamInfo
    from traffic3d.plugins.ground import GroundConfig, GroundProjector, _of_view

    projector = GroundProjector(
        GroundConfig(camera="auto", auto_minutes=1.0, auto_write=tmp_path / "cam.yaml")
    )
    projector.traffic3d_stream_start(stream=StreamInfo("t", 10.0, 640, 480))
    first = projector.calibrator
    meta = FrameMeta(
        frame=600, source="t", timestamp_s=60.0, width_px=640, height_px=480, camera_moved=False, view_epoch=1
    )
    with pytest.warns(Traffic3dWarning, match="holds view 1 from frame 600: calibrating it afresh"):
        assert projector.traffic3d_project(frame=meta, tracks=[]) == []
    assert projector.calibrator is not first and projector.calibrator.next_try_s == 120.0
    assert projector.view.epoch == 1
    assert _of_view(tmp_path / "cam.yaml", 0) == tmp_path / "cam.yaml"
    assert _of_view(tmp_path / "cam.yaml", 2) == tmp_path / "cam.view2.yaml", (
        "each view's camera beside the first"
    )


def test_a_frame_whose_camera_moved_gets_every_confirmed_track_withheld():
    tracks = [
        Track(frame=4, track_id=i, box_px=(10, 10, 30, 30), state=state, class_name="car")
        for i, state in enumerate([TrackState.CONFIRMED, TrackState.TENTATIVE, TrackState.CONFIRMED])
    ]
    meta = FrameMeta(frame=4, source="test", timestamp_s=0.4, width_px=64, height_px=64)
    assert withheld_states(meta, tracks) is None
    assert withheld_states(meta.model_copy(update={"camera_moved": False}), tracks) is None
    states = withheld_states(meta.model_copy(update={"camera_moved": True}), tracks)
    assert [(s.track_id, s.valid, s.invalid_reason) for s in states] == [
        (0, False, VIEW_MOVED),
        (2, False, VIEW_MOVED),
    ]


@pytest.mark.parametrize(
    "reason, rests",
    [(VIEW_MOVED, 1), ("the box is cut by the image border", 2)],
    ids=["camera moved: the rest holds", "another invalid state: the track is lost, its rest ends"],
)
def test_a_vehicle_at_rest_stays_at_rest_while_the_camera_is_away(reason, rests):
    """A vehicle brakes to rest and stays 30 s; for 8 s in the middle (longer than track_gap_s)
    its states are invalid."""
    fps = 10.0
    frames = []
    x = 0.0
    for f in range(400):
        speed = max(0.0, 20.0 - 4.0 * f / fps)  # brakes from 20 m/s to rest in 5 s
        x += speed / fps
        if 150 <= f < 230:
            frames.append([GroundState(frame=f, track_id=3, valid=False, invalid_reason=reason)])
        else:
            frames.append(
                [GroundState(frame=f, track_id=3, valid=True, x_m=x, y_m=0.0, position_sigma_m=0.1)]
            )
    plugin = StationaryEvents(StationaryConfig(min_duration_s=3.0, track_gap_s=3.0))
    complete = [e for e in feed_events(plugin, frames, fps, (640, 480)) if not e.ongoing]
    assert len(complete) == rests
    if rests == 1:
        assert complete[0].end_frame == 399, "one rest, from the halt to the stream's end"


def test_the_source_stamps_frames_with_the_view_and_a_run_withholds_their_states(shared, tmp_path):
    """A real clip whose camera zooms in 20 % for 4 s, run through the chain with the motorway
    camera's calibration: the frames log says when, the ground states of those frames are
    withheld, and both warnings are given."""
    from traffic3d.core.commands.run import summary
    from traffic3d.core.runtime.config import read_yaml, validate_config
    from traffic3d.core.runtime.eventlog import read_records
    from traffic3d.core.runtime.manifest import read_manifest
    from traffic3d.core.runtime.runner import run
    from traffic3d.core.serve.run_view import RunView

    from .conftest import REPO

    capture = cv2.VideoCapture(str(shared / "data" / "videos" / CLIPS[0]))
    fps = capture.get(cv2.CAP_PROP_FPS)
    clip = tmp_path / "zoomed.avi"
    writer = cv2.VideoWriter(str(clip), cv2.VideoWriter_fourcc(*"MJPG"), fps, (320, 240))
    for f in range(250):
        ok, image = capture.read()
        assert ok
        writer.write(_moved_view(image, 1.2) if 100 <= f < 200 else image)
    writer.release()
    config = read_yaml(REPO / "configs" / "motorway-cctv.yaml")
    config["source"] = {"kind": "video", "path": str(clip)}
    config["events"] = {"plugins": []}
    loaded = validate_config(config, "test", REPO / "configs")
    with pytest.warns(Traffic3dWarning) as caught:
        run(loaded, tmp_path / "run")
    metas = read_records(tmp_path / "run" / "frames.arrow", FrameMeta)
    moved = [m.frame for m in metas if m.camera_moved]
    assert moved and 100 < moved[0] <= 125 and 200 < moved[-1] < 225
    states = read_records(tmp_path / "run" / "ground.arrow", GroundState)
    during = [s for s in states if moved[0] <= s.frame <= moved[-1]]
    assert during and all(s.invalid_reason == VIEW_MOVED for s in during)
    assert any(s.valid for s in states if s.frame < 100)
    messages = " ".join(str(w.message) for w in caught)
    assert "the camera has moved" in messages and "the camera is back" in messages
    changes = read_manifest(tmp_path / "run").runtime["view_changes"]
    assert [(c["frame"], c["camera_moved"]) for c in changes] == [(moved[0], True), (moved[-1] + 1, False)]
    assert "left or regained its calibrated view 2 times" in summary(
        read_manifest(tmp_path / "run"), tmp_path / "run"
    )
    from traffic3d.core.tools.render import render_run

    def banner_red(span):  # red pixels at the foot of the first drawn frame
        render_run(tmp_path / "run", tmp_path / "drawn.mp4", span)
        ok, drawn = cv2.VideoCapture(str(tmp_path / "drawn.mp4")).read()
        assert ok
        foot = drawn[-24:, :320].astype(int)
        return int(((foot[..., 2] > 150) & (foot[..., 1] < 100) & (foot[..., 0] < 100)).sum())

    assert banner_red(f"{moved[0] + 5}:{moved[0] + 6}") > 50 and banner_red("50:51") == 0, "the video says so"
    from .test_cli import cli

    code, out, _ = cli("inspect", tmp_path / "run")
    assert code == 0 and f"frame {moved[0]}: the camera left its calibrated view" in out
    assert f"frame {moved[-1] + 1}: the camera came back to its calibrated view" in out
    view = RunView(tmp_path / "run")  # the operator's page says why the road is empty
    away, before = view.ground_at(moved[0] + 10), view.ground_at(50)
    assert away["camera_moved"] is True and away["vehicles"] == [] and away["view_zoom"] > 1.1
    assert before["camera_moved"] is False


def _meta(f, moved=False, epoch=0):
    return FrameMeta(
        frame=f,
        source="t",
        timestamp_s=f / 10,
        width_px=160,
        height_px=120,
        camera_moved=moved,
        view_epoch=epoch,
    )


@pytest.mark.parametrize("flagged", [True, False], ids=["guarded", "unguarded"])
def test_bgsub_does_not_learn_a_view_the_camera_has_left(flagged):
    """A grey road for 60 frames, then 2000 frames of another view (an operator's long look at
    an incident: four times the history), then the road again with one car: the model fed the
    other view takes the road itself for foreground, the guarded one sees only the car."""
    from traffic3d.core.hooks import StreamInfo
    from traffic3d.plugins.bgsub import BackgroundSubtraction, BgSubConfig

    rng = np.random.default_rng(0)
    road = np.full((120, 160, 3), 90, np.uint8) + rng.integers(0, 3, (120, 160, 3), dtype=np.uint8)
    other = np.full((120, 160, 3), 200, np.uint8)
    detector = BackgroundSubtraction(BgSubConfig(history=500, warmup_frames=10, min_area_px=100))
    detector.traffic3d_stream_start(stream=StreamInfo("t", 10.0, 160, 120))
    for f in range(60):
        detector.traffic3d_detect(frame=_meta(f), image=road)
    for f in range(60, 2060):
        assert detector.traffic3d_detect(frame=_meta(f, moved=flagged), image=other) == [] or not flagged
    car = road.copy()
    car[50:70, 60:100] = 20
    found = detector.traffic3d_detect(frame=_meta(2060), image=car)
    boxes = [d.box_px for d in found]
    if flagged:
        assert boxes == [(60.0, 50.0, 100.0, 70.0)], "the car alone, on the road the model still knows"
    else:
        assert any((b[2] - b[0]) * (b[3] - b[1]) > 4000 for b in boxes), "the whole road reads as foreground"


def test_a_new_view_adopted_is_learned_afresh_by_bgsub_and_starts_with_no_track():
    from traffic3d.core.hooks import StreamInfo
    from traffic3d.plugins.bgsub import BackgroundSubtraction, BgSubConfig
    from traffic3d.plugins.iou import IouTracker, IouTrackerConfig
    from traffic3d.schemas import Detection

    detector = BackgroundSubtraction(BgSubConfig(warmup_frames=5))
    detector.traffic3d_stream_start(stream=StreamInfo("t", 10.0, 160, 120))
    for f in range(20):
        detector.traffic3d_detect(frame=_meta(f), image=np.full((120, 160, 3), 90, np.uint8))
    assert detector.seen == 20
    detector.traffic3d_detect(frame=_meta(20, epoch=1), image=np.full((120, 160, 3), 150, np.uint8))
    assert detector.seen == 1 and detector.view.epoch == 1, "warm-up again on the new view"

    tracker = IouTracker(IouTrackerConfig(n_init=1, max_age=5))
    tracker.traffic3d_stream_start(stream=StreamInfo("t", 10.0, 160, 120))
    car = [Detection(frame=0, box_px=(10, 10, 40, 30), score=0.9, class_name="car")]
    first = tracker.traffic3d_track(frame=_meta(0), detections=car)[0].track_id
    for f in range(1, 40):  # away for 4 s, far longer than max_age: the track waits as it was
        held = tracker.traffic3d_track(frame=_meta(f, moved=True), detections=[])
        assert [(t.track_id, t.box_px) for t in held] == [(first, (10.0, 10.0, 40.0, 30.0))]
    back = tracker.traffic3d_track(frame=_meta(40), detections=car)
    assert [t.track_id for t in back] == [first], "the vehicle still there keeps its track"
    new_view = tracker.traffic3d_track(frame=_meta(41, epoch=1), detections=car)
    assert [t.track_id for t in new_view] == [first + 1], "a new view starts with no track (ids never reused)"
