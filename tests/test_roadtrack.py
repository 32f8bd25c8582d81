"""RoadTrack's scoring protocol on hand-made cases, its files, and the bench on a few real sequences."""

import json
import math

import numpy as np
import pytest

from traffic3d.core.bench.roadtrack import bench_roadtrack, stopped_reports
from traffic3d.core.errors import ConfigError, FormatError
from traffic3d.core.roadtrack.files import camera_of, read_cameras, read_ground_truth
from traffic3d.core.roadtrack.scoring import (
    box_iou,
    matched_event_ious,
    recall_at,
    score_sequence,
)

from .conftest import REPO

BOX = (100.0, 100.0, 120.0, 120.0)
SHIFTED = (104.0, 100.0, 124.0, 120.0)  # IoU 16/24 = 0.667 with BOX
FAR = (300.0, 300.0, 320.0, 320.0)


def _frames(first, last, box=BOX):
    return {f: box for f in range(first, last)}


def test_box_iou_of_known_overlaps():
    assert box_iou(BOX, BOX) == 1.0
    assert box_iou(BOX, SHIFTED) == pytest.approx(16 / 24)
    assert box_iou(BOX, FAR) == 0.0


@pytest.mark.parametrize(
    "reported, tp, misses, fp, latency",
    [
        ({1: _frames(0, 100)}, 1, 0, 0, 0),
        ({1: _frames(80, 100, SHIFTED)}, 1, 0, 0, 80),
        ({1: _frames(81, 100)}, 0, 1, 0, None),
        ({1: _frames(50, 100), 2: _frames(0, 40, FAR)}, 1, 0, 1, 50),
        ({1: {**_frames(0, 100), **_frames(100, 111)}}, 1, 0, 0, 0),
        ({1: {**_frames(0, 100), **_frames(100, 112)}}, 1, 0, 1, 0),
        ({}, 0, 1, 0, None),
    ],
    ids=[
        "reported on every frame: a hit at once",
        "20 % of the frames, from frame 80: a hit with latency 80",
        "19 % of the frames: a miss",
        "a second identity elsewhere: one false positive",
        "reported 11 frames past the truth: 100 of 111 good, not false",
        "reported 12 frames past the truth: 100 of 112 good, false",
        "nothing reported: a miss",
    ],
)
def test_protocol_on_one_stopped_vehicle_of_100_frames(reported, tp, misses, fp, latency):
    score = score_sequence({0: _frames(0, 100)}, reported)
    assert (score.tp, score.misses, score.fp) == (tp, misses, fp)
    assert score.latencies_frames == ([] if latency is None else [latency])


def test_each_miss_and_false_positive_is_listed_with_what_it_came_short_by():
    # the truth 0-99; identity 1 matches it on 90-99 only (10 %, a miss), and is reported
    # over 90-129, 10 of 40 frames matching (a false positive); identity 2 overlaps nothing
    reported = {1: {**_frames(90, 100), **_frames(100, 130)}, 2: _frames(0, 10, FAR)}
    score = score_sequence({0: _frames(0, 100)}, reported)
    assert (score.tp, score.misses, score.fp) == (0, 1, 2)
    miss, first, second = score.errors
    assert miss == {
        "kind": "miss",
        "identity": 0,
        "frames": [0, 99],
        "count": 100,
        "matched": 10,
        "needed": 20,
        "nearest": {"identity": 1, "frames": [90, 129], "matched_frames": 10},
    }
    assert first["kind"] == "false_positive" and first["identity"] == 1
    assert (first["count"], first["matched"], first["needed"]) == (40, 10, 36)
    assert first["nearest"] == {"identity": 0, "frames": [0, 99], "matched_frames": 10}
    assert second["nearest"] is None, "a report that overlaps no vehicle has no nearest"
    assert score_sequence({0: _frames(0, 100)}, {1: _frames(0, 100)}).errors == []


def test_every_report_on_a_sequence_without_stopped_vehicles_is_false():
    score = score_sequence({}, {1: _frames(0, 10), 2: _frames(5, 50, FAR)})
    assert (score.tp, score.misses, score.fp) == (0, 0, 2)
    assert score.summary()["precision"] == 0.0


def test_event_iou_pairs_vehicles_and_tracks_one_to_one():
    truth = {0: _frames(0, 100), 1: _frames(0, 100, FAR)}
    tracks = {5: _frames(0, 50), 6: _frames(0, 100, FAR), 7: _frames(0, 100)}
    assert matched_event_ious(truth, tracks) == [1.0, 1.0]
    assert matched_event_ious(truth, {5: _frames(0, 50)}) == [0.5, 0.0]
    assert recall_at([0.5, 0.0, 0.25]) == {"0": 0.6667, "0.1": 0.6667, "0.2": 0.6667, "0.3": 0.3333}


@pytest.mark.parametrize(
    "line, message",
    [
        ("0,0,1,1,5,5,1,2", "1..10000000"),
        ("3000000000,0,1,1,5,5,1,2", "1..10000000"),
        ("1,0,1,1,nan,5,1,2", "not a finite number"),
        ("1,0,a,1,5,5,1,2", "not a number"),
        ("1,0,1,1", "expected frame,id"),
    ],
    ids=["frame 0", "a frame of three billion", "a NaN width", "a word", "a short line"],
)
def test_a_bad_ground_truth_line_is_one_line_naming_file_and_line(tmp_path, line, message):
    path = tmp_path / "gt.txt"
    path.write_text(f"1,0,1,1,5,5,1,2\n{line}\n")
    with pytest.raises(FormatError, match=message) as error:
        read_ground_truth(path)
    assert f"{path} line 2" in str(error.value)


def test_ground_truth_frames_become_0_based(tmp_path):
    path = tmp_path / "gt.txt"
    path.write_text("233,0,334,194,16,20,0.59,2\n")
    assert read_ground_truth(path) == {0: {232: (334.0, 194.0, 350.0, 214.0)}}


def test_sequence_names_give_their_camera():
    assert camera_of("04-14_09_K295_179") == "K295"
    with pytest.raises(FormatError, match="MM-DD_HH"):
        camera_of("K295")


def test_the_shared_cameras_read_as_homography_files(shared):
    cameras = read_cameras(shared / "data" / "roadtrack" / "cameras.json", 640, 540)
    assert sorted(cameras) == ["K204", "K211", "K221", "K295"]
    assert cameras["K204"].units_per_m == 9.2


def _subset(shared, tmp_path, sequences: list[tuple[str, str]]):
    """A data folder laid out like RoadTrack's holding only these (folder, name) sequences."""
    source = shared / "data" / "roadtrack"
    data = tmp_path / "data"
    for kind in ("P", "N"):
        (data / "sequences" / kind).mkdir(parents=True)
    (data / "cameras.json").write_text((source / "cameras.json").read_text())
    for kind, name in sequences:
        (data / "sequences" / kind / name).symlink_to(source / "sequences" / kind / name)
    return data


def test_the_bench_scores_real_sequences(shared, tmp_path):
    """Two stop sequences and one of normal traffic through the shipped template."""
    data = _subset(
        shared,
        tmp_path,
        [("P", "04-14_09_K295_179"), ("P", "04-12_15_K295_1087"), ("N", "04-11_17_K204_2000")],
    )
    result = bench_roadtrack(data, tmp_path / "out", REPO / "configs" / "roadtrack.yaml", [], workers=1)
    written = json.loads((tmp_path / "out" / "roadtrack.json").read_text())
    assert written["sequences"] == 3 and written["stopped_vehicles"] == result["tp"] + result["misses"]
    assert result["tp"] == 2 and result["fp"] == 0, "both stopped vehicles found, nothing in normal traffic"
    assert result["latency_frames"] < 40
    assert set(result["per_camera"]) == {"K204", "K295"}
    for name in ("04-14_09_K295_179", "04-12_15_K295_1087"):
        run = tmp_path / "out" / "runs" / name
        reported, tracks = stopped_reports(run)
        assert reported and len(tracks) > len(reported)
        assert stopped_reports(run, all_tracks=False) == (reported, {}), (
            "the stopped boxes alone, as reported"
        )


@pytest.mark.parametrize("robust_rest, fp", [("true", 0), ("false", 1)])
def test_two_far_vehicles_swapped_by_the_tracker_are_no_stop(shared, tmp_path, robust_rest, fp):
    """Normal traffic on K221 in which the tracker swaps a far car for the one behind it: the
    least-squares speed over the swap reads as a rest, the median slope does not
    (`stationary`'s `robust_rest`)."""
    name = "04-24_13_K221_2000"
    data = _subset(shared, tmp_path, [("N", name)])
    overrides = [f"events.stationary.robust_rest={robust_rest}"]
    result = bench_roadtrack(
        data, tmp_path / "out", REPO / "configs" / "roadtrack.yaml", overrides, workers=1
    )
    assert result["fp"] == fp
    errors = [json.loads(line) for line in (tmp_path / "out" / "errors.jsonl").read_text().splitlines()]
    assert [(e["sequence"], e["camera"], e["kind"]) for e in errors] == [
        (name, "K221", "false_positive")
    ] * fp


def test_the_bench_runs_only_the_sequences_a_pattern_names(shared, tmp_path):
    data = _subset(shared, tmp_path, [("N", "04-11_17_K204_2000"), ("N", "04-24_13_K221_2000")])
    template = REPO / "configs" / "roadtrack.yaml"
    result = bench_roadtrack(data, tmp_path / "out", template, [], workers=1, pattern="*_K204_*")
    assert result["sequences"] == 1 and set(result["per_camera"]) == {"K204"}
    assert not (tmp_path / "out" / "runs" / "04-24_13_K221_2000").exists()
    with pytest.raises(ConfigError, match="'K999': no sequence"):
        bench_roadtrack(data, tmp_path / "out", template, [], workers=1, pattern="K999")


@pytest.mark.parametrize(
    "turn_deg, scale, mirrored",
    [(37.0, 2.5, False), (90.0, 0.4, True)],
    ids=["the road frame turned, moved and in other units", "turned a right angle and mirrored"],
)
def test_how_a_camera_s_road_frame_is_laid_is_no_part_of_the_result(
    shared, tmp_path, turn_deg, scale, mirrored
):
    """A camera kept back holds its road frame as its own survey laid it: any orientation, origin,
    handedness and unit. The same detections through a homography whose road frame is turned,
    moved, mirrored or scaled (its units per metre with it) give the same stopped vehicles,
    frame for frame: no rule reads an axis as the road's."""
    sequences = [
        ("P", "04-14_09_K295_179"),
        ("P", "04-15_16_K295_267"),
        ("P", "04-28_16_K295_435"),
        ("P", "04-16_11_K204_59"),
        ("P", "04-15_09_K221_158"),
        ("N", "04-24_13_K221_2000"),
    ]
    template = REPO / "configs" / "roadtrack.yaml"
    data = _subset(shared, tmp_path / "as-given", sequences)
    given = bench_roadtrack(data, tmp_path / "out-given", template, [], workers=1)
    cameras = json.loads((data / "cameras.json").read_text())
    c, s = math.cos(math.radians(turn_deg)), math.sin(math.radians(turn_deg))
    laid = np.array([[c, -s, 730.0], [s, c, -410.0], [0, 0, 1.0]]) @ np.diag([scale, scale, 1.0])
    if mirrored:
        laid = laid @ np.diag([-1.0, 1.0, 1.0])
    for entry in cameras.values():
        entry["image_to_bev"] = (laid @ np.array(entry["image_to_bev"])).tolist()
        entry["bev_px_per_m"] *= scale
    other = _subset(shared, tmp_path / "laid-otherwise", sequences)
    (other / "cameras.json").write_text(json.dumps(cameras))
    laid_otherwise = bench_roadtrack(other, tmp_path / "out-other", template, [], workers=1)
    assert given["tp"] >= 3, "the sequences hold stopped vehicles found"
    for key in ("tp", "misses", "fp", "latency_frames", "track_recall_at_event_iou"):
        assert laid_otherwise[key] == given[key], key
    for seq in sequences:
        a = stopped_reports(tmp_path / "out-given" / "runs" / seq[1], all_tracks=False)[0]
        b = stopped_reports(tmp_path / "out-other" / "runs" / seq[1], all_tracks=False)[0]
        assert a == b, seq[1]
