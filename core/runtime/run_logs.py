"""The writers of one run: every stage's log, the latency log, the event sinks and the manifest,
and the commit of each chunk of frames."""

import os
import time
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc

from traffic3d.core.errors import FormatError
from traffic3d.core.runtime.eventlog import LogWriter, finish_log, read_batches, read_records, read_table
from traffic3d.core.runtime.latency_sketch import LatencySketch
from traffic3d.core.runtime.log_feed import frames_window
from traffic3d.core.runtime.manifest import Manifest, RunStatus, write_manifest
from traffic3d.core.runtime.sinks import EventSinks
from traffic3d.core.runtime.stages import EVENTS, FRAME_RECORD, FRAMES_LOG, Stage
from traffic3d.core.runtime.stills import Stills
from traffic3d.schemas import Event, FrameLatency, FrameMeta, Record
from traffic3d.schemas.arrow import arrow_schema, from_table

MANIFEST_INTERVAL_S = 0.25
LATENCY_LOG = "latency"
"""Each frame's capture-to-events latency, for runs from a source."""
LATENCY_RECORD = FrameLatency


def log_path(run_dir: Path, name: str) -> Path:
    """The path of the log `name` in a run directory."""
    return run_dir / f"{name}.arrow"


def read_log(run_dir: Path, name: str, model: type[Record], manifest: Manifest) -> pa.Table:
    """A log of a run directory, checked against the run's manifest: a completed run's log must
    hold exactly the rows the manifest counts; an unfinished run's log at least the rows it
    committed, past which a torn tail is left out with a warning."""
    path = log_path(run_dir, name)
    done = manifest.status == RunStatus.COMPLETED
    table = read_table(path, model, None if done else (manifest.counts.get(name) or 0))
    _check_count(path, table.num_rows, manifest.counts.get(name), done)
    return table


def log_batches(
    run_dir: Path, name: str, model: type[Record], manifest: Manifest
) -> Iterator[pa.RecordBatch]:
    """`read_log` a batch at a time: the same checks, the row count's once the last batch is read."""
    path = log_path(run_dir, name)
    done = manifest.status == RunStatus.COMPLETED
    rows = 0
    for batch in read_batches(path, model, None if done else (manifest.counts.get(name) or 0)):
        rows += batch.num_rows
        yield batch
    _check_count(path, rows, manifest.counts.get(name), done)


def read_log_window(
    run_dir: Path, name: str, model: type[Record], manifest: Manifest, first: int, end: int
) -> pa.Table:
    """The rows of a run's log with `first <= frame < end`, read a batch at a time (`log_batches`),
    so that a slice of a long run costs the slice's memory; reading stops at the first batch past
    the slice (logs are in frame order)."""
    kept = []
    for batch in log_batches(run_dir, name, model, manifest):
        frames = batch.column("frame")
        if batch.num_rows and pc.min(frames).as_py() >= end:
            break
        kept.append(frames_window(batch, first - 1, end - 1))
    return pa.Table.from_batches(kept, arrow_schema(model))


def _check_count(path: Path, rows: int, counted: int | None, done: bool) -> None:
    if counted is not None and (rows < counted or (done and rows != counted)):
        raise FormatError(
            f"{path}: holds {rows} records, the manifest committed {counted}; the log was cut or replaced"
        )


class RunLogs:
    """The writers of one run, the manifest, and the commit of each chunk."""

    def __init__(
        self,
        run_dir: Path,
        manifest: Manifest,
        stages: tuple[Stage, ...],
        with_frames: bool,
        batch_frames: int,
        carried: Mapping[str, Iterable[pa.RecordBatch]] | None = None,
        stills: Stills | None = None,
    ):
        """`carried`: for a resumed run, each log's kept batches, written again a batch at a time
        into a new file that then replaces the log (the events' JSON lines start again from them).
        `stills`: the run's stills, told of each event so as to keep its picture."""
        self.run_dir = run_dir
        self.stills = stills
        self.manifest = manifest
        self.batch_frames = batch_frames
        self.writers: dict[str, LogWriter] = {}
        carried = carried or {}
        names = ([(FRAMES_LOG, FRAME_RECORD)] if with_frames else []) + [(s.log, s.record) for s in stages]
        source = manifest.source.description.split(":", 1)[-1] if manifest.source else "stream"
        has_events = any(name == EVENTS.log for name, _ in names)
        self.sinks = EventSinks(run_dir, Path(source).name or "stream") if has_events else None
        for name, model in names:
            path = log_path(run_dir, name)
            if name not in carried:
                self.writers[name] = LogWriter(path, model)
                continue
            writer = self.writers[name] = LogWriter(path.with_suffix(".arrow.tmp"), model)
            for batch in carried[name]:
                writer.write_batch(batch)
                if name == EVENTS.log and self.sinks is not None:
                    self.sinks.write(from_table(Event, batch))
            os.replace(writer.path, path)
            writer.path = path
        self._order = [name for name, _ in names]
        self.latency = None
        self.sketch = LatencySketch()
        self._latency_frames: list[int] = []  # measured since the last commit
        self._latencies: list[float] = []
        if with_frames:
            self.latency = LogWriter(log_path(run_dir, LATENCY_LOG).with_suffix(".arrow.tmp"), FrameLatency)
            for batch in carried.get(LATENCY_LOG, ()):
                self.latency.write_batch(batch)
                self.sketch.add(batch.column("latency_s").to_numpy())
            os.replace(self.latency.path, log_path(run_dir, LATENCY_LOG))
            self.latency.path = log_path(run_dir, LATENCY_LOG)
        self._since_commit = 0
        self._started = time.perf_counter() - manifest.seconds
        self._flushed_through = manifest.committed_frame
        self._manifest_written = 0.0

    def add(self, frame: FrameMeta, outputs: list[list], latency_s: float | None = None) -> None:
        """Buffer one fully processed frame: its meta (when logged here) and each stage's records."""
        if latency_s is not None and self.latency is not None:
            self._latency_frames.append(frame.frame)
            self._latencies.append(latency_s)
        writers = self.writers
        offset = 0
        if FRAMES_LOG in writers:
            writers[FRAMES_LOG].extend((frame,))
            offset = 1
        for name, records in zip(self._order[offset:], outputs, strict=True):
            if records:
                writers[name].extend(records)
        if outputs and outputs[-1] and self.sinks is not None:
            self.sinks.write(outputs[-1])
            if self.stills is not None:
                self.stills.keep_for(outputs[-1])
        self.manifest.frames += 1
        self._since_commit += 1
        self._last = frame.frame
        if self._since_commit >= self.batch_frames:
            self.commit()

    def add_events(self, events: list) -> None:
        """Buffer events for the events log and write them to the sinks at once."""
        if events and EVENTS.log in self.writers:
            self.writers[EVENTS.log].extend(events)
            if self.sinks is not None:
                self.sinks.write(events)
            if self.stills is not None:
                self.stills.keep_for(events)

    def commit(self) -> None:
        """Flush every log, then (at most every MANIFEST_INTERVAL_S) record the frame they all
        reach. A manifest that lags only means a resume redoes a few more frames."""
        for writer in self.writers.values():
            writer.flush()
        self._flush_latency()
        if self._since_commit:
            self._flushed_through = self._last
        self._since_commit = 0
        now = time.perf_counter()
        if now - self._manifest_written >= MANIFEST_INTERVAL_S:
            self._write_manifest()

    def _flush_latency(self) -> None:
        """Latencies are measurements, not plugin output: written column-wise, unvalidated."""
        if self.latency is None or not self._latencies:
            return
        table = pa.table(
            {"frame": self._latency_frames, "latency_s": self._latencies},
            schema=arrow_schema(FrameLatency),
        )
        self.latency.write_table(table)
        self.sketch.add(self._latencies)
        self._latency_frames, self._latencies = [], []

    def _write_manifest(self) -> None:
        self.manifest.committed_frame = self._flushed_through
        self._manifest_written = time.perf_counter()
        self.manifest.counts.update({name: w.count for name, w in self.writers.items()})
        self.manifest.seconds = round(time.perf_counter() - self._started, 6)
        write_manifest(self.run_dir, self.manifest)

    def close(self, status: RunStatus) -> None:
        """Close every log and write the final manifest. A write that fails (a full disk) still
        leaves the manifest saying the run failed and why, at the last commit that held."""
        failure: OSError | None = None
        try:
            for writer in self.writers.values():
                writer.close()
            self._flush_latency()
            if self.latency is not None:
                self.latency.close()
            if self.sinks is not None:
                self.sinks.close(read_records(self.writers[EVENTS.log].path, Event))
            if status == RunStatus.COMPLETED:
                for writer in [*self.writers.values(), *([self.latency] if self.latency is not None else [])]:
                    finish_log(writer.path, writer.model)
        except OSError as exc:
            failure = exc
            status = RunStatus.FAILED
            self.manifest.runtime["error"] = f"writing the logs failed: {exc}"
        if self.sketch.count:
            self.manifest.runtime.update(
                latency_p50_s=round(self.sketch.percentile(50), 4),
                latency_p95_s=round(self.sketch.percentile(95), 4),
                latency_max_s=round(self.sketch.max_s, 4),
            )
        if self._since_commit and failure is None:
            self._flushed_through = self._last
        self._since_commit = 0
        self.manifest.finish(status)
        self._write_manifest()
        if failure is not None:
            raise FormatError(
                f"{self.run_dir}: writing the logs failed ({failure}); the batches committed through "
                f"frame {self._flushed_through} are kept"
            ) from None
