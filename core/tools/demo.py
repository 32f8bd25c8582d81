"""`traffic3d demo`: the whole chain on the synthetic world, scored against its truth.

Synthesises a scene (the intersection by default), runs background subtraction, Deep SORT, the
ground projector and the kinematic and collision event plugins on its video, scores the events
against the scene's true events with the ActEV metrics, prints the table, and leaves the run,
the score and the rendered video with its bird's-eye view in the output directory. Needs no
network, no weights and no data.
"""

import sys
import time
from pathlib import Path

from traffic3d.core.actev.files import (
    read_activity_index,
    read_file_index,
    read_instances,
    system_output,
    write_json,
)
from traffic3d.core.actev.instances import event_instances
from traffic3d.core.actev.names import COLLISION, NEAR_MISS, TARGET_ACTIVITIES
from traffic3d.core.actev.report import summary, write_report
from traffic3d.core.actev.scoring import score
from traffic3d.core.runtime.config import validate_config
from traffic3d.core.runtime.eventlog import read_records
from traffic3d.core.runtime.runner import run
from traffic3d.core.synth.world import check_scenario, synthesize
from traffic3d.core.tools.render import render_run
from traffic3d.schemas import Event

# The demo's chain: the event settings a real detector and tracker need (the `video` preset of
# core/kinematics/presets.py), nothing tuned to the synthetic world.
DEMO_KINEMATIC = {"preset": "video"}
# Background subtraction with a history of 100 s: a stopped vehicle fades into the background
# after a tenth to a quarter of the history (or of the frames seen, while fewer), so it stays a
# vehicle for seconds (at 300 frames, the demo's history before, it was gone within a second,
# and with it the start and a stop).
DEMO_BGSUB = {"scale": 0.5, "min_area_px": 400, "warmup_frames": 30, "history": 3000}


def demo_config(world: Path, run_dir: Path) -> dict:
    """The demo's run config over the synthetic world's video: bgsub, Deep SORT, the ground projector and the
    kinematic and collision rules with the video preset."""
    return {
        "source": {"kind": "video", "path": str(world / "video.mp4")},
        "detector": {
            "plugin": "bgsub",
            "bgsub": DEMO_BGSUB,
        },
        "tracker": {"plugin": "deepsort", "deepsort": {"n_init": 3, "max_age": 15}},
        "projector": {
            "plugin": "ground",
            "ground": {"camera": str(world / "camera.yaml"), "velocity": "tracker"},
        },
        "events": {"plugins": ["kinematic", "collision"], "kinematic": DEMO_KINEMATIC},
        "output": {"dir": str(run_dir), "batch_frames": 30},
    }


def score_against_world(world: Path, events: list[Event], out: Path) -> dict:
    """A run's events scored against the synthetic world's truth (ActEV, every target activity
    and collisions): the summary, with the system file and the report written under `out`."""
    truth = world / "truth"
    refs, files = read_instances(truth / "ref.json", system=False)
    systems = event_instances(events, files[0], activities={*TARGET_ACTIVITIES, COLLISION})
    write_json(out / "sys.json", system_output(systems, files))
    result = score(
        refs,
        systems,
        read_file_index(truth / "file-index.json"),
        read_activity_index(truth / "activity-index.json"),
        "ActEV19_AD_V2",
        files,
    )
    write_report(result, out / "scoring")
    return summary(result)


def unscored_events(events: list[Event], activities: dict) -> dict[str, int]:
    """How many events of each scored kind the scene holds no reference of: ActEV leaves such
    an activity out of its scores, so its false alarms would go unsaid."""
    counts: dict[str, int] = {}
    for e in events:
        if e.event_type in {*TARGET_ACTIVITIES, COLLISION} and not activities.get(e.event_type, {}).get(
            "n_ref"
        ):
            counts[e.event_type] = counts.get(e.event_type, 0) + 1
    return dict(sorted(counts.items()))


def _say(step: str) -> None:
    """What the demo is doing, on stderr: it takes a minute, and may not run on a terminal."""
    print(f"demo: {step}", file=sys.stderr, flush=True)


def run_demo(
    out: Path, scenario: str = "intersection", size: tuple[int, int] = (1280, 720), render: bool = True
) -> dict:
    """`traffic3d demo`: render the scenario, run the chain over its video, score the events against its
    truth, and (with `render`) draw demo.mp4; returns the scores and timings."""
    check_scenario(scenario)  # before anything is said or rendered
    start = time.perf_counter()
    out = out.resolve()
    world = out / "world"
    _say(f"rendering the synthetic {scenario} at {size[0]}x{size[1]} into {world}")
    synthesize(scenario, world, size)
    run_dir = out / "run"
    loaded = validate_config(demo_config(world, run_dir), "traffic3d demo", out)
    _say(f"running bgsub, Deep SORT, ground, kinematic and collision over it into {run_dir}")
    manifest = run(loaded, run_dir, force=True)
    _say("scoring the events against the scene's truth" + (", then drawing demo.mp4" if render else ""))
    events = read_records(run_dir / "events.arrow", Event)
    data = score_against_world(world, events, out)
    rendered = render_run(run_dir, out / "demo.mp4") if render else 0
    data.update(
        scenario=scenario,
        frames=manifest.frames,
        chain_fps=round(manifest.frames / manifest.seconds, 1),
        rendered_frames=rendered,
        # warnings are not scored (the scene's truth holds events, not conflicts), but shown
        near_miss_warnings=sum(e.event_type == NEAR_MISS for e in events),
        # nor are events of a kind the scene holds none of (ActEV scores the activities with a
        # reference), which are false every one
        unscored_events=unscored_events(events, data["activities"]),
        seconds=round(time.perf_counter() - start, 1),
        out=str(out),
    )
    return data
