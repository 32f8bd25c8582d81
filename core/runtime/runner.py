"""Runs a chain over a source or over an earlier run's log, writing the event log.

Three entry points share one loop:
* `run`: source -> every stage.
* `rerun`: an earlier run's log of the stage before `--from` -> the stages from there on.
* `resume`: continue a killed run after its last committed frame.

Records of a frame reach the logs only after every stage has handled that frame; every
`batch_frames` frames the logs are flushed and the manifest names the frame they all reach.
SIGINT and SIGTERM stop the loop after the current frame, flush, close and raise
`RunInterrupted`.
"""

import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from traffic3d.core.errors import ConfigError, FormatError
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.chain import Chain
from traffic3d.core.runtime.config import LoadedConfig, apply_overrides, validate_config
from traffic3d.core.runtime.eventlog import read_table, records_by_frame
from traffic3d.core.runtime.interrupts import RunInterrupted, few_collections, stop_on_signals
from traffic3d.core.runtime.manifest import (
    MANIFEST,
    Manifest,
    PluginEntry,
    RunStatus,
    SourceEntry,
    read_manifest,
    write_manifest,
)
from traffic3d.core.runtime.parallel import ParallelDetector
from traffic3d.core.runtime.progress import Progress
from traffic3d.core.runtime.run_logs import RunLogs, log_path
from traffic3d.core.runtime.stages import (
    BY_NAME,
    DETECTOR,
    FRAME_RECORD,
    FRAMES_LOG,
    STAGES,
    Stage,
    stages_from,
)
from traffic3d.core.sources import open_source
from traffic3d.schemas import FrameMeta


def _plugin_entries(loaded: LoadedConfig) -> dict[str, list[PluginEntry]]:
    return {
        stage.name: [
            PluginEntry(ref=c.spec.ref, name=c.spec.name, version=c.spec.version, origin=c.spec.origin)
            for c in loaded.for_stage(stage)
        ]
        for stage in STAGES
    }


def _new_manifest(loaded: LoadedConfig, first_stage: Stage, reused_from: Path | None) -> Manifest:
    return Manifest(
        config=loaded.resolved(),
        config_file=loaded.origin,
        plugins=_plugin_entries(loaded),
        stage_hashes=loaded.stage_hashes(),
        first_stage=first_stage.name,
        reused_from=str(reused_from) if reused_from else None,
    )


def _prepare_run_dir(run_dir: Path, force: bool) -> None:
    if (run_dir / MANIFEST).exists():
        if not force:
            raise ConfigError(
                f"{run_dir} already holds a run; choose another -o, add --force, or --resume it"
            )
        for p in run_dir.glob("*.arrow"):
            p.unlink()
    run_dir.mkdir(parents=True, exist_ok=True)


def _loop(
    chain: Chain,
    logs: RunLogs,
    feed: Iterator[tuple[FrameMeta, object]],
    run_dir: Path,
    step=None,
    captured: dict[int, float] | None = None,
    progress: Progress | None = None,
) -> None:
    """Drive every frame of `feed` through the chain into the logs; handle stop and failure.
    `captured` holds each frame's capture time, for its capture-to-events latency."""
    last: FrameMeta | None = None
    step = step or chain.step
    with stop_on_signals() as received, few_collections():
        try:
            for frame, upstream in feed:
                outputs = step(frame, upstream)
                latency = None
                if captured is not None:
                    latency = time.perf_counter() - captured.pop(frame.frame, time.perf_counter())
                logs.add(frame, outputs, latency)
                last = frame
                if progress is not None:
                    progress.tick()
                if received:
                    break
            if not received:
                logs.add_events(chain.end(last))
        except BaseException:
            logs.close(RunStatus.FAILED)
            raise
        finally:
            if progress is not None:
                progress.close()
        if received:
            logs.close(RunStatus.INTERRUPTED)
            raise RunInterrupted(received[0], run_dir, logs.manifest.committed_frame)
        logs.close(RunStatus.COMPLETED)


def _source_feed(source, skip_through: int, chain: Chain) -> Iterator[tuple[FrameMeta, np.ndarray]]:
    """The source's frames after `skip_through`; the detector's warm-up frames before it."""
    warmup = chain.warmup_frames()
    for frame, image in source.frames():
        if frame.frame <= skip_through:
            if frame.frame > skip_through - warmup:
                chain.detect_only(frame, image)
            continue
        yield frame, image


def _log_feed(run_dir: Path, upstream: Stage | None, frames_dir: Path, after: int, through: int | None):
    """Frames (and the upstream stage's records for each) from logs, for `after < frame <= through`."""
    frames_table = _frames_window(read_table(log_path(frames_dir, FRAMES_LOG), FRAME_RECORD), after, through)
    metas = records_by_frame(frames_table, FRAME_RECORD, frames_table.column("frame").to_pylist())
    frames = [m[0] for m in metas]
    table = _frames_window(read_table(log_path(run_dir, upstream.log), upstream.record), after, through)
    yield from zip(frames, records_by_frame(table, upstream.record, [f.frame for f in frames]), strict=True)


def _frames_window(table, after: int, through: int | None):
    mask = pc.greater(table.column("frame"), after)
    if through is not None:
        mask = pc.and_(mask, pc.less_equal(table.column("frame"), through))
    return table.filter(mask)


def _stamped(frames: Iterator[tuple[FrameMeta, object]], captured: dict[int, float]):
    for meta, image in frames:
        captured[meta.frame] = time.perf_counter()
        yield meta, image


def run(loaded: LoadedConfig, run_dir: Path, force: bool = False, quiet: bool = False) -> Manifest:
    """Run the whole chain on the config's source into `run_dir`. With `detector.workers` > 1
    the detector runs in worker processes and its results come back through a reorder buffer."""
    _prepare_run_dir(run_dir, force)
    source = open_source(loaded.config.source)
    workers = loaded.config.detector.workers
    captured: dict[int, float] = {}
    progress = Progress(getattr(source, "frames_total", None), quiet)
    with source:
        manifest = _new_manifest(loaded, DETECTOR, None)
        manifest.source = _source_entry(source)
        logs = RunLogs(run_dir, manifest, STAGES, True, loaded.config.output.batch_frames)
        if workers == 1:
            chain = Chain(loaded, STAGES)
            chain.start(source.info)
            _loop(
                chain,
                logs,
                _stamped(_source_feed(source, -1, chain), captured),
                run_dir,
                captured=captured,
                progress=progress,
            )
            return manifest
        (detector,) = loaded.for_stage(DETECTOR)
        chain = Chain(loaded, STAGES[1:])
        chain.start(source.info)
        parallel = ParallelDetector(
            detector.spec.canonical_ref,
            loaded.base_dir,
            detector.settings_json(),
            source.info,
            workers,
            source.live,
        )

        def step(frame: FrameMeta, detections: list) -> list[list]:
            return [detections, *chain.step(frame, detections)]

        try:
            _loop(
                chain,
                logs,
                parallel.run(_stamped(source.frames(), captured)),
                run_dir,
                step,
                captured,
                progress,
            )
        finally:
            stats = parallel.stats
            manifest.runtime.update(
                workers=workers,
                dropped_frames=stats.dropped_frames,
                failed_frames=stats.failed_frames,
                worker_restarts=stats.worker_restarts,
                retried_frames=stats.retried_frames,
                worker_messages=stats.messages[:20],
            )
            _record_gaps(source, manifest, run_dir)
    return manifest


def _record_gaps(source, manifest: Manifest, run_dir: Path) -> None:
    """A live source's reconnections, into the manifest."""
    gaps = getattr(source, "gaps", None)
    if gaps:
        manifest.runtime["stream_gaps"] = gaps[:100]
    write_manifest(run_dir, manifest)


def _source_entry(source) -> SourceEntry:
    i = source.info
    return SourceEntry(
        description=source.description,
        fps=i.fps,
        width_px=i.width_px,
        height_px=i.height_px,
        live=source.live,
    )


def _stream_info(manifest: Manifest) -> StreamInfo:
    s = manifest.source
    if s is None:
        raise FormatError("manifest names no source")
    return StreamInfo(s.description, s.fps, s.width_px, s.height_px)


def rerun(
    src_dir: Path, from_stage: str, run_dir: Path, overrides: list[str], force: bool = False
) -> Manifest:
    """Recompute the stages from `from_stage` on, reading the upstream stage's log of `src_dir`."""
    if from_stage not in BY_NAME or from_stage == DETECTOR.name:
        raise ConfigError(f"--from {from_stage}: choose tracker, projector or events")
    src = read_manifest(src_dir)
    if src.committed_frame is None:
        raise FormatError(f"{src_dir}: the run committed no frame; nothing to rerun from")
    raw = apply_overrides(src.config, overrides)
    loaded = validate_config(raw, str(src_dir / MANIFEST), src_dir)
    stages = stages_from(from_stage)
    upstream = STAGES[STAGES.index(stages[0]) - 1]
    new_hashes = loaded.stage_hashes()
    if new_hashes[upstream.name] != src.stage_hashes.get(upstream.name):
        raise ConfigError(
            f"the overrides change the {upstream.name} stage or one before it; "
            f"rerun --from an earlier stage (or run the config again)"
        )
    if run_dir.resolve() == src_dir.resolve():
        raise ConfigError("rerun needs a new run directory (-o), the source run is kept as it was")
    _prepare_run_dir(run_dir, force)
    for stage in (None, *STAGES[: STAGES.index(upstream) + 1]):
        name = FRAMES_LOG if stage is None else stage.log
        _link_or_copy(log_path(src_dir, name), log_path(run_dir, name))
    manifest = _new_manifest(loaded, stages[0], src_dir)
    manifest.source = src.source
    chain = Chain(loaded, stages)
    logs = RunLogs(run_dir, manifest, stages, False, loaded.config.output.batch_frames)
    chain.start(_stream_info(src))
    _loop(chain, logs, _log_feed(run_dir, upstream, run_dir, -1, src.committed_frame), run_dir)
    return manifest


def _link_or_copy(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


def resume(run_dir: Path) -> Manifest:
    """Continue a killed or interrupted run after the last frame committed to every log."""
    manifest = read_manifest(run_dir)
    if manifest.status == RunStatus.COMPLETED:
        raise ConfigError(f"{run_dir}: the run is complete; nothing to resume")
    if manifest.source is not None and manifest.source.live:
        raise ConfigError(f"{run_dir}: a live source ({manifest.source.description}) cannot be resumed")
    loaded = validate_config(manifest.config, str(run_dir / MANIFEST), run_dir)
    if loaded.stage_hashes() != manifest.stage_hashes:
        raise ConfigError(f"{run_dir}: a plugin's version or settings changed since the run started")
    committed = manifest.committed_frame if manifest.committed_frame is not None else -1
    first = BY_NAME[manifest.first_stage]
    stages = stages_from(first.name)
    with_frames = first is DETECTOR
    carried = {}
    for name, model in ([(FRAMES_LOG, FRAME_RECORD)] if with_frames else []) + [
        (s.log, s.record) for s in stages
    ]:
        table = read_table(log_path(run_dir, name), model)
        carried[name] = table.filter(pc.less_equal(table.column("frame"), committed))
    manifest.frames = _count_frames(run_dir, committed)
    manifest.status = RunStatus.RUNNING
    manifest.ended_at = None
    chain = Chain(loaded, stages)
    logs = RunLogs(run_dir, manifest, stages, with_frames, loaded.config.output.batch_frames, carried)
    stream = _stream_info(manifest)
    chain.start(stream)
    replay_first = 1 if with_frames else 0
    upstream = STAGES[STAGES.index(stages[replay_first]) - 1] if replay_first < len(stages) else None
    if upstream is not None and committed >= 0:
        for frame, records in _log_feed(run_dir, upstream, run_dir, -1, committed):
            chain.step(frame, records, first=replay_first)
    if with_frames:
        source = open_source(loaded.config.source)
        with source:
            _loop(chain, logs, _source_feed(source, committed, chain), run_dir)
    else:
        _loop(chain, logs, _log_feed(run_dir, upstream, run_dir, committed, None), run_dir)
    return manifest


def _count_frames(run_dir: Path, committed: int) -> int:
    table = read_table(log_path(run_dir, FRAMES_LOG), FRAME_RECORD)
    return int(pc.sum(pc.less_equal(table.column("frame"), committed)).as_py() or 0)
