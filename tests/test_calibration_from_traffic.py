"""Calibration from traffic alone, on synthetic traffic seen by known cameras (exact answers),
and its refusals."""

import contextlib
import json

import numpy as np
import pytest

from traffic3d.core.calibration.against_truth import compare
from traffic3d.core.calibration.from_traffic import Trajectory, calibrate_from_traffic, lane_spacing
from traffic3d.core.calibration.known_distances import Distance
from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.synth.lane_traffic import lane_traffic

from .conftest import PLUGINS, REPO, write_yaml

TRUTH = look_at_camera(np.array([-12.0, -15.0, 8.0]), 0.55, 0.33, 1000, 1280, 720, roll_rad=np.radians(1.5))
LANE_M = 3.5


def _traffic(rng, along_lanes=(0.0, 3.5, 7.0), across_lanes=(30.0, 33.5), per_lane=12, camera=None):
    return lane_traffic(
        camera or TRUTH, rng, along_lanes, across_lanes, along_per_lane=per_lane, across_per_lane=per_lane
    )


def _random_lines(rng) -> list[Trajectory]:
    """Straight image trajectories in random directions: no vanishing point."""
    out = []
    for k in range(40):
        start = rng.uniform([100, 100], [1180, 620])
        step = rng.normal(0, 1, 2)
        step *= 8 / np.linalg.norm(step)
        out.append(Trajectory(k, np.arange(30), start + np.arange(30)[:, None] * step))
    return out


def _pose(camera):
    forward = camera.R[2]
    a, b, _ = camera.horizon()
    return (
        np.degrees(np.arcsin(-forward[2])),
        np.degrees(np.arctan2(-a, b)),
        camera.centre_m[2],
        camera.K[0, 0],
    )


def test_two_directions_of_motion_and_lanes_give_the_camera():
    camera, report = calibrate_from_traffic(_traffic(np.random.default_rng(0)), 1280, 720)
    tilt, roll, height, focal = _pose(camera)
    want = _pose(TRUTH)
    assert focal == pytest.approx(want[3], rel=0.01), report
    assert tilt == pytest.approx(want[0], abs=0.5) and roll == pytest.approx(want[1], abs=0.5)
    assert height == pytest.approx(want[2], rel=0.03)
    assert report["focal_from"].startswith("a second direction of motion")
    assert report["scale_from"] == "3 lanes taken as 3.5 m wide"


def test_the_frames_lines_across_the_road_refine_the_second_direction():
    """Light traffic at 1 px: the crossing road runs nearly along an image line, so its
    trajectories place its vanishing point poorly along it; the empty road's painted lines on
    both roads place both points, and the focal length with them."""
    from traffic3d.core.synth.render import render_background

    traffic = lane_traffic(
        TRUTH, np.random.default_rng(1), noise_px=1.0, along_per_lane=20, across_per_lane=20
    )
    want = _pose(TRUTH)
    without, _ = calibrate_from_traffic(traffic, 1280, 720)
    assert abs(_pose(without)[3] / want[3] - 1) > 0.02  # this draw's focal length, from motion alone
    camera, report = calibrate_from_traffic(traffic, 1280, 720, render_background(TRUTH))
    tilt, roll, height, focal = _pose(camera)
    assert report["focal_from"] == (
        "a second direction of motion (40 trajectories), refined by the frame's lines across the road"
    )
    assert report["road_vanishing_point_from"] == "motion, refined by the frame's road lines"
    assert focal == pytest.approx(want[3], rel=0.003)
    assert tilt == pytest.approx(want[0], abs=0.1) and roll == pytest.approx(want[1], abs=0.1)
    assert height == pytest.approx(want[2], rel=0.03)  # the lanes' spacing, as before


def test_one_direction_with_a_level_horizon_and_one_distance_measures_along_the_road():
    level = look_at_camera(np.array([-12.0, -15.0, 8.0]), 0.55, 0.33, 1000, 1280, 720)
    trajectories = _traffic(np.random.default_rng(1), across_lanes=(), camera=level)
    a, b = level.project(np.array([[20.0, 3.5, 0], [40.0, 3.5, 0]]))[0]
    known = [Distance("20 m of lane", tuple(a), tuple(b), 20.0)]
    camera, report = calibrate_from_traffic(trajectories, 1280, 720, known_distances=known, level=True)
    assert report["focal_from"].startswith("assumed")
    # along the road every length is right, whatever the assumed focal length
    for y in (0.0, 3.5, 7.0):
        pixels = level.project(np.array([[15.0, y, 0], [45.0, y, 0]]))[0]
        ground, codes = camera.back_project(pixels)
        assert not codes.any()
        assert np.linalg.norm(ground[1] - ground[0]) == pytest.approx(30.0, rel=0.01)


@pytest.mark.parametrize(
    "road_points, focal_from, focal_within",
    [
        # along and across the road: the focal length is fitted to them
        ([((20.0, 3.5), (40.0, 3.5)), ((30.0, 0.0), (30.0, 7.0))], "the 2 known distances", 0.02),
        # both along the road: nothing fixes it, and it stays assumed (and says so)
        ([((20.0, 3.5), (40.0, 3.5)), ((15.0, 0.0), (45.0, 0.0))], "assumed", None),
    ],
)
def test_known_distances_along_and_across_a_level_road_fix_the_focal_length(
    road_points, focal_from, focal_within
):
    level = look_at_camera(np.array([-12.0, -15.0, 8.0]), 0.55, 0.33, 1000, 1280, 720)
    trajectories = _traffic(np.random.default_rng(1), across_lanes=(), camera=level)
    known = []
    for a, b in road_points:
        pa, pb = level.project(np.array([[*a, 0.0], [*b, 0.0]]))[0]
        known.append(Distance(f"{a}-{b}", tuple(pa), tuple(pb), float(np.hypot(b[0] - a[0], b[1] - a[1]))))
    camera, report = calibrate_from_traffic(trajectories, 1280, 720, known_distances=known, level=True)
    assert report["focal_from"].startswith(focal_from)
    if focal_within is not None:
        assert report["focal_px"] == pytest.approx(1000, rel=focal_within)
        assert camera.centre_m[2] == pytest.approx(8.0, rel=focal_within)
        assert all(abs(d["residual_percent"]) < 1 for d in report["distances"])


@pytest.mark.parametrize(
    "road_points, refused",
    [
        # along both sides of a 40 m stretch and across it near and far: focal length and roll fitted
        (
            [
                ((10.0, 0.0), (50.0, 0.0)),
                ((10.0, 7.0), (50.0, 7.0)),
                ((12.0, 0.0), (12.0, 7.0)),
                ((45.0, 0.0), (45.0, 7.0)),
            ],
            None,
        ),
        # three close together: right when exact, but 2 % errors would move the focal length by 41 %
        (
            [((20.0, 3.5), (40.0, 3.5)), ((15.0, 0.0), (35.0, 0.0)), ((30.0, 0.0), (30.0, 7.0))],
            "do not fix the focal length",
        ),
        # two only: not enough for the horizon's angle as well
        ([((20.0, 3.5), (40.0, 3.5)), ((30.0, 0.0), (30.0, 7.0))], "the focal length is unknown"),
        # three, all along the road: they fix neither
        (
            [((20.0, 3.5), (40.0, 3.5)), ((15.0, 0.0), (35.0, 0.0)), ((10.0, 7.0), (45.0, 7.0))],
            "the focal length is unknown",
        ),
    ],
)
def test_known_distances_both_ways_fix_the_focal_length_and_the_roll_of_a_tilted_horizon(
    road_points, refused
):
    rolled = look_at_camera(
        np.array([-12.0, -15.0, 8.0]), 0.55, 0.33, 1000, 1280, 720, roll_rad=np.radians(3)
    )
    trajectories = _traffic(np.random.default_rng(1), across_lanes=(), camera=rolled)
    known = []
    for a, b in road_points:
        pa, pb = rolled.project(np.array([[*a, 0.0], [*b, 0.0]]))[0]
        known.append(Distance(f"{a}-{b}", tuple(pa), tuple(pb), float(np.hypot(b[0] - a[0], b[1] - a[1]))))
    if refused is not None:
        with pytest.raises(CalibrationError, match=refused):
            calibrate_from_traffic(trajectories, 1280, 720, known_distances=known)
        return
    camera, report = calibrate_from_traffic(trajectories, 1280, 720, known_distances=known)
    assert report["horizon"] == "fitted to the known distances"
    assert report["focal_px"] == pytest.approx(1000, rel=0.01)
    assert 0 < report["focal_rel_spread"] < 0.25  # the roll and the focal length trade off
    assert camera.centre_m[2] == pytest.approx(8.0, rel=0.01)
    assert compare(rolled, camera)["roll_error_deg"] < 0.1


@pytest.mark.parametrize(
    "traffic, kwargs, message",
    [
        (
            lambda rng: _traffic(rng, per_lane=2),
            {},
            r"only \d+ of \d+ trajectories are straight and long enough",
        ),
        (lambda rng: _traffic(rng, across_lanes=()), {}, "the focal length is unknown: .*no frame was given"),
        (_random_lines, {}, "meet"),
        (
            lambda rng: _traffic(rng, across_lanes=()),
            {"level": True},
            "the focal length is assumed, so lane widths cannot give the scale",
        ),
    ],
)
def test_too_little_evidence_is_refused_with_the_reason(traffic, kwargs, message):
    with pytest.raises(CalibrationError, match=message):
        calibrate_from_traffic(traffic(np.random.default_rng(2)), 1280, 720, **kwargs)


def test_traffic_in_one_lane_gives_no_lane_width():
    unit = look_at_camera(np.array([-12.0, -15.0, 1.0]), 0.55, 0.33, 1000, 1280, 720)
    starts = np.array([[10.0, 0.1 * k, 0] for k in range(20)])
    ends = starts + np.array([30.0, 0, 0])
    pixels = unit.project(np.vstack([starts, ends]))[0]
    segments = np.hstack([pixels[:20], pixels[20:]])
    with pytest.raises(CalibrationError, match="fewer than two lanes"):
        lane_spacing(unit, segments)


def _synthetic_run(tmp_path, projector: dict):
    """A run over synthetic detections (vehicles in three lanes and two crossing ones, boxes
    standing on their road points, one vehicle after another)."""
    from traffic3d.core.runtime.config import load_config
    from traffic3d.core.runtime.runner import run

    rows, frame = [], 0
    for trajectory in _traffic(np.random.default_rng(4), per_lane=25):
        for k, (u, v) in zip(trajectory.frames, trajectory.points_px, strict=True):
            rows.append(f"{frame + k + 1},-1,{u - 50:.2f},{v - 60:.2f},100,60,0.9")
        frame += 45
    (tmp_path / "det.txt").write_text("\n".join(rows))
    source = {"kind": "timeline", "name": "traffic", "frames": frame + 60, "fps": 10.0}
    config = {
        "source": {**source, "width_px": 1280, "height_px": 720},
        "detector": {"plugin": "replay", "replay": {"path": str(tmp_path / "det.txt"), "format": "mot"}},
        "tracker": {"plugin": "iou", "iou": {"iou_min": 0.1, "n_init": 2, "max_age": 3}},
        "projector": projector,
        "output": {"dir": str(tmp_path / "run")},
    }
    write_yaml(tmp_path / "run.yaml", config)
    run(load_config(tmp_path / "run.yaml"), tmp_path / "run", quiet=True)
    return tmp_path / "run"


def test_calibrate_auto_reads_a_runs_tracks_and_writes_the_camera(tmp_path):
    from traffic3d.core.formats.camera_yaml import read_camera_yaml

    from .test_cli import cli

    run_dir = _synthetic_run(tmp_path, {"plugin": str(PLUGINS / "pixel_scale_projector.py")})
    code, out, err = cli("calibrate", "--auto", run_dir, "--minutes", 60, "-o", tmp_path / "cam.yaml")
    assert code == 0, err
    report = json.loads(out)
    assert report["focal_from"].startswith("a second direction of motion")
    camera, _ = read_camera_yaml(tmp_path / "cam.yaml")
    assert camera.K[0, 0] == pytest.approx(TRUTH.K[0, 0], rel=0.02)
    assert camera.centre_m[2] == pytest.approx(TRUTH.centre_m[2], rel=0.05)
    code, _, err = cli("calibrate", "--auto", run_dir, "--minutes", 0.2, "-o", tmp_path / "c2.yaml")
    assert code == 2 and err.count("\n") == 1 and "trajectories are straight and long enough" in err


def test_a_projector_with_camera_auto_calibrates_then_projects(tmp_path):
    """`camera: auto`: nothing is projected while the traffic is gathered; the first try (at
    1 minute) is too early and says so, a later one fixes the camera and writes it."""
    from traffic3d.core.formats.camera_yaml import read_camera_yaml
    from traffic3d.core.runtime.eventlog import read_records
    from traffic3d.schemas import GroundState

    ground = {
        "camera": "auto",
        "auto_minutes": 1.0,
        "auto_write": str(tmp_path / "auto.yaml"),
        "velocity": "positions",
    }
    with pytest.warns(UserWarning) as caught:
        run_dir = _synthetic_run(tmp_path, {"plugin": "ground", "ground": ground})
    messages = [str(w.message) for w in caught]
    assert any("not yet calibrated after 60 s" in m for m in messages)
    fixed = [m for m in messages if "calibrated from" in m]
    assert len(fixed) == 1
    states = read_records(run_dir / "ground.arrow", GroundState)
    first = min(s.frame for s in states)
    assert first > 600  # ten frames a second: nothing before the first minute
    camera, data = read_camera_yaml(tmp_path / "auto.yaml")
    assert data.obtained.method == "traffic"
    assert camera.K[0, 0] == pytest.approx(TRUTH.K[0, 0], rel=0.1)  # from the first crossing vehicles only
    assert sum(s.valid for s in states) > 0.9 * len(states)


def test_a_stream_that_ends_before_its_camera_is_fixed_is_calibrated_at_its_end(tmp_path):
    """A stream of 9 minutes with `auto_minutes` 60: nothing could be projected, and a warning
    says so; the camera made from all the stream gave is written for a rerun of the projector."""
    from traffic3d.core.formats.camera_yaml import read_camera_yaml
    from traffic3d.core.runtime.eventlog import read_records
    from traffic3d.schemas import GroundState

    ground = {"camera": "auto", "auto_minutes": 60.0, "auto_write": str(tmp_path / "auto.yaml")}
    with pytest.warns(UserWarning) as caught:
        run_dir = _synthetic_run(tmp_path, {"plugin": "ground", "ground": ground})
    (ended,) = [str(w.message) for w in caught if "the stream ended" in str(w.message)]
    assert "calibrated at its end" in ended and "rerun the projector" in ended
    assert not [s for s in read_records(run_dir / "ground.arrow", GroundState) if s.valid]
    camera, _ = read_camera_yaml(tmp_path / "auto.yaml")
    assert camera.K[0, 0] == pytest.approx(TRUTH.K[0, 0], rel=0.02)
    assert (run_dir / "camera.yaml").exists()


def test_a_stream_too_poor_to_calibrate_says_why_at_its_end(tmp_path):
    from traffic3d.core.calibration.traffic_calibrator import TrafficCalibrator
    from traffic3d.schemas import Track, TrackState

    calibrator = TrafficCalibrator(1280, 720, minutes=5.0)
    for f in range(30):  # one car for 3 s
        box = (100.0 + 10 * f, 400.0, 200.0 + 10 * f, 460.0)
        track = Track(frame=f, track_id=1, box_px=box, state=TrackState.CONFIRMED, class_name="car")
        calibrator.add(f, f / 10, [track])
    with pytest.warns(UserWarning, match=r"ended after 3 s with no camera fixed, so no ground state: only"):
        assert calibrator.finish(29, 2.9) is None


def test_the_calibration_bench_finds_the_synthetic_world_camera_exactly_without_noise():
    from traffic3d.core.bench.calibration import two_roads
    from traffic3d.core.synth.world import world_camera

    result = two_roads(world_camera(), seeds=3)
    light, busy = result["light_traffic"], result["busy_traffic"]
    for traffic in (light, busy):
        exact = traffic["0px"]
        assert exact["refused"] == 0 and exact["focal_rel_error"] < 1e-3
        assert (
            exact["tilt_error_deg"] < 0.05
            and exact["roll_error_deg"] < 0.05
            and exact["height_rel_error"] < 0.03
        )
        assert traffic["2px"]["focal_rel_error"] > exact["focal_rel_error"]  # noise costs, and is measured
    # five times the trajectories: the focal length's spread and its error shrink (by about
    # the square root of five, were the estimate efficient)
    for noise in ("0.5px", "1px", "2px"):
        assert busy[noise]["focal_rel_spread"] < 0.7 * light[noise]["focal_rel_spread"]
        assert busy[noise]["focal_rel_error"] < 0.7 * light[noise]["focal_rel_error"]
    assert busy["0.5px"]["focal_rel_error"] < 0.01  # the target, in busy traffic


def test_calibrate_auto_tracks_a_video_first_and_says_why_it_is_not_enough(shared, tmp_path):
    from .test_cli import cli

    video = shared / "data" / "videos" / "cdnet2014_highway.avi"
    code, _, err = cli("calibrate", "--auto", video, "--minutes", 0.2, "-o", tmp_path / "cam.yaml")
    assert code == 2 and err.count("\n") == 1 and "trajectories are straight and long enough" in err
    assert not (tmp_path / "cam.yaml").exists()


@pytest.mark.parametrize("lens", [[], ["--no-lens"]])
def test_a_straight_road_through_a_long_lens_is_calibrated_from_its_video_and_two_distances(
    shared, tmp_path, lens
):
    """The motorway clip has one direction of motion and too few vertical edges for its focal
    length (f = 2,589 px on a 320 px image); a level horizon and the hand calibration's two
    distances, one along the road and one across, give its camera without a labelled line. Its
    long lens bends nothing: the lens fit takes no distortion (and `--no-lens` asks for none)."""
    from traffic3d.core.formats.camera_yaml import read_camera_yaml

    from .test_cli import cli

    video = shared / "data" / "videos" / "motorway_cctv_320x240.avi"
    along, across = "138.59,220,169.77,182=18", "155,200,242.73,200=3.65"
    out = tmp_path / "cam.yaml"
    code, printed, err = cli(
        "calibrate", "--auto", video, "--level", "--known", along, "--known", across, *lens, "-o", out
    )
    assert code == 0, err
    fitted = json.loads(printed)["lens"]["fitted"]
    assert fitted == "no: not asked" if lens else fitted.startswith("no: "), fitted
    found, _ = read_camera_yaml(out)
    assert not found.has_distortion
    hand, _ = read_camera_yaml(REPO / "configs" / "cameras" / "motorway-cctv.yaml")
    assert found.K[0, 0] == pytest.approx(hand.K[0, 0], rel=0.02)
    assert found.centre_m[2] == pytest.approx(hand.centre_m[2], rel=0.02)


def test_a_video_source_reads_only_the_seconds_asked_for(shared):
    from traffic3d.core.sources.video import VideoFileSource, VideoSourceConfig

    config = VideoSourceConfig(
        kind="video", path=shared / "data" / "videos" / "cdnet2014_highway.avi", seconds=2.0
    )
    source = VideoFileSource(config)
    try:
        frames = [meta.frame for meta, _ in source.frames()]
    finally:
        source.close()
    assert frames == list(range(len(frames))) and len(frames) == round(2.0 * source.info.fps)
    assert source.frames_total == len(frames) and not source.gaps


@pytest.mark.parametrize(
    ("x_m", "y_m", "heading_deg"), [(20.0, 0.0, 0.0), (35.0, 7.0, 0.0), (25.0, -4.0, 90.0)]
)
def test_a_fleet_proportioned_box_is_recovered_from_its_image_bounds(x_m, y_m, heading_deg):
    from traffic3d.core.calibration.vehicle_size import HEIGHT_WIDTHS, LENGTH_WIDTHS, proportioned_width
    from traffic3d.core.geometry.box3d import Box3D

    width = 1.8
    heading = np.radians(heading_deg)
    box = Box3D(np.array([x_m, y_m]), heading, LENGTH_WIDTHS * width, width, HEIGHT_WIDTHS * width)
    pixels, ok = TRUTH.project(box.corners())
    assert ok.all()
    bounds = np.concatenate([pixels.min(axis=0), pixels.max(axis=0)])
    assert proportioned_width(TRUTH, bounds, heading) == pytest.approx(width, rel=1e-4)


def test_the_vehicles_widths_give_the_scale_beside_the_lanes():
    from traffic3d.core.calibration.known_distances import at_height
    from traffic3d.core.calibration.vehicle_size import scale_from_vehicles

    # real-sized cars (lane_traffic's fleet), seen with half a pixel of noise on every box side
    trajectories = lane_traffic(TRUTH, np.random.default_rng(5), boxes=True, noise_px=0.5)
    _, report = calibrate_from_traffic(trajectories, 1280, 720)
    assert report["scale_from"] == "3 lanes taken as 3.5 m wide"  # a design standard comes first
    assert report["vehicles"]["vehicles"] >= 30
    assert report["vehicles"]["camera_height_m"] == pytest.approx(TRUTH.centre_m[2], rel=0.04)
    # on their own, against the true camera lowered to unit height
    boxes = [t.boxes_px for t in trajectories if t.boxes_px is not None]
    height, _ = scale_from_vehicles(at_height(TRUTH, 1.0), boxes, 0.0, 1280, 720)
    assert height == pytest.approx(TRUTH.centre_m[2], rel=0.03)
    wider, _ = scale_from_vehicles(at_height(TRUTH, 1.0), boxes, 0.0, 1280, 720, fleet_width_m=1.9)
    assert wider / height == pytest.approx(1.9 / 1.8, rel=1e-9)
    without_boxes = [Trajectory(t.track_id, t.frames, t.points_px) for t in trajectories]
    _, report = calibrate_from_traffic(without_boxes, 1280, 720)
    assert report["vehicles"] == {"refused": "the tracks carry no boxes"}
    with pytest.raises(CalibrationError, match="only 0 vehicles' boxes give a width"):
        scale_from_vehicles(at_height(TRUTH, 1.0), [], 0.0, 1280, 720)


@pytest.mark.parametrize(
    ("lane_width_m", "fleet_width_m", "refused"),
    [
        (3.5, 1.8, False),  # the truth
        (3.75, 1.9, False),  # another design standard and fleet: within what they explain
        (3.5, 1.1, True),  # vehicles taken 40 % narrower than they are
        (7.0, 1.8, True),  # two lanes taken as one: the heights are twice apart
    ],
)
def test_lanes_and_vehicles_that_disagree_on_the_scale_are_refused(lane_width_m, fleet_width_m, refused):
    trajectories = lane_traffic(TRUTH, np.random.default_rng(5), boxes=True, noise_px=0.5)
    kwargs = {"lane_width_m": lane_width_m, "fleet_width_m": fleet_width_m}
    if refused:
        with pytest.raises(CalibrationError, match=r"the scale is inconsistent: lanes .* m above the road"):
            calibrate_from_traffic(trajectories, 1280, 720, **kwargs)
    else:
        camera, _ = calibrate_from_traffic(trajectories, 1280, 720, **kwargs)
        assert camera.centre_m[2] == pytest.approx(TRUTH.centre_m[2] * lane_width_m / 3.5, rel=0.05)


def test_camera_auto_follows_a_ptz_camera_to_a_new_view(tmp_path):
    """Nine minutes of traffic seen by TRUTH (view 0), then as many by the same camera zoomed 30 %
    (view 1, as the view guard marks it once the new view has held): each view is calibrated
    from its own traffic, the second with the longer focal length, and written beside the first."""
    import dataclasses

    from traffic3d.core.formats.camera_yaml import read_camera_yaml
    from traffic3d.core.hooks import StreamInfo
    from traffic3d.plugins.ground import GroundConfig, GroundProjector
    from traffic3d.schemas import FrameMeta, Track, TrackState

    K = TRUTH.K.copy()
    K[0, 0] *= 1.3
    K[1, 1] *= 1.3  # zoomed about the principal point
    zoomed = dataclasses.replace(TRUTH, K=K)
    projector = GroundProjector(
        GroundConfig(camera="auto", auto_minutes=1.0, auto_write=tmp_path / "auto.yaml")
    )
    projector.traffic3d_stream_start(stream=StreamInfo("ptz", 10.0, 1280, 720))
    frame, track_id, valid = 0, 0, {0: 0, 1: 0}
    with pytest.warns(UserWarning) as caught:
        for epoch, camera, seed in ((0, TRUTH, 4), (1, zoomed, 5)):
            for trajectory in _traffic(np.random.default_rng(seed), per_lane=25, camera=camera):
                track_id += 1
                for k, (u, v) in zip(trajectory.frames, trajectory.points_px, strict=True):
                    meta = FrameMeta(
                        frame=frame + k,
                        source="ptz",
                        timestamp_s=(frame + k) / 10.0,
                        width_px=1280,
                        height_px=720,
                        camera_moved=False,
                        view_epoch=epoch,
                    )
                    box = (u - 50.0, v - 60.0, u + 50.0, v)
                    track = Track(
                        frame=meta.frame,
                        track_id=track_id,
                        box_px=box,
                        state=TrackState.CONFIRMED,
                        class_name="car",
                    )
                    valid[epoch] += sum(
                        s.valid for s in projector.traffic3d_project(frame=meta, tracks=[track])
                    )
                frame += 45
    messages = [str(w.message) for w in caught]
    assert any("holds view 1" in m and "calibrating it afresh" in m for m in messages)
    first, _ = read_camera_yaml(tmp_path / "auto.yaml")
    second, _ = read_camera_yaml(tmp_path / "auto.view1.yaml")
    assert first.K[0, 0] == pytest.approx(TRUTH.K[0, 0], rel=0.05)
    assert second.K[0, 0] == pytest.approx(1.3 * TRUTH.K[0, 0], rel=0.05)
    assert valid[0] > 0 and valid[1] > 0, "each view projected once calibrated"


@pytest.mark.parametrize("noise_px", [0.5, 2.0])
def test_the_focal_lengths_stated_spread_covers_its_error(noise_px):
    """The bootstrap spread of the focal length (`focal_spread.py`) on the synthetic world's
    junction: each seed's error within three of it, and it grows with the noise."""
    from traffic3d.core.synth.world import world_camera

    truth = world_camera()
    w, h = truth.image_size("test")
    spreads = []
    for seed in range(3):
        traffic = lane_traffic(
            truth, np.random.default_rng(seed), noise_px=noise_px, along_per_lane=20, across_per_lane=20
        )
        camera, report = calibrate_from_traffic(traffic, w, h)
        error = abs(camera.K[0, 0] / truth.K[0, 0] - 1)
        assert report["focal_from"].startswith("a second direction")
        assert error <= 3 * report["focal_rel_spread"]
        spreads.append(report["focal_rel_spread"])
    assert (min(spreads) > 0.005 and max(spreads) < 0.03) if noise_px == 0.5 else min(spreads) > 0.03


def test_camera_auto_takes_the_picture_of_its_frame_for_the_lines_when_the_stream_has_one():
    """The calibrator of `camera: auto` asks the stream for the picture of the frame it tries
    at (the ground projector reads it from the run: a video's frame, an image, a kept still):
    the boxes' bottom centres slide over the vehicles, and the painted lines put the vanishing
    points back where the road is."""
    from traffic3d.core.calibration.traffic_calibrator import TrafficCalibrator
    from traffic3d.core.synth.render import render_background
    from traffic3d.core.synth.world import world_camera
    from traffic3d.schemas import Track, TrackState

    truth = world_camera()
    traffic = lane_traffic(
        truth, np.random.default_rng(3), noise_px=0.5, along_per_lane=20, across_per_lane=20, boxes=True
    )
    asked = []

    def picture(frame):
        asked.append(frame)
        return render_background(truth)

    found = {}
    for name, given in (("without", None), ("with", picture)):
        calibrator = TrafficCalibrator(1280, 720, minutes=0.05, picture=given)
        for f in range(40):
            tracks = [
                Track(
                    frame=f,
                    track_id=t.track_id,
                    box_px=tuple(t.boxes_px[k]),
                    state=TrackState.CONFIRMED,
                    class_name="car",
                )
                for t in traffic
                for k in np.flatnonzero(t.frames == f)
            ]
            with pytest.warns(UserWarning, match="calibrated from") if f == 30 else contextlib.nullcontext():
                calibrator.add(f, f / 10, tracks)
        assert calibrator.camera is not None, name
        found[name] = (abs(calibrator.camera.K[0, 0] / truth.K[0, 0] - 1), calibrator.report)
    assert asked == [30]  # the frame of the try: 3 s in
    assert found["with"][1]["focal_from"].endswith("refined by the frame's lines across the road")
    assert found["with"][0] < 0.003 < found["without"][0]
