"""Following a JSON-lines file as another process appends to it (a run's events.jsonl): each
call returns the records of the lines completed since the last, never half a line."""

import json
from pathlib import Path


class JsonlTail:
    def __init__(self, path: Path):
        self.path = Path(path)
        self._offset = 0
        self._pending = b""

    def new_records(self) -> list[dict]:
        if not self.path.is_file():
            return []
        with open(self.path, "rb") as handle:
            handle.seek(self._offset)
            chunk = handle.read()
        self._offset += len(chunk)
        *whole, self._pending = (self._pending + chunk).split(b"\n")
        return [json.loads(line) for line in whole if line.strip()]
