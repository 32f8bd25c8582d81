"""A log looked up by frame without holding it: what the operator's page reads a run through.

`FrameIndexedLog` keeps, for each record batch of a log, the frames it spans and where it lies,
and decodes a batch into records only when a frame in it is asked for, keeping the last few.
A live run appends to its logs (IPC streams): `update` reads only the bytes written since the
last look, so a look costs what was appended, not the log's length, and memory holds the index
and the cached batches, not the run (reading the logs whole, a page over two hours of a camera
took 1.7 GB and 0.14 s a look). When the run completes, its logs are rewritten as IPC files (a
new file at the same path), and the next `update` indexes the file from its footer.

A log may be looked at from several threads (the page's server): each call holds the log's lock.

Batches come in frame order (as every log is written). A batch whose bytes do not match their
checksum, or that goes back in frame, ends the index with a `LogWarning`: what comes before it
is still shown, and nothing after it is made up.
"""

import os
import threading
import warnings
from bisect import bisect_right
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

import pyarrow as pa
import pyarrow.compute as pc

from traffic3d.core.runtime.eventlog import IPC_FILE_MAGIC, LogWarning, checksum_matches
from traffic3d.schemas import Record
from traffic3d.schemas.arrow import from_table

R = TypeVar("R", bound=Record)
READ_BYTES = 16 << 20  # how much of a live log one step of a look reads (doubled for a larger batch)


@dataclass(frozen=True)
class _Batch:
    first_frame: int
    last_frame: int
    where: int | tuple[int, int]  # a file's batch index, or a stream's byte range


class FrameIndexedLog(Generic[R]):
    """The records of one log by frame (see the module docstring)."""

    def __init__(self, path: Path, model: type[R], cached_batches: int = 16, extent_of: tuple[str, ...] = ()):
        """`extent_of`: numeric columns whose range over the whole log is kept as it is indexed
        (`extent`), read off each batch once (the page's map takes the road's from it)."""
        self.path = Path(path)
        self.model = model
        self.cached_batches = cached_batches
        self.extent_of = extent_of
        self._lock = threading.Lock()
        self._reset(None)

    def _reset(self, identity: tuple[int, int] | None) -> None:
        self._identity = identity
        self._batches: list[_Batch] = []
        self._firsts: list[int] = []
        self._cache: OrderedDict[int, dict[int, list[R]]] = OrderedDict()
        self._is_file = False
        self._prefix = b""  # a stream's schema message, put before a batch's bytes to read it alone
        self._scanned = 0  # how far the log has been indexed: a stream's bytes, a file's batches
        self._ended: str | None = None  # why indexing stopped for good (damage), if it did
        self._extent: dict[str, tuple[float, float]] = {}

    def update(self) -> None:
        """Index what was appended since the last update; start again if the file was replaced
        (a run that completed, a rerun into the folder)."""
        with self._lock:
            self._update()

    def _update(self) -> None:
        try:
            stat = os.stat(self.path)
        except FileNotFoundError:
            self._reset(None)
            return
        identity = (stat.st_dev, stat.st_ino)
        if identity != self._identity or (not self._is_file and stat.st_size < self._scanned):
            self._reset(identity)
            with open(self.path, "rb") as handle:
                self._is_file = handle.read(len(IPC_FILE_MAGIC)) == IPC_FILE_MAGIC
        if self._ended is not None:
            return
        if self._is_file:
            self._index_file()
        elif stat.st_size > self._scanned:
            self._index_stream()

    def get(self, frame: int, default: list[R] | tuple = ()) -> list[R]:
        """The records of `frame` (`default` when it has none)."""
        with self._lock:
            return self._get(frame) or list(default)

    def _get(self, frame: int) -> list[R]:
        found: list[R] = []
        k = bisect_right(self._firsts, frame) - 1
        while k >= 0 and self._batches[k].last_frame >= frame:
            found[:0] = self._decoded(k).get(frame, [])
            if self._batches[k].first_frame < frame:
                break
            k -= 1
        return found

    def __len__(self) -> int:
        """How many batches are indexed."""
        return len(self._batches)

    def extent(self) -> dict[str, tuple[float, float]]:
        """The (lowest, highest) value of each `extent_of` column over the batches indexed so far
        (nulls left out; a column with no value yet is absent)."""
        with self._lock:
            return dict(self._extent)

    # -- indexing ---------------------------------------------------------------------------

    def _add(self, batch: pa.RecordBatch, where: int | tuple[int, int]) -> bool:
        """Index one batch; False ends the index (it went back in frame)."""
        if not batch.num_rows:
            return True
        low, high = (v.as_py() for v in pc.min_max(batch.column("frame")).values())
        if self._batches and low < self._batches[-1].last_frame:
            self._end(f"a batch goes back from frame {self._batches[-1].last_frame} to {low}")
            return False
        self._batches.append(_Batch(low, high, where))
        self._firsts.append(low)
        for name in self.extent_of:
            lo, hi = (v.as_py() for v in pc.min_max(batch.column(name)).values())
            if lo is not None:
                old_lo, old_hi = self._extent.get(name, (lo, hi))
                self._extent[name] = (min(old_lo, lo), max(old_hi, hi))
        return True

    def _end(self, why: str) -> None:
        self._ended = why
        warnings.warn(f"{self.path}: {why}; the records after it are not shown", LogWarning, stacklevel=4)

    def _index_file(self) -> None:
        reader = pa.ipc.open_file(pa.memory_map(str(self.path)))
        for index in range(self._scanned, reader.num_record_batches):  # a file is scanned in batches
            batch, meta = reader.get_batch_with_custom_metadata(index)
            if not checksum_matches(batch, meta):
                return self._end(f"batch {index} is damaged: its checksum differs")
            if not self._add(batch, index):
                return
            self._scanned = index + 1

    def _index_stream(self) -> None:
        if not self._prefix:
            source = pa.OSFile(str(self.path), "rb")
            try:
                pa.ipc.open_stream(source)
            except (pa.ArrowInvalid, OSError):
                return  # the schema is being written: the next look reads it
            finally:
                schema_end = source.tell()
                source.close()
            with open(self.path, "rb") as handle:
                self._prefix = handle.read(schema_end)
            self._scanned = schema_end
        size = READ_BYTES
        with open(self.path, "rb") as handle:
            while True:  # the new bytes a chunk at a time: a first look at a day's live log too
                handle.seek(self._scanned)
                chunk = handle.read(size)
                indexed = self._index_chunk(chunk)
                if indexed is None:
                    return  # the index ended (damage)
                if not indexed:
                    if len(chunk) < size:
                        return  # all read; a batch being written comes whole next time
                    size *= 2  # a batch larger than a chunk

    def _index_chunk(self, chunk: bytes) -> int | None:
        """Index the whole batches at the start of `chunk` (the stream's bytes from `_scanned`):
        how many it held, or None when one ends the index."""
        buffer = pa.BufferReader(self._prefix + chunk)
        reader = pa.ipc.open_stream(buffer)
        start, indexed = buffer.tell(), 0
        while True:
            try:
                batch, meta = reader.read_next_batch_with_custom_metadata()
            except StopIteration:
                return indexed  # the chunk's end at a batch's end, or the stream's (the writer closed it)
            except (pa.ArrowInvalid, OSError):
                return indexed  # a batch cut by the chunk's end, or being written
            end = buffer.tell()
            if not checksum_matches(batch, meta):
                self._end(f"the batch at byte {self._scanned} is damaged: its checksum differs")
                return None
            span = (self._scanned, self._scanned + end - start)
            if not self._add(batch, span):
                return None
            self._scanned, start, indexed = span[1], end, indexed + 1

    # -- reading ----------------------------------------------------------------------------

    def _decoded(self, k: int) -> dict[int, list[R]]:
        if k in self._cache:
            self._cache.move_to_end(k)
            return self._cache[k]
        batch = self._read(self._batches[k].where)
        by_frame: dict[int, list[R]] = {}
        for record in from_table(self.model, batch):
            by_frame.setdefault(record.frame, []).append(record)
        self._cache[k] = by_frame
        while len(self._cache) > self.cached_batches:
            self._cache.popitem(last=False)
        return by_frame

    def _read(self, where: int | tuple[int, int]) -> pa.RecordBatch:
        if isinstance(where, int):
            return pa.ipc.open_file(pa.memory_map(str(self.path))).get_batch(where)
        start, end = where
        with open(self.path, "rb") as handle:
            handle.seek(start)
            body = handle.read(end - start)
        return pa.ipc.open_stream(pa.BufferReader(self._prefix + body)).read_next_batch()
