"""The four stages of the chain, in order, with their hook, record type and log name."""

from dataclasses import dataclass

from traffic3d.schemas import Detection, Event, FrameMeta, GroundState, Record, Track


@dataclass(frozen=True)
class Stage:
    """One stage of the chain: its config key, its hook, the keyword its upstream records are passed by, the
    record it emits, its log, and whether it takes several plugins."""

    name: str  # the key in a run config
    hook: str  # the hookspec every plugin of the stage must implement
    argument: str  # the hook's keyword for the upstream records
    record: type[Record]  # what the stage emits
    log: str  # its log file is <log>.arrow in the run directory
    many: bool = False  # several plugins side by side (events), else exactly one


DETECTOR = Stage("detector", "traffic3d_detect", "image", Detection, "detections")
TRACKER = Stage("tracker", "traffic3d_track", "detections", Track, "tracks")
PROJECTOR = Stage("projector", "traffic3d_project", "tracks", GroundState, "ground")
EVENTS = Stage("events", "traffic3d_detect_events", "states", Event, "events", many=True)

STAGES: tuple[Stage, ...] = (DETECTOR, TRACKER, PROJECTOR, EVENTS)
BY_NAME = {s.name: s for s in STAGES}

FRAMES_LOG = "frames"
"""The source's log: one FrameMeta per frame, so a rerun knows every frame, empty ones too."""
FRAME_RECORD = FrameMeta


def stages_from(name: str) -> tuple[Stage, ...]:
    """The stages from `name` on, in chain order."""
    index = [s.name for s in STAGES].index(name)
    return STAGES[index:]
