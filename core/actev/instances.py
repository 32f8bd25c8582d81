"""Events and annotated activities as ActEV instances."""

from collections.abc import Iterable

from traffic3d.core.actev.files import Instance
from traffic3d.core.actev.nist_frames import to_nist
from traffic3d.core.formats.kpf import Activity
from traffic3d.schemas import Event


def event_instances(
    events: Iterable[Event], file: str, first_id: int = 1, activities: set[str] | None = None
) -> list[Instance]:
    """System instances for a file's events (optionally only the given activity names); an
    event's early report while it is still going on is left out, its complete report counts."""
    out: list[Instance] = []
    for event in events:
        if event.ongoing:
            continue
        if activities is not None and event.event_type not in activities:
            continue
        out.append(
            Instance(
                event.event_type,
                first_id + len(out),
                file,
                to_nist(event.start_frame, event.end_frame),
                event.score,
            )
        )
    return out


def activity_instances(
    activities: Iterable[Activity], file: str, names: set[str], first_id: int = 1
) -> list[Instance]:
    """Reference instances for a clip's annotated activities of the given names."""
    out: list[Instance] = []
    for a in activities:
        if a.name in names:
            out.append(Instance(a.name, first_id + len(out), file, to_nist(a.start_frame, a.end_frame)))
    return out
