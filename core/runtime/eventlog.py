"""The event log: one Arrow IPC log per stage in the run directory, `<stage log>.arrow`.

A writer writes the schema as soon as the log opens (an empty log is still a log), then
appends a stage's records as one record batch per chunk of frames, each straight to the file
with the CRC-32 of its bytes in the batch's metadata, so a killed run keeps every batch it
completed and damage is told apart from a torn tail. While a run is live its logs are IPC
*streams* (appendable, readable up to the last whole batch); when it completes, `finish_log`
rewrites each as an IPC *file*, the format `.arrow` names for every other tool (polars'
`read_ipc`/`scan_ipc`, `pyarrow.feather`, DuckDB through pyarrow), batch metadata included.

A reader returns the batches of a log in order. It refuses a log written with another schema
version or for another record type, and a batch whose bytes do not match their checksum. A
batch that cannot be read at all is the torn tail of a killed run only when every row the
manifest committed came before it; it is then left out with a `LogWarning`, and is an error
naming the file and the batch otherwise.
"""

import os
import warnings
import zlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np
import pyarrow as pa

from traffic3d.core.errors import FormatError, Traffic3dWarning
from traffic3d.schemas import SCHEMA_VERSION, Record
from traffic3d.schemas.arrow import arrow_schema, from_table, to_batch

CHECKSUM_KEY = "traffic3d.crc32"

R = TypeVar("R", bound=Record)


class LogWarning(Traffic3dWarning):
    """Something in a log was left out, and why: the CLI prints it as one line."""


def _checksum(batch: pa.RecordBatch) -> str:
    return str(zlib.crc32(batch.serialize()))


def checksum_matches(batch: pa.RecordBatch, meta) -> bool:
    """Whether a batch's bytes match the checksum its writer put in its metadata."""
    expected = meta.get(CHECKSUM_KEY) if meta is not None else None
    return expected is not None and expected.decode() == _checksum(batch)


class LogWriter:
    """Appends records of one model to `<path>` as an Arrow IPC stream."""

    def __init__(self, path: Path, model: type[Record]):
        self.path = path
        self.model = model
        self.schema = arrow_schema(model)
        try:
            self._sink = pa.OSFile(str(path), "wb")
        except OSError as exc:
            raise FormatError(f"log {path} cannot be written ({exc.strerror or exc})") from None
        self._writer = pa.ipc.new_stream(self._sink, self.schema)
        self._write((_empty(self.schema),))  # the schema, on disk from the start
        self._pending: list[Record] = []
        self.count = 0

    def _write(self, batches: Sequence[pa.RecordBatch]) -> None:
        for batch in batches:
            self._writer.write_batch(batch, custom_metadata={CHECKSUM_KEY: _checksum(batch)})

    def extend(self, records: Sequence[Record]) -> None:
        """Buffer records for the next `flush` (one record batch)."""
        self._pending.extend(records)

    @property
    def buffered(self) -> int:
        """How many records wait for the next `flush`."""
        return len(self._pending)

    def write_table(self, table: pa.Table) -> None:
        """Write records that are already Arrow (a log carried over from an earlier run)."""
        for batch in table.to_batches():
            self.write_batch(batch)

    def write_batch(self, batch: pa.RecordBatch) -> None:
        """Write one batch of records that are already Arrow, as it is."""
        self._write((batch,))
        self.count += batch.num_rows

    def flush(self) -> None:
        """Write the buffered records as one record batch (nothing when there are none)."""
        if not self._pending:
            return
        batch = to_batch(self.model, self._pending)
        self._write((batch,))
        self.count += batch.num_rows
        self._pending.clear()

    def close(self) -> None:
        """Flush the buffered records and close the stream."""
        self.flush()
        self._writer.close()
        self._sink.close()


def _empty(schema: pa.Schema) -> pa.RecordBatch:
    return pa.record_batch([pa.array([], type=f.type) for f in schema], schema=schema)


def _check_schema(path: Path, schema: pa.Schema, model: type[Record]) -> None:
    meta = {k.decode(): v.decode() for k, v in (schema.metadata or {}).items()}
    record = meta.get("traffic3d.record")
    version = meta.get("traffic3d.schema_version")
    if record != model.__name__:
        raise FormatError(f"{path}: holds {record or 'unknown'} records, expected {model.__name__}")
    if version != str(SCHEMA_VERSION):
        written = f"record schema version {version}" if version is not None else "no record schema version"
        raise FormatError(
            f"{path}: written with {written}, this traffic3d reads record schema version "
            f"{SCHEMA_VERSION}; rerun the stage that wrote it"
        )


def read_batches(
    path: Path, model: type[Record], committed_rows: int | None = None
) -> Iterator[pa.RecordBatch]:
    """The record batches of a log, in order.

    `committed_rows` is the row count the run's manifest committed for this log, for a run that
    did not complete: a batch that cannot be read after that many rows is a torn tail, left out
    with a `LogWarning`. With None the log must be whole (a completed run, a file named by hand).
    """
    if not path.is_file():
        raise FormatError(f"log {path} does not exist")
    if _is_ipc_file(path):
        yield from _file_batches(path, model)
        return
    with pa.OSFile(str(path), "rb") as source:
        try:
            reader = pa.ipc.open_stream(source)
        except (pa.ArrowInvalid, OSError) as exc:
            raise FormatError(f"{path}: not an Arrow stream log ({exc})") from None
        _check_schema(path, reader.schema, model)
        rows = 0
        index = 0
        while True:
            try:
                batch, meta = reader.read_next_batch_with_custom_metadata()
            except StopIteration:
                return
            except (pa.ArrowInvalid, OSError) as exc:
                if committed_rows is not None and rows >= committed_rows:
                    warnings.warn(
                        f"{path}: left out a torn batch after the {rows} committed rows (the run stopped while writing it)",
                        LogWarning,
                        stacklevel=2,
                    )
                    return
                raise FormatError(
                    f"{path}: batch {index} (after {rows} rows) cannot be read: {exc}"
                ) from None
            if not checksum_matches(batch, meta):
                raise FormatError(
                    f"{path}: batch {index} (after {rows} rows) is damaged: its checksum differs"
                )
            rows += batch.num_rows
            index += 1
            yield batch


IPC_FILE_MAGIC = b"ARROW1"


def _is_ipc_file(path: Path) -> bool:
    with open(path, "rb") as handle:
        return handle.read(len(IPC_FILE_MAGIC)) == IPC_FILE_MAGIC


def _file_batches(path: Path, model: type[Record]) -> Iterator[pa.RecordBatch]:
    """The batches of a finished log (an IPC file: whole, or damaged)."""
    reader = _open_file(path, model)
    rows = 0
    for index in range(reader.num_record_batches):
        try:
            batch, meta = reader.get_batch_with_custom_metadata(index)
        except (pa.ArrowInvalid, OSError) as exc:
            raise FormatError(f"{path}: batch {index} (after {rows} rows) cannot be read: {exc}") from None
        if not checksum_matches(batch, meta):
            raise FormatError(f"{path}: batch {index} (after {rows} rows) is damaged: its checksum differs")
        rows += batch.num_rows
        yield batch


def check_log_file(path: Path, model: type[Record]) -> None:
    """Refuse, with a FormatError naming it, a finished log that is missing, not a whole Arrow
    file, or of another record type or schema version; its batches are not read (a lazy reader,
    such as an archive query, reads them later)."""
    if not path.is_file():
        raise FormatError(f"log {path} does not exist")
    _open_file(path, model)


def _open_file(path: Path, model: type[Record]) -> pa.ipc.RecordBatchFileReader:
    try:
        reader = pa.ipc.open_file(str(path))
    except (pa.ArrowInvalid, OSError) as exc:
        raise FormatError(f"{path}: not a whole Arrow file log ({str(exc).splitlines()[0]})") from None
    _check_schema(path, reader.schema, model)
    return reader


def finish_log(path: Path, model: type[Record]) -> None:
    """Rewrite a closed stream log as an IPC file with the same batches and checksums, through a
    temporary file renamed over it (a crash leaves the stream, never half a file)."""
    if _is_ipc_file(path):
        return
    temporary = path.with_name(path.name + ".finishing")
    schema = arrow_schema(model)
    with pa.OSFile(str(temporary), "wb") as sink, pa.ipc.new_file(sink, schema) as writer:
        for batch in read_batches(path, model):  # one batch in memory at a time
            writer.write_batch(batch, custom_metadata={CHECKSUM_KEY: _checksum(batch)})
    with open(temporary, "rb") as handle:
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def read_table(path: Path, model: type[Record], committed_rows: int | None = None) -> pa.Table:
    """A log as one Arrow table (see `read_batches` for `committed_rows`)."""
    batches = list(read_batches(path, model, committed_rows))
    return pa.Table.from_batches(batches, schema=arrow_schema(model))


def read_records(path: Path, model: type[R], committed_rows: int | None = None) -> list[R]:
    """A log as record models."""
    return from_table(model, read_table(path, model, committed_rows))


def records_by_frame(table: pa.Table, model: type[R], frames: Sequence[int]) -> Iterator[list[R]]:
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
