"""The event log: one Arrow IPC stream per stage in the run directory.

A writer buffers a stage's records and appends them as one record batch per chunk of frames,
each batch written straight to the file, so a killed run keeps every batch it completed. The
reader returns the complete batches of a log and ignores a torn last batch; it refuses a log
written with another schema version or for another record type.
"""

from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa

from traffic3d.core.errors import FormatError
from traffic3d.schemas import SCHEMA_VERSION, Record
from traffic3d.schemas.arrow import arrow_schema, from_table, to_batch


class LogWriter:
    """Appends records of one model to `<path>` as an Arrow IPC stream."""

    def __init__(self, path: Path, model: type[Record]):
        self.path = path
        self.model = model
        self.schema = arrow_schema(model)
        self._sink = pa.OSFile(str(path), "wb")
        self._writer = pa.ipc.new_stream(self._sink, self.schema)
        self._pending: list[Record] = []
        self.count = 0

    def extend(self, records: Sequence[Record]) -> None:
        self._pending.extend(records)

    def write_table(self, table: pa.Table) -> None:
        """Write records that are already Arrow (a log carried over from an earlier run)."""
        for batch in table.to_batches():
            self._writer.write_batch(batch)
            self.count += batch.num_rows

    def flush(self) -> None:
        """Write the buffered records as one record batch (nothing when there are none)."""
        if not self._pending:
            return
        batch = to_batch(self.model, self._pending)
        self._writer.write_batch(batch)
        self.count += batch.num_rows
        self._pending.clear()

    def close(self) -> None:
        self.flush()
        self._writer.close()
        self._sink.close()


def _check_schema(path: Path, schema: pa.Schema, model: type[Record]) -> None:
    meta = {k.decode(): v.decode() for k, v in (schema.metadata or {}).items()}
    record = meta.get("traffic3d.record")
    version = meta.get("traffic3d.schema_version")
    if record != model.__name__:
        raise FormatError(f"{path}: holds {record or 'unknown'} records, expected {model.__name__}")
    if version != str(SCHEMA_VERSION):
        raise FormatError(
            f"{path}: written with record schema version {version}, this traffic3d reads version "
            f"{SCHEMA_VERSION}; rerun the stage that wrote it"
        )


def read_batches(path: Path, model: type[Record]) -> Iterator[pa.RecordBatch]:
    """The complete record batches of a log, in order; a torn last batch is left out."""
    if not path.is_file():
        raise FormatError(f"log {path} does not exist")
    with pa.OSFile(str(path), "rb") as source:
        try:
            reader = pa.ipc.open_stream(source)
        except pa.ArrowInvalid as exc:
            raise FormatError(f"{path}: not an Arrow stream log ({exc})") from None
        _check_schema(path, reader.schema, model)
        while True:
            try:
                yield reader.read_next_batch()
            except StopIteration:
                return
            except (pa.ArrowInvalid, OSError):
                return  # torn tail of a killed run: every complete batch has been read


def read_table(path: Path, model: type[Record]) -> pa.Table:
    """A log as one Arrow table (complete batches only)."""
    batches = list(read_batches(path, model))
    return pa.Table.from_batches(batches, schema=arrow_schema(model))


def read_records(path: Path, model: type[Record]) -> list[Record]:
    """A log as record models."""
    return from_table(model, read_table(path, model))


def records_by_frame(table: pa.Table, model: type[Record], frames: Sequence[int]) -> Iterator[list[Record]]:
    """For each frame of `frames` (increasing), the records of `table` with that frame."""
    frame_column = table.column("frame").to_numpy()
    if len(frame_column) and np.any(np.diff(frame_column) < 0):
        order = np.argsort(frame_column, kind="stable")
        table = table.take(order)
        frame_column = frame_column[order]
    wanted = np.asarray(frames, dtype=np.int64)
    starts = np.searchsorted(frame_column, wanted, side="left")
    ends = np.searchsorted(frame_column, wanted, side="right")
    records = from_table(model, table)
    for start, end in zip(starts, ends, strict=True):
        yield records[start:end]
