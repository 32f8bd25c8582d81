"""The `ground` projector on a known camera: positions, velocities, headings, footprints, validity."""

import itertools
import math

import numpy as np
import pytest

from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.geometry.box3d import Box3D
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.hooks import StreamInfo
from traffic3d.plugins.ground import GroundConfig, GroundProjector
from traffic3d.schemas import FrameMeta, Track, TrackState

FPS = 30.0
CAMERA = look_at_camera(
    np.array([0.0, 0.0, 9.0]), 0.0, 0.35, 1000, 1280, 720, distortion=np.array([-0.2, 0.04, 0, 0, 0])
)


@pytest.fixture
def camera_file(tmp_path):
    path = tmp_path / "camera.yaml"
    write_camera_yaml(path, CAMERA, "synthetic")
    return path


def _projector(camera_file, **settings):
    """The projector on the test camera. The driving tests' boxes are exact projections, whole
    even where they reach past the image, so the image-border cut is off unless asked for."""
    settings.setdefault("border_margin_px", 0.0)
    projector = GroundProjector(GroundConfig(camera=camera_file, **settings))
    projector.traffic3d_stream_start(StreamInfo("test", FPS, 1280, 720))
    return projector


def _drive(heading, speed, frames, start=(18.0, -4.0)):
    """Boxes of a car driving straight: (frame meta, box, exact box) per frame."""
    direction = np.array([math.cos(heading), math.sin(heading)])
    for f in range(frames):
        centre = np.array(start) + direction * speed * f / FPS
        box = Box3D(centre, heading, 4.5, 1.8, 1.5)
        pixels, _ = CAMERA.project(box.corners())
        yield FrameMeta(frame=f, source="t", timestamp_s=f / FPS, width_px=1280, height_px=720), pixels, box


def _track(frame, pixels, previous, with_contour=True):
    x1, y1 = pixels.min(axis=0)
    x2, y2 = pixels.max(axis=0)
    bottom = np.array([(x1 + x2) / 2, y2])
    velocity = None if previous is None else tuple((bottom - previous) * FPS)
    contour = [tuple(map(float, p)) for p in pixels] if with_contour else None
    track = Track(
        frame=frame.frame,
        track_id=7,
        box_px=(x1, y1, x2, y2),
        state=TrackState.CONFIRMED,
        class_name="car",
        velocity_pxps=velocity,
        contour_px=contour,
    )
    return track, bottom


@pytest.mark.parametrize("heading", [0.0, 0.6, math.pi / 2, 2.5, -2.0], ids=lambda h: f"heading {h:.1f} rad")
def test_a_car_driving_straight_gets_its_speed_heading_and_footprint(camera_file, heading):
    projector = _projector(camera_file)
    previous = None
    for frame, pixels, box in _drive(heading, 10.0, 30):  # noqa: B007 - the last box is checked
        track, previous = _track(frame, pixels, previous)
        (state,) = projector.traffic3d_project(frame, [track])
    assert state.valid
    assert state.heading_rad == pytest.approx(heading, abs=math.radians(2))
    assert state.speed_mps == pytest.approx(10.0, rel=0.05)
    assert state.footprint_m is not None
    assert np.abs(np.array(state.footprint_m) - box.footprint()).max() < 0.15
    assert math.hypot(state.x_m - box.centre_m[0], state.y_m - box.centre_m[1]) < 0.1


def test_velocity_from_positions_when_the_track_has_none(camera_file):
    projector = _projector(camera_file, velocity="positions")
    for frame, pixels, _ in _drive(0.3, 8.0, 30):
        track, _ = _track(frame, pixels, None, with_contour=False)
        (state,) = projector.traffic3d_project(frame, [track])
    assert state.speed_mps == pytest.approx(8.0, rel=0.05)
    assert state.heading_rad == pytest.approx(0.3, abs=math.radians(3))


def test_a_stopped_car_keeps_its_last_heading(camera_file):
    projector = _projector(camera_file)
    previous = None
    states = []
    frames = list(_drive(1.0, 6.0, 20))
    for frame, pixels, _ in frames:
        track, previous = _track(frame, pixels, previous)
        states += projector.traffic3d_project(frame, [track])
    last_frame, pixels, _ = frames[-1]
    for k in range(1, 30):  # longer than the velocity window
        frame = FrameMeta(
            frame=last_frame.frame + k,
            source="t",
            timestamp_s=(last_frame.frame + k) / FPS,
            width_px=1280,
            height_px=720,
        )
        track, _ = _track(frame, pixels, previous)  # same pixels: zero image velocity
        states += projector.traffic3d_project(frame, [track])
    assert states[-1].speed_mps == pytest.approx(0.0, abs=1e-9)
    assert states[-1].heading_rad == pytest.approx(1.0, abs=math.radians(2))


def test_points_above_the_horizon_or_too_far_are_invalid_with_a_reason(tmp_path):
    camera = look_at_camera(np.array([0.0, 0.0, 9.0]), 0.0, 0.15, 1000, 1280, 720)
    a, b, c = camera.horizon()
    assert 0 < -(a * 640 + c) / b < 300  # the horizon crosses the image near the top
    write_camera_yaml(tmp_path / "low.yaml", camera, "synthetic")
    projector = _projector(tmp_path / "low.yaml", max_range_m=60, border_margin_px=2.0)
    frame = FrameMeta(frame=0, source="t", timestamp_s=0, width_px=1280, height_px=720)
    far, _ = camera.project(np.array([[100.0, 0.0, 0.0]]))
    u, v = far[0]
    tracks = [
        Track(frame=0, track_id=1, box_px=(600, 4, 680, 9), state=TrackState.CONFIRMED, class_name="car"),
        Track(
            frame=0, track_id=2, box_px=(u - 5, v - 5, u + 5, v), state=TrackState.CONFIRMED, class_name="car"
        ),
        Track(frame=0, track_id=3, box_px=(600, 600, 680, 700), state=TrackState.TENTATIVE, class_name="car"),
        Track(
            frame=0, track_id=4, box_px=(600, 640, 680, 719.5), state=TrackState.CONFIRMED, class_name="car"
        ),
        Track(frame=0, track_id=5, box_px=(0.5, 500, 80, 560), state=TrackState.CONFIRMED, class_name="car"),
    ]
    states = projector.traffic3d_project(frame, tracks)
    assert [s.track_id for s in states] == [1, 2, 4, 5]  # the tentative track is not projected
    assert states[0].invalid_reason == "at or above the horizon"
    assert states[1].invalid_reason == "farther than 60 m"
    # the image border cuts box 4's bottom edge: its bottom centre is not where it meets the road;
    # box 5 is cut at the side: its bottom centre slides along the visible part
    assert states[2].invalid_reason == "box cut by the image border"
    assert states[3].invalid_reason == "box cut by the image border"
    assert all(s.x_m is None for s in states)
    # annotated boxes (side_cuts: keep) keep a box cut at the side: it still shows the road row
    keep = _projector(tmp_path / "low.yaml", max_range_m=60, border_margin_px=2.0, side_cuts="keep")
    assert keep.traffic3d_project(frame, tracks)[3].valid


@pytest.mark.parametrize(
    ("outline", "valid"),
    [
        ([(10, 500), (80, 500), (80, 560), (10, 560)], True),
        ([(10, 500), (80, 500), (80, 560), (0, 556), (3, 520)], False),
        (None, True),
    ],
    ids=["the outline inside the image", "the outline clipped at the left edge", "no outline"],
)
def test_an_outline_the_border_clips_cuts_the_box_whose_filtered_box_is_still_whole(
    camera_file, outline, valid
):
    """A tracker's box is filtered and lags the detection: a vehicle leaving at the side has
    its outline clipped by the border while the box is still inside the image; the 3D box
    fitted to that outline would slide along the road (a false turn as it leaves)."""
    projector = _projector(camera_file, border_margin_px=2.0)
    frame = FrameMeta(frame=0, source="t", timestamp_s=0, width_px=1280, height_px=720)
    track = Track(
        frame=0,
        track_id=1,
        box_px=(6, 498, 84, 562),
        state=TrackState.CONFIRMED,
        class_name="car",
        contour_px=outline,
    )
    (state,) = projector.traffic3d_project(frame, [track])
    assert state.valid is valid
    assert state.invalid_reason == (None if valid else "box cut by the image border")


@pytest.mark.parametrize("heading", [0.0, 0.8, math.pi / 2, 2.5, -2.0], ids=lambda h: f"heading {h:.1f} rad")
def test_the_box_centre_at_half_height_lands_under_the_vehicle_from_any_side(camera_file, heading):
    projector = _projector(
        camera_file, position="bottom_centre", velocity="positions", box_point="centre", vehicle_height_m=1.5
    )
    errors = []
    for frame, pixels, box in _drive(heading, 8.0, 30):
        track, _ = _track(frame, pixels, None, with_contour=False)
        (state,) = projector.traffic3d_project(frame, [track])
        errors.append(math.hypot(state.x_m - box.centre_m[0], state.y_m - box.centre_m[1]))
    assert max(errors) < 0.6  # the bottom centre of the image box is off by up to half a car
    assert state.heading_rad == pytest.approx(heading, abs=math.radians(3))


def test_the_projector_leaves_in_the_run_the_camera_it_projects_with_turned(tmp_path):
    from traffic3d.core.formats.camera_yaml import RUN_CAMERA, load_camera

    write_camera_yaml(tmp_path / "portrait.yaml", CAMERA.rotated(1), "synthetic")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    projector = GroundProjector(GroundConfig(camera=tmp_path / "portrait.yaml", quarter_turns=3))
    projector.traffic3d_stream_start(StreamInfo("test", FPS, 1280, 720, run_dir=run_dir))
    left = load_camera(run_dir / RUN_CAMERA)
    assert (left.width_px, left.height_px) == (1280, 720)
    assert np.allclose(left.K, CAMERA.K) and np.allclose(left.R, CAMERA.R) and np.allclose(left.t, CAMERA.t)
    assert np.allclose(left.distortion, CAMERA.distortion)


def test_render_draws_with_the_camera_the_run_left_and_a_rerun_from_events_keeps_it(shared, tmp_path):
    from traffic3d.core.formats.camera_yaml import RUN_CAMERA
    from traffic3d.core.runtime.config import load_config
    from traffic3d.core.runtime.runner import rerun, run
    from traffic3d.core.tools.render import render_run, run_camera

    from .conftest import REPO

    overrides = [f"source.path={shared / 'data/videos/motorway_cctv_320x240.avi'}", "source.seconds=2"]
    run(load_config(REPO / "configs" / "motorway-cctv.yaml", overrides), tmp_path / "run", quiet=True)
    assert (tmp_path / "run" / RUN_CAMERA).is_file()
    rerun(tmp_path / "run", "events", tmp_path / "again", ["events.kinematic.turn_angle_min_deg=40"])
    assert (tmp_path / "again" / RUN_CAMERA).read_bytes() == (tmp_path / "run" / RUN_CAMERA).read_bytes()
    assert run_camera(tmp_path / "again") is not None
    assert render_run(tmp_path / "again", tmp_path / "out.mp4", "0:10") == 10


@pytest.mark.parametrize("rest_frames", [60, 0], ids=["seen at rest 2 s", "born moving"])
def test_a_car_first_seen_at_rest_drives_off_without_a_jump(camera_file, rest_frames):
    """A car seen at rest has no heading to fit its 3D box to, so it is placed by its box's
    bottom centre; when it drives off after 2 s, its point stays the bottom centre (moving it
    to the footprint centre, half the car's depth away, would be a jump no car makes). A car
    born moving takes the footprint centre within its first second, as before."""
    projector = _projector(camera_file, velocity="positions")
    states = []
    start = (18.0, -4.0)
    parked = list(_drive(0.0, 0.0, rest_frames, start))
    driving = list(_drive(0.0, 3.0, 60, start))
    for k, (_, pixels, _) in enumerate(parked + driving):
        frame = FrameMeta(frame=k, source="t", timestamp_s=k / FPS, width_px=1280, height_px=720)
        track, _ = _track(frame, pixels, None)
        states += projector.traffic3d_project(frame, [track])
    steps = [math.hypot(b.x_m - a.x_m, b.y_m - a.y_m) for a, b in itertools.pairwise(states)]
    if rest_frames:
        assert max(steps) < 0.5  # 3 m/s moves 0.1 m a frame: no jump of metres
        assert not projector.memory[7].from_footprint
    else:
        assert projector.memory[7].from_footprint  # the footprint centre, once the heading was known


def test_a_camera_file_whose_road_is_not_at_z_0_names_its_height(tmp_path, camera_file):
    """A site-wide frame puts the road at z = 2.5: the same camera there, with `road_height_m`,
    gives the states of the camera whose road is at z = 0, x and y alike."""
    raised = Camera(CAMERA.K, CAMERA.R, CAMERA.t - 2.5 * CAMERA.R[:, 2], CAMERA.distortion, 1280, 720)
    assert raised.centre_m[2] == pytest.approx(CAMERA.centre_m[2] + 2.5)
    site_file = tmp_path / "site.yaml"
    write_camera_yaml(site_file, raised, "synthetic")
    plain, site = _projector(camera_file), _projector(site_file, road_height_m=2.5)
    unmoved = _projector(site_file)
    previous = None
    for frame, pixels, _ in _drive(0.6, 10.0, 20):
        track, previous = _track(frame, pixels, previous)
        (a,), (b,), (c,) = (p.traffic3d_project(frame, [track]) for p in (plain, site, unmoved))
    assert (b.x_m, b.y_m, b.speed_mps) == pytest.approx((a.x_m, a.y_m, a.speed_mps), abs=1e-6)
    assert c.speed_mps > 1.2 * a.speed_mps  # the road taken 2.5 m too low: everything farther, faster


def test_road_height_is_refused_with_an_automatic_camera():
    projector = GroundProjector(GroundConfig(camera="auto", road_height_m=1.0))
    with pytest.raises(ConfigError, match="road_height_m"):
        projector.traffic3d_stream_start(StreamInfo("test", FPS, 1280, 720))
