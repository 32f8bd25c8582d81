"""Following a JSON-lines file as another process appends to it (a run's events.jsonl): each
call returns the records of the lines completed since the last, never half a line.

A file written again from its start (a resumed run rewrites its events.jsonl from the events it
kept) is followed again from its start, and `restarts` counts it, so that a reader keeping the
records can start its list again. A whole line that is not JSON (damage) is left out with a
one-line warning naming the file and the line, and the lines after it still come.
"""

import json
import os
import warnings
from pathlib import Path

from traffic3d.core.errors import Traffic3dWarning


class JsonlTail:
    """Follows a JSON-lines file as it grows: each call returns the whole lines appended since the last, holds
    back a half-written one, skips a malformed line with a warning, and starts again (counting `restarts`)
    when the file is rewritten or replaced."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.restarts = 0
        self._identity: tuple[int, int] | None = None
        self._offset = 0
        self._line = 0  # whole lines read so far
        self._pending = b""

    def new_records(self) -> list[dict]:
        """The records of the whole lines appended since the last call (none when the file is missing)."""
        try:
            stat = os.stat(self.path)
        except FileNotFoundError:
            return []
        identity = (stat.st_dev, stat.st_ino)
        if self._identity is not None and (identity != self._identity or stat.st_size < self._offset):
            self.restarts += 1
            self._offset, self._line, self._pending = 0, 0, b""
        self._identity = identity
        with open(self.path, "rb") as handle:
            handle.seek(self._offset)
            chunk = handle.read()
        self._offset += len(chunk)
        *whole, self._pending = (self._pending + chunk).split(b"\n")
        records = []
        for line in whole:
            self._line += 1
            if not line.strip():
                continue
            try:
                records.append(json.loads(line))
            except ValueError:
                warnings.warn(
                    f"{self.path}:{self._line}: not a JSON line; left out", Traffic3dWarning, stacklevel=2
                )
        return records
