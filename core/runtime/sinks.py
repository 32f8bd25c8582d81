"""Event sinks beside the Arrow log: a JSON-lines file written as events happen (one line per
event, flushed at once, for streams and dashboards), and the ActEV system output at the end."""

import json
from pathlib import Path

from traffic3d.core.actev.files import system_output, write_json
from traffic3d.core.actev.instances import event_instances
from traffic3d.schemas import Event

JSONL = "events.jsonl"
ACTEV = "actev-sys.json"


class EventSinks:
    """Where a run's events leave it: `events.jsonl`, one line an event flushed at once, and at the end
    `actev-sys.json`."""

    def __init__(self, run_dir: Path, file_name: str):
        self.run_dir = run_dir
        self.file_name = file_name
        self._jsonl = (run_dir / JSONL).open("w", encoding="utf-8")

    def write(self, events: list[Event]) -> None:
        """Append the events to `events.jsonl`, flushed."""
        for event in events:
            self._jsonl.write(json.dumps(event.model_dump(mode="json")) + "\n")
        if events:
            self._jsonl.flush()

    def close(self, events: list[Event]) -> None:
        """Close the JSON lines; write the ActEV output of `events`, every event of the run."""
        self._jsonl.close()
        write_json(
            self.run_dir / ACTEV, system_output(event_instances(events, self.file_name), [self.file_name])
        )
