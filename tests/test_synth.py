"""The synthetic world: a rendered scene, its camera and its truth agree with each other."""

import json

import cv2
import numpy as np
import pyarrow as pa
import pytest

from traffic3d.core.actev.files import read_instances
from traffic3d.core.errors import ConfigError
from traffic3d.core.formats.camera_yaml import read_camera_yaml
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.synth.world import synthesize
from traffic3d.schemas import Detection, GroundState


@pytest.fixture(scope="module")
def left_turn(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    synthesize("left_turn", out, (480, 270))
    return out


def test_the_video_has_every_frame_at_the_chosen_size(left_turn):
    capture = cv2.VideoCapture(str(left_turn / "video.mp4"))
    assert (capture.get(cv2.CAP_PROP_FRAME_WIDTH), capture.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (480, 270)
    frames = 0
    while capture.read()[0]:
        frames += 1
    assert frames == json.loads((left_turn / "scene.json").read_text())["frames"]


@pytest.mark.parametrize("log", ["frames", "detections", "tracks", "ground", "events"])
def test_each_truth_log_is_a_whole_arrow_file_as_a_finished_run_s_logs_are(left_turn, log):
    with pa.ipc.open_file(left_turn / "truth" / f"{log}.arrow") as reader:
        assert reader.num_record_batches >= 1
        assert reader.read_all().num_rows > 0


def test_the_true_ground_state_projects_into_its_detection(left_turn):
    camera, _ = read_camera_yaml(left_turn / "camera.yaml")
    detections = {d.frame: d for d in read_records(left_turn / "truth" / "detections.arrow", Detection)}
    states = read_records(left_turn / "truth" / "ground.arrow", GroundState)
    assert len(states) == len(detections) > 100
    inside = [s for s in states if detections[s.frame].box_px[0] > 1 and detections[s.frame].box_px[2] < 478]
    assert len(inside) > 50
    for state in inside[::10]:
        pixels, _ = camera.project(np.column_stack([np.array(state.footprint_m), np.zeros(4)]))
        x1, y1, x2, y2 = detections[state.frame].box_px
        assert (pixels[:, 0] >= x1 - 1).all() and (pixels[:, 0] <= x2 + 1).all()
        assert (pixels[:, 1] >= y1 - 1).all() and (pixels[:, 1] <= y2 + 1).all()


def test_the_vehicle_is_drawn_where_the_truth_says(left_turn):
    capture = cv2.VideoCapture(str(left_turn / "video.mp4"))
    detections = {d.frame: d for d in read_records(left_turn / "truth" / "detections.arrow", Detection)}
    frame = sorted(detections)[len(detections) // 2]
    capture.set(cv2.CAP_PROP_POS_FRAMES, frame)
    _, image = capture.read()
    x1, y1, x2, y2 = (int(v) for v in detections[frame].box_px)
    inside = image[y1:y2, x1:x2].reshape(-1, 3).astype(int)
    red = (inside[:, 2] > 120) & (inside[:, 0] < 90)  # the first vehicle is red
    assert red.mean() > 0.3


def test_the_reference_holds_the_scripted_event(left_turn):
    refs, files = read_instances(left_turn / "truth" / "ref.json", system=False)
    assert files == ["video.mp4"] and [r.activity for r in refs] == ["vehicle_turns_left"]


def test_the_commands_help_names_every_scenario():
    from traffic3d.core.synth.scenario_names import SCENARIO_NAMES
    from traffic3d.core.synth.scenarios import SCENARIOS

    assert tuple(SCENARIOS) == SCENARIO_NAMES


def test_an_unknown_scenario_lists_the_known_ones(tmp_path):
    with pytest.raises(ConfigError, match="known: straight, left_turn"):
        synthesize("crash", tmp_path)


def test_synth_then_run_then_score_in_a_row(left_turn, tmp_path):
    """What a user does with a synthetic scene: the run's ActEV output names the file the
    truth names, so the scorer takes both as they are."""
    import subprocess
    import sys

    from traffic3d.core.tools.demo import demo_config

    from .conftest import write_yaml

    config = write_yaml(tmp_path / "run.yaml", demo_config(left_turn, tmp_path / "run"))
    truth = left_turn / "truth"

    def cli(*args):
        return subprocess.run(
            [sys.executable, "-m", "traffic3d.core.cli", *map(str, args)],
            capture_output=True,
            text=True,
            timeout=300,
        )

    assert cli("run", config, "-q").returncode == 0
    scored = cli(
        "score",
        "--ref",
        truth / "ref.json",
        "--sys",
        tmp_path / "run" / "actev-sys.json",
        "--file-index",
        truth / "file-index.json",
        "--activity-index",
        truth / "activity-index.json",
        "-o",
        tmp_path / "scores",
    )
    assert scored.returncode == 0, scored.stderr
    assert "vehicle_turns_left" in scored.stdout


def _on_the_road(scene, every_frames):
    """Every `every_frames`-th moment of the scene: its time, and each vehicle there with its
    trajectory sample then."""
    from traffic3d.core.synth.scenarios import FPS

    for f in range(0, round(scene.duration_s * FPS), every_frames):
        t = f / FPS
        here = [
            (v, round(float(t - v.trajectory.t[0]) * FPS))
            for v in scene.vehicles
            if v.trajectory.t[0] <= t <= v.trajectory.t[-1]
        ]
        yield t, here


def _assert_apart(t, here, gap_m=0.5):
    from traffic3d.core.geometry.polygons import polygon_distance

    for k, (a, i) in enumerate(here):
        for b, j in here[k + 1 :]:
            assert polygon_distance(a.footprint(i), b.footprint(j)) > gap_m, f"{t:.1f} s"


@pytest.mark.parametrize(
    ("scenario", "events"),
    [("traffic", 0), ("signal_queue", 38), ("lane_changes", 2)],
    ids=["through traffic", "a signal's queue", "overtaking and a breakdown"],
)
def test_a_scenes_traffic_never_collides(scenario, events):
    """Busy traffic: no vehicle reaches the one ahead in its lane (nor, in the queue, the one at
    rest ahead; nor, overtaking, the one beside it), and the two roads are never in the junction
    at once, so the scene holds no event but those it scripts."""
    from traffic3d.core.synth.scenarios import SCENARIOS

    scene = SCENARIOS[scenario]()
    assert len(scene.events) == events and len(scene.vehicles) > 50 and scene.duration_s > 80
    for t, here in _on_the_road(scene, 10):
        junction = {  # the road each vehicle in the junction drives along (a lane change's heading rounded)
            round(2 * (abs(v.trajectory.heading[i]) % np.pi) / np.pi) % 2
            for v, i in here
            if max(abs(v.trajectory.x[i]), abs(v.trajectory.y[i])) < 9.5
        }
        assert len(junction) <= 1, f"both roads in the junction at {t:.1f} s"
        _assert_apart(t, here)


def test_turning_traffic_never_collides_and_turns_on_drivable_arcs():
    """Split phasing: one approach moves at a time, its lanes diverge (left from the inner,
    right or straight on from the outer), and no vehicle gains on the one ahead in its lane."""
    from traffic3d.core.synth.scenarios import FPS, turning_traffic

    scene = turning_traffic()
    assert len(scene.events) == 26
    for v in scene.vehicles:  # at most 0.4 g on the arcs: ordinary turning
        tr = v.trajectory
        rate = np.abs(np.diff(np.unwrap(tr.heading))) * FPS
        assert (tr.speed[1:] * rate).max() < 4.0
    for t, here in _on_the_road(scene, 5):
        _assert_apart(t, here)
