"""The MEVA and geometry benchmarks on a two-clip slice of the shared MEVA set (the same-time
G300 and G639 clips), the overhead benchmark on a few frames, and the real straight-road clips."""

import argparse
import csv
import json

import pytest
import yaml

from traffic3d.core.bench import add_template
from traffic3d.core.bench.clips import bench_clips
from traffic3d.core.bench.geometry import cross_camera, meva_cameras, people
from traffic3d.core.bench.meva import bench_meva
from traffic3d.core.bench.overhead import bench_overhead
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.runtime.runner import rerun
from traffic3d.schemas import Event

from .conftest import REPO

PAIR = ["2018-03-15.15-35-03.15-40-03.school.G300", "2018-03-15.15-35-00.15-40-01.school.G639"]


# the two G505 clips that hold nearly all its people (8,765 and 7,217 boxes)
WITH_PEOPLE = ["2018-03-07.11-00-01.11-05-01.bus.G505", "2018-03-09.10-40-01.10-45-01.bus.G505"]


def _slice(root, shared, clips):
    """A MEVA folder of the named clips of the shared set."""
    source = shared / "data" / "meva"
    with (source / "clips.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["clip"] in clips]
    with (root / "clips.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for name in clips:
        (root / name).symlink_to(source / name)
    return root


@pytest.fixture(scope="module")
def meva_slice(tmp_path_factory, shared):
    return _slice(tmp_path_factory.mktemp("meva"), shared, PAIR)


@pytest.fixture(scope="module")
def meva_run(meva_slice, tmp_path_factory):
    out = tmp_path_factory.mktemp("meva-out")
    return bench_meva(meva_slice, out, REPO / "configs" / "meva.yaml", [], workers=1), out


def test_the_meva_bench_writes_scores_in_the_promised_shape(meva_run):
    _, out = meva_run
    data = json.loads((out / "scores.json").read_text())
    assert data["protocol"] == "ActEV19_AD_V2" and data["minutes"] == pytest.approx(10.0, abs=0.1)
    keys = {"n_ref", "n_sys", "p_miss", "rfa", "tfa", "p_miss@0.1rfa", "p_miss@1rfa", "nAUDC@0.2tfa"}
    assert data["activities"] and all(set(a) == keys for a in data["activities"].values())
    assert set(data["mean"]) == keys - {"n_ref", "n_sys"}
    assert "| mean |" in (out / "table.md").read_text()
    assert (out / "scoring" / "DET_RFA.png").exists() and (out / "sys.json").exists()
    assert data["event_stage"]["vehicle_frames"] > 1000


def test_a_clip_run_can_be_rerun_from_events_with_new_parameters(meva_run, tmp_path):
    _, out = meva_run
    run_dir = out / "runs" / PAIR[0]
    rerun(run_dir, "events", tmp_path / "same", [])
    assert read_records(tmp_path / "same" / "events.arrow", Event) == read_records(
        run_dir / "events.arrow", Event
    )
    rerun(run_dir, "events", tmp_path / "strict", ["events.kinematic.turn_angle_min_deg=100"])
    strict = read_records(tmp_path / "strict" / "events.arrow", Event)
    turns = [e for e in strict if e.event_type in ("vehicle_turns_left", "vehicle_turns_right")]
    # only turns cut short by a track's end remain, as lower bounds ranked below any seen whole
    assert all(e.attributes["inferred_from_track_end"] == 1.0 and e.score <= 0.5 for e in turns)
    rerun(
        run_dir,
        "events",
        tmp_path / "literal",
        ["events.kinematic.turn_angle_min_deg=100", "events.kinematic.cut_turns=false"],
    )
    literal = read_records(tmp_path / "literal" / "events.arrow", Event)
    assert not [e for e in literal if e.event_type in ("vehicle_turns_left", "vehicle_turns_right")]


def test_meva_speeds_are_plausible(meva_slice):
    cameras, _ = meva_cameras(meva_slice, REPO / "configs" / "meva.yaml")
    for stats in cameras.values():
        assert stats["speed_p99_mps"] < 15
        assert stats["parked_median_mps"] is None or stats["parked_median_mps"] < 0.5


def test_the_two_cameras_put_the_same_vehicles_in_the_same_place_only_with_the_rotation(meva_slice):
    rotated = cross_camera(meva_slice, REPO / "configs" / "meva.yaml")
    plain = cross_camera(meva_slice, REPO / "configs" / "meva.yaml", rotate=False)
    assert rotated["matched_tracks"] >= 1 and rotated["median_distance_m"] < 8
    assert plain["median_distance_m"] is None or plain["median_distance_m"] > 2 * rotated["median_distance_m"]


def test_people_say_where_a_site_wide_frame_has_the_road(tmp_path, shared):
    """Through G505's KRTD with the road at z = 0, its people stand over 3 m tall; the plane
    that makes them 1.70 m, given as the camera's `road_height_m`, makes them 1.70 m and brings
    its speeds down by the ratio of the camera's heights above the two planes."""
    (tmp_path / "meva").mkdir()
    data = _slice(tmp_path / "meva", shared, WITH_PEOPLE)
    config = REPO / "configs" / "meva.yaml"
    found = people(data, config)["cameras"]["G505"]
    assert found["boxes"] > 1000 and found["stature_median_m"] > 2.8
    road = found["road_height_m_for_people"]
    assert 2.0 < road < 3.5 and 2.5 < found["camera_height_above_it_m"] < 4.0
    moved = tmp_path / "meva.yaml"
    template = yaml.safe_load(config.read_text())
    template["cameras"]["G505"] = {"road_height_m": road}
    moved.write_text(yaml.safe_dump(template))
    again = people(data, moved)["cameras"]["G505"]
    assert again["stature_median_m"] == pytest.approx(1.70, abs=0.01)
    assert again["road_height_m_for_people"] == pytest.approx(0.0, abs=0.02)
    before, after = meva_cameras(data, config)[0]["G505"], meva_cameras(data, moved)[0]["G505"]
    ratio = found["camera_height_above_it_m"] / found["camera_height_m"]
    assert after["speed_p99_mps"] == pytest.approx(ratio * before["speed_p99_mps"], rel=0.1)


def test_the_overhead_bench_reports_its_figures(tmp_path):
    result = bench_overhead(tmp_path, frames=200, records=5)
    assert {r["frames"] for r in result["runs"]} == {200}
    assert json.loads((tmp_path / "overhead.json").read_text())["runs"][0]["fps"] > 0


def test_the_straight_road_clips_give_no_turn_or_collision_and_speeds_their_markings_agree_with(
    tmp_path, shared
):
    result = bench_clips(REPO / "configs", shared, tmp_path)
    assert json.loads((tmp_path / "clips.json").read_text()) == result
    assert set(result["clips"]) == {"motorway-cctv", "cdnet-highway", "street-overhead", "intel-parking"}
    for name, clip in result["clips"].items():
        assert clip["frames"] >= 377 and clip["turn_and_collision_false_alarms_per_min"] == 0, name
        # nor any other event: no vehicle stops on the two highways (whose configs watch for
        # stopped vehicles too) or anywhere else in these clips
        assert clip["events"] == {}, name
        if clip["marking_speed_kmh"] is None:  # calibrated from four points: no second measure
            low, high = {"street-overhead": (10, 60), "intel-parking": (3, 30)}[name]  # street, car park
            assert low < clip["speed_kmh"]["median"] < high, name
            continue
        # the calibrated speeds and the calibration-free marking-crossing speeds tell the same story
        calibrated, marking = clip["speed_kmh"]["median"], clip["marking_speed_kmh"]["median_at_tagged_fps"]
        assert clip["marking_speed_kmh"]["vehicles"] >= 10, name
        assert 0.7 < calibrated / marking < 1.3, name


def test_the_city_street_through_yolox_gives_no_event_at_all(tmp_path, shared):
    """The real detector in place of the config's background subtraction (`--detector yolox`)."""
    result = bench_clips(REPO / "configs", shared, tmp_path, detector="yolox", names={"street-overhead"})
    assert result["detector"] == "yolox" and set(result["clips"]) == {"street-overhead"}
    clip = result["clips"]["street-overhead"]
    assert clip["frames"] == 480 and clip["events"] == {}
    manifest = json.loads((tmp_path / "runs" / "street-overhead" / "manifest.json").read_text())
    assert "yolox" in json.dumps(manifest)


def test_bench_meva_with_no_reference_in_range_is_a_one_line_error(meva_slice, tmp_path):
    import re
    import shutil

    from traffic3d.core.errors import FormatError

    data = tmp_path / "meva"
    data.mkdir()
    shutil.copy(meva_slice / "clips.csv", data / "clips.csv")
    for name in PAIR:
        shutil.copytree((meva_slice / name).resolve(), data / name)
        (data / name).chmod(0o755)
        activities = data / name / "activities.yml"
        activities.chmod(0o644)
        shifted = re.sub(
            r"tsr0['\"]?: \[(\d+), (\d+)\]",
            lambda m: f"tsr0': [{int(m[1]) + 90000}, {int(m[2]) + 90000}]",
            activities.read_text(),
        )
        activities.write_text(shifted)
    with pytest.raises(FormatError, match=r"no reference activity of .* lies within its clip's frames"):
        bench_meva(data, tmp_path / "out", REPO / "configs" / "meva.yaml", [], workers=1)


def test_the_degraded_meva_bench_tracks_detector_like_boxes_with_deepsort(meva_slice, meva_run, tmp_path):
    result = bench_meva(
        meva_slice, tmp_path, REPO / "configs" / "meva.yaml", [], workers=1, perception="degraded"
    )
    assert result["perception"] == "degraded" and result["activities"]
    config = json.loads((tmp_path / "runs" / PAIR[0] / "manifest.json").read_text())["config"]
    assert config["detector"]["plugin"] == "kpf_detections" and config["tracker"]["plugin"] == "deepsort"
    # the tracker found the vehicles: about as many vehicle-frames as the annotations hold
    clean, _ = meva_run
    assert 0.5 * clean["vehicle_frames"] < result["vehicle_frames"] <= 1.1 * clean["vehicle_frames"]


@pytest.mark.parametrize(
    "given, applied",
    [
        ("tracker.iou.max_age=20", "tracker.iou.max_age=20"),
        ("run.tracker.iou.max_age=20", "tracker.iou.max_age=20"),  # as the template spells it
        ("output.run_dir=x", "output.run_dir=x"),
    ],
)
def test_a_template_setting_may_name_the_run_it_sits_in(given, applied):
    parser = argparse.ArgumentParser()
    add_template(parser, "roadtrack.yaml")
    assert parser.parse_args(["--set", given]).overrides == [applied]


def test_the_soak_bench_reports_memory_over_the_run_and_over_its_rerun(tmp_path):
    from traffic3d.core.bench.soak import bench_soak

    report = bench_soak(tmp_path, hours=0.02, fps=10.0, sample_s=0.05)  # 720 frames
    assert report["frames"] == 720 and report["samples"] >= 4
    assert 50 < report["rss_mb_first"] <= report["rss_mb_peak"] < 2000
    assert 50 < report["rerun_rss_mb_peak"] < 2000 and report["rerun_from_tracker_wall_s"] > 0
    assert report["page_looks"] == report["samples"] and report["page_look_ms_max"] > 0
    run_events = read_records(tmp_path / "run" / "events.arrow", Event)
    assert read_records(tmp_path / "rerun" / "events.arrow", Event) == run_events
