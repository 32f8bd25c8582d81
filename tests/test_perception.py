"""Detectors and trackers on real footage, synthetic scenes and bad input."""

import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from traffic3d.core.bench.detection import FIRST, gt_mask
from traffic3d.core.bench.tracking import evaluate, synthetic_frames
from traffic3d.core.errors import ConfigError, FormatError, SourceError
from traffic3d.core.formats.mot_detections import read_mot
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.models.store import MODELS, fetch, model_path
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.runtime.runner import run
from traffic3d.core.synth.world import synthesize
from traffic3d.plugins.bgsub import BackgroundSubtraction, BgSubConfig
from traffic3d.plugins.deepsort import DeepSort, DeepSortConfig
from traffic3d.plugins.replay import ReplayConfig
from traffic3d.plugins.yolox import Yolox, YoloxConfig
from traffic3d.schemas import Detection, FrameMeta, Track

from .conftest import serve_folder


def _frames(path: Path, count: int, start: int = 0) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    capture.set(cv2.CAP_PROP_POS_FRAMES, start)
    return [capture.read()[1] for _ in range(count)]


def _meta(i, image):
    return FrameMeta(
        frame=i, source="t", timestamp_s=i / 30, width_px=image.shape[1], height_px=image.shape[0]
    )


def test_bgsub_finds_the_cdnet_vehicles_with_outlines(shared):
    frames = _frames(shared / "data" / "videos" / "cdnet2014_highway.avi", FIRST + 300)
    detector = BackgroundSubtraction(BgSubConfig(scale=1.0, min_area_px=100, warmup_frames=0))
    detector.traffic3d_stream_start(StreamInfo("cdnet", 60, 320, 240))
    truth = shared / "data" / "videos" / "cdnet2014_highway_groundtruth"
    roi = cv2.imread(str(truth / "ROI.bmp"), cv2.IMREAD_GRAYSCALE) > 0
    hits = total = 0
    for i, image in enumerate(frames):
        mask = detector.foreground(image)
        found = detector.blobs(i, mask, image)
        mask = mask > 0
        if i >= FIRST:
            gt = gt_mask(truth, i)
            total += int(((gt == 255) & roi).sum())
            hits += int(((gt == 255) & roi & mask).sum())
            assert all(d.contour_px and len(d.contour_px) >= 3 and d.appearance for d in found)
    assert hits / total > 0.7


def test_bgsub_refuses_a_frame_without_pixels():
    detector = BackgroundSubtraction(BgSubConfig())
    detector.traffic3d_stream_start(StreamInfo("x", 30, 64, 48))
    with pytest.raises(ConfigError, match="frame 7"):
        detector.traffic3d_detect(
            FrameMeta(frame=7, source="x", timestamp_s=0, width_px=64, height_px=48),
            np.zeros((0, 0, 3), np.uint8),
        )


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    out = tmp_path_factory.mktemp("world")
    synthesize("rear_end", out, (640, 360))
    return out


@pytest.mark.parametrize("tracker", ["deepsort", "iou"])
def test_trackers_keep_identities_on_exact_synthetic_boxes(world, tracker):
    metrics = evaluate(synthetic_frames(world, "truth"), tracker, 30, (640, 360))
    assert metrics["idf1"] >= 0.9 and metrics["id_switches"] == 0


def test_trackers_swap_in_the_yaml(world, tmp_path):
    config = {
        "source": {"kind": "video", "path": str(world / "video.mp4")},
        "detector": {"plugin": "bgsub", "bgsub": {"warmup_frames": 10}},
        "tracker": {"plugin": "iou"},
        "projector": {"plugin": "ground", "ground": {"camera": str(world / "camera.yaml")}},
        "events": {"plugins": ["kinematic", "collision"]},
        "output": {"dir": str(tmp_path / "run")},
    }
    run(validate_config(config, "test", tmp_path), tmp_path / "run")
    tracks = read_records(tmp_path / "run" / "tracks.arrow", Track)
    assert tracks and {t.track_id for t in tracks}


def test_deepsort_reports_image_velocity_of_the_bottom_centre():
    tracker = DeepSort(DeepSortConfig(n_init=2))
    tracker.traffic3d_stream_start(StreamInfo("x", 30, 640, 360))
    for f in range(20):
        x = 100 + 3 * f
        tracks = tracker.traffic3d_track(
            FrameMeta(frame=f, source="x", timestamp_s=f / 30, width_px=640, height_px=360),
            [Detection(frame=f, box_px=(x, 100, x + 40, 130), score=0.9, class_name="car")],
        )
    (track,) = tracks
    assert track.velocity_pxps[0] == pytest.approx(90, rel=0.1) and abs(track.velocity_pxps[1]) < 5


@pytest.fixture(scope="module")
def yolox_model(shared):
    return shared / "models" / "yolox_nano" / "yolox_nano.onnx"


def test_yolox_finds_motorway_vehicles(shared, yolox_model):
    (image,) = _frames(shared / "data" / "videos" / "motorway_cctv_320x240.avi", 1, 100)
    detector = Yolox(YoloxConfig(model=yolox_model))
    detector.traffic3d_stream_start(StreamInfo("m", 25, 320, 240))
    found = detector.traffic3d_detect(_meta(0, image), image)
    assert len(found) >= 5 and {d.class_name for d in found} <= {"car", "bus", "truck"}
    assert all(0 <= d.box_px[0] < d.box_px[2] <= 320 for d in found)


def test_a_model_file_that_is_not_onnx_is_refused(tmp_path):
    bad = tmp_path / "model.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(FormatError, match="is not a model onnxruntime can load"):
        Yolox(YoloxConfig(model=bad))


def test_a_missing_model_says_how_to_fetch_it(tmp_path, monkeypatch):
    monkeypatch.setenv("TRAFFIC3D_MODELS", str(tmp_path))
    with pytest.raises(SourceError, match="traffic3d models fetch yolox-nano"):
        model_path("yolox-nano")


@pytest.fixture
def model_server(yolox_model, tmp_path):
    """An HTTP server on 127.0.0.1 serving the shared model file and a corrupted copy."""
    root = tmp_path / "served"
    root.mkdir()
    (root / "yolox_nano.onnx").write_bytes(yolox_model.read_bytes())
    (root / "broken.onnx").write_bytes(yolox_model.read_bytes()[:-10] + b"0123456789")

    with serve_folder(root) as (base, _):
        yield base


def test_fetch_downloads_and_checks_the_sha256(model_server, tmp_path, yolox_model):
    path = fetch("yolox-nano", tmp_path / "models", url=f"{model_server}/yolox_nano.onnx", quiet=True)
    assert hashlib.sha256(path.read_bytes()).hexdigest() == MODELS["yolox-nano"].sha256
    Yolox(YoloxConfig(model=path))  # and it loads


def test_fetch_refuses_a_file_with_the_wrong_checksum(model_server, tmp_path):
    with pytest.raises(FormatError, match="has SHA-256"):
        fetch("yolox-nano", tmp_path / "models", url=f"{model_server}/broken.onnx", quiet=True)
    assert not list((tmp_path / "models").glob("*.onnx"))


def test_replay_reads_a_mot_file_and_names_a_malformed_line(tmp_path):
    good = tmp_path / "det.txt"
    good.write_text("1,-1,10,20,30,40,0.9,-1,-1,-1\n2,-1,12,20,30,40,0.8,-1,-1,-1\n")
    dets = read_mot(good, "car")
    assert [d.frame for d in dets] == [0, 1] and dets[0].box_px == (10, 20, 40, 60)
    bad = tmp_path / "bad.txt"
    bad.write_text("1,-1,10,20,30,40,0.9\n2,-1,ten,20,30,40,0.8\n")
    with pytest.raises(FormatError, match="line 2"):
        read_mot(bad, "car")
    with pytest.raises(ValueError, match="does not exist"):
        ReplayConfig(path=tmp_path / "none.txt")


def test_replay_skips_the_row_of_minus_ones_that_marks_a_frame_without_detections(tmp_path):
    path = tmp_path / "det.txt"
    path.write_text("1,-1,-1,-1,-1,-1,-1,-1,-1,-1\n2,-1,12,20,30,40,0.8,2,-1,-1\n")
    assert [d.frame for d in read_mot(path, "car")] == [1]
    path.write_text("1,-1,-1,-1,-1,-1,0.5,-1,-1,-1\n")
    with pytest.raises(FormatError, match="line 1"):
        read_mot(path, "car")


def _predict(kf):
    """filterpy's own predict, with the noise of the box's height (the bank's model)."""
    from traffic3d.core.tracking.kalman import set_box_noise

    set_box_noise(kf, float(max(kf.x[3, 0], 1.0)))
    kf.predict()


def _update(kf, xyah):
    from traffic3d.core.tracking.kalman import set_box_noise

    set_box_noise(kf, float(max(kf.x[3, 0], 1.0)))
    kf.update(xyah.reshape(4, 1))


def _mahalanobis_sq(kf, measurements):
    """Squared Mahalanobis distances from the predicted box, written out from filterpy's state."""
    from traffic3d.core.tracking.kalman import set_box_noise

    set_box_noise(kf, float(max(kf.x[3, 0], 1.0)))
    S = kf.H @ kf.P @ kf.H.T + kf.R
    d = measurements - (kf.H @ kf.x).ravel()
    return np.einsum("ij,jk,ik->i", d, np.linalg.inv(S), d)


def test_the_filter_bank_steps_are_filterpys_own():
    from traffic3d.core.tracking.kalman import BoxFilterBank, new_box_filter

    predict, update, mahalanobis_sq = _predict, _update, _mahalanobis_sq

    rng = np.random.default_rng(3)
    boxes = rng.uniform([100, 100, 0.5, 20], [800, 500, 2.0, 120], size=(6, 4))
    bank = BoxFilterBank(1.0)
    for b in boxes:
        bank.add(b)
    reference = [new_box_filter(b, 1.0) for b in boxes]
    for step in range(5):
        bank.predict()
        for kf in reference:
            predict(kf)
        z = boxes + rng.normal(0, 2, boxes.shape)
        rows = [0, 2, 3, 5] if step % 2 else list(range(6))  # some tracks unmatched on odd steps
        bank.update(rows, z[rows])
        for i in rows:
            update(reference[i], z[i])
    for i, kf in enumerate(reference):
        assert np.allclose(bank.filter(i).x, kf.x, atol=1e-9) and np.allclose(
            bank.filter(i).P, kf.P, atol=1e-9
        )
    bank.predict()
    for kf in reference:
        predict(kf)
    z = boxes + 3.0
    assert np.allclose(
        bank.mahalanobis_sq(range(6), z), np.array([mahalanobis_sq(kf, z) for kf in reference]), atol=1e-9
    )
    bank.keep(np.array([True, False, True, False, False, True]))
    assert len(bank) == 3 and np.allclose(bank.filter(1).x, reference[2].x, atol=1e-9)
    assert np.allclose(bank.mahalanobis_sq([1], z[2:3]), mahalanobis_sq(reference[2], z[2:3]), atol=1e-9)
    with pytest.raises(RuntimeError, match="twice"):
        bank.update([1], boxes[1:2])
        bank.update([1], boxes[1:2])


@settings(max_examples=60, deadline=None)
@given(
    rows=st.lists(
        st.tuples(
            st.integers(1, 50),
            st.floats(-1, 600, allow_nan=False),
            st.floats(-1, 500, allow_nan=False),
            st.floats(0.5, 90),
            st.floats(0.5, 90),
            st.floats(-0.5, 1.5),
        ),
        max_size=40,
    ),
    empties=st.lists(st.integers(1, 50), max_size=3),
    separator=st.sampled_from([",", ", ", " "]),
    score_min=st.sampled_from([0.0, 0.25]),
)
def test_a_mot_file_reads_the_same_by_columns_as_line_by_line(
    tmp_path_factory, rows, empties, separator, score_min
):
    """The NumPy reading of a well-formed file gives exactly the line-by-line reading's
    detections; a file it cannot take (whitespace-separated) goes line by line."""
    from traffic3d.core.formats.mot_detections import _columns, _detections, _lines

    lines = [separator.join(map(str, (f, -1, x, y, w, h, s, 2, -1, -1))) for f, x, y, w, h, s in rows]
    lines += [separator.join([str(f)] + ["-1"] * 9) for f in empties]
    path = tmp_path_factory.mktemp("mot") / "det.txt"
    path.write_text("\n".join(lines) + "\n")
    by_lines = _detections(_lines(path, path.read_text())[0], "car", score_min)
    assert read_mot(path, "car", score_min) == by_lines
    assert (_columns(path.read_text()) is not None) is (separator != " " or not lines)


def test_the_detection_bench_says_why_yolox_did_not_run(tmp_path, capsys):
    """A model it cannot load is a reason in the figures and on stderr, never a silent null."""
    from traffic3d.core.bench.detection import _yolox

    detector, reason = _yolox(tmp_path / "missing.onnx")
    assert detector is None and "missing.onnx" in reason
    assert f"bench detection: yolox not run: {reason}" in capsys.readouterr().err
