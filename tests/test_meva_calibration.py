"""`bench meva --calibration auto` on a synthetic camera in MEVA's layout (where the answer is
known), and on the shared MEVA set (where every camera is refused, each with its reason)."""

import json

import numpy as np
import pytest

from traffic3d.core.bench.meva import bench_meva
from traffic3d.core.errors import CalibrationError
from traffic3d.core.formats.krtd import format_krtd
from traffic3d.core.runtime.eventlog import read_table
from traffic3d.core.synth.lane_traffic import lane_traffic
from traffic3d.core.synth.world import world_camera
from traffic3d.schemas import GroundState

from .conftest import REPO

CLIP = "2020-01-01.10-00-00.10-02-00.synth.S001"  # two minutes at 30 fps


def _synthetic_meva(root):
    """One clip of the synthetic world's camera: cars driving down three lanes and across two
    (the boxes of real-sized cars, half a pixel of noise), one after another, in KPF files."""
    truth = world_camera()
    folder = root / CLIP
    folder.mkdir(parents=True)
    geom, types = [], []
    traffic = lane_traffic(truth, np.random.default_rng(7), noise_px=0.5, boxes=True, along_per_lane=14)
    for k, t in enumerate(traffic, 1):
        types.append(f"- {{ types: {{id1: {k}, cset3: {{vehicle: 1.0}} }} }}")
        for frame, box in zip(t.frames + 30 * k, t.boxes_px, strict=True):
            x1, y1, x2, y2 = box
            geom.append(
                f"- {{ geom: {{id1: {k}, id0: {len(geom)}, ts0: {frame}, g0: {x1:.2f} {y1:.2f} {x2:.2f} {y2:.2f} }} }}"
            )
    (folder / "geom.yml").write_text("\n".join(geom) + "\n")
    (folder / "types.yml").write_text("\n".join(types) + "\n")
    (folder / "activities.yml").write_text(
        "- { act: {act2: {vehicle_starts: 1.0}, id2: 1, timespan: [{tsr0: [30, 60]}], "
        "actors: [{id1: 1, timespan: [{tsr0: [30, 60]}]}]} }\n"
    )
    (folder / "camera.krtd").write_text(format_krtd(truth))
    (root / "clips.csv").write_text(f"clip,frame_size\n{CLIP},{truth.width_px}x{truth.height_px}\n")
    return truth


def _speeds(run_dir) -> np.ndarray:
    table = read_table(run_dir / "ground.arrow", GroundState)
    speeds = np.array([v for v in table.column("speed_mps").to_pylist() if v is not None])
    assert len(speeds) > 500
    return speeds


def test_a_camera_calibrated_from_its_traffic_measures_what_its_krtd_model_does(tmp_path):
    _synthetic_meva(tmp_path / "data")
    out = tmp_path / "out"
    result = bench_meva(
        tmp_path / "data", out, REPO / "configs" / "meva.yaml", [], workers=1, calibration="auto"
    )
    camera = result["cameras"]["S001"]
    assert camera["frame"] is False and camera["vehicle_tracks"] > 60
    assert camera["focal_rel_error"] < 0.05 and camera["tilt_error_deg"] < 1.0
    assert camera["camera_file"] == str(out / "cameras" / "S001.yaml")
    assert json.loads((out / "calibration.json").read_text()) == result["cameras"]
    assert result["calibration"] == "auto" and result["clips"] == 1
    assert set(result["krtd_on_the_same_clips"]) == {"mean", "activities"}
    assert (out / "krtd" / "sys.json").is_file() and (out / "sys.json").is_file()
    # the same vehicles at the same speeds, within the lanes' scale (a few per cent)
    auto, krtd = _speeds(out / "runs" / CLIP), _speeds(out / "krtd" / "runs" / CLIP)
    assert np.median(auto) == pytest.approx(np.median(krtd), rel=0.05)


def test_when_no_camera_calibrates_the_bench_stops_with_the_first_reason(shared, tmp_path):
    import shutil

    data = tmp_path / "meva"
    data.mkdir()
    name = "2018-03-15.15-35-00.15-40-01.school.G639"
    shutil.copytree(shared / "data" / "meva" / name, data / name)
    rows = (shared / "data" / "meva" / "clips.csv").read_text().splitlines()
    (data / "clips.csv").write_text("\n".join([rows[0], *[r for r in rows if r.startswith(name)]]) + "\n")
    with pytest.raises(
        CalibrationError, match=r"none of its 1 cameras calibrates from its traffic .*G639: only"
    ):
        bench_meva(data, tmp_path / "out", REPO / "configs" / "meva.yaml", [], workers=1, calibration="auto")
    reasons = json.loads((tmp_path / "out" / "calibration.json").read_text())
    assert set(reasons) == {"G639"} and reasons["G639"]["refused"]


def test_a_camera_frame_that_is_no_image_is_a_one_line_error_naming_it(tmp_path):
    from traffic3d.core.bench.meva_calibration import camera_frame
    from traffic3d.core.errors import FormatError

    (tmp_path / "frames").mkdir()
    assert camera_frame(tmp_path, "G000") is None  # no frame: calibrated from the tracks alone
    (tmp_path / "frames" / "G000.png").write_bytes(b"not a png")
    with pytest.raises(FormatError, match=r"frames/G000.png: not a readable image"):
        camera_frame(tmp_path, "G000")
