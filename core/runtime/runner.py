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
import pyarrow as pa

from traffic3d.core.errors import ConfigError, FormatError
from traffic3d.core.formats.camera_yaml import RUN_CAMERA
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.chain import Chain
from traffic3d.core.runtime.config import LoadedConfig, apply_overrides, validate_config
from traffic3d.core.runtime.eventlog import read_batches
from traffic3d.core.runtime.interrupts import RunInterrupted, few_collections, stop_on_signals
from traffic3d.core.runtime.log_feed import batch_feed, frames_window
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
from traffic3d.core.runtime.plugin_files import check_plugin_files
from traffic3d.core.runtime.progress import Progress
from traffic3d.core.runtime.run_logs import (
    LATENCY_LOG,
    LATENCY_RECORD,
    RunLogs,
    log_batches,
    log_path,
)
from traffic3d.core.runtime.stages import (
    BY_NAME,
    DETECTOR,
    FRAME_RECORD,
    FRAMES_LOG,
    PROJECTOR,
    STAGES,
    Stage,
    stages_from,
)
from traffic3d.core.runtime.stills import Stills, kept_frames, still_path
from traffic3d.core.sources import open_source
from traffic3d.schemas import FrameMeta


def _plugin_entries(loaded: LoadedConfig) -> dict[str, list[PluginEntry]]:
    return {
        stage.name: [
            PluginEntry(
                ref=c.spec.ref,
                name=c.spec.name,
                version=c.spec.version,
                origin=c.spec.origin,
                code_sha256=c.spec.code_sha256,
            )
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
    """Make `run_dir` ready for a new run: refuse one that holds a run or other files unless
    `force`, then remove only what a run writes there."""
    if run_dir.exists() and not run_dir.is_dir():
        raise ConfigError(f"-o {run_dir}: is a file, not a directory")
    if run_dir.is_dir() and not force:
        if (run_dir / MANIFEST).exists():
            raise ConfigError(
                f"{run_dir} already holds a run; choose another -o, add --force, or --resume it"
            )
        if any(run_dir.iterdir()):
            raise ConfigError(f"{run_dir} holds other files; choose an empty or new -o, or add --force")
    if run_dir.is_dir():
        for p in [*run_dir.glob("*.arrow"), *run_dir.glob("*.arrow.tmp"), run_dir / MANIFEST]:
            p.unlink(missing_ok=True)
        for frame in kept_frames(run_dir):  # the earlier run's pictures are not this one's
            still_path(run_dir, frame).unlink(missing_ok=True)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / ".traffic3d-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"-o {run_dir}: cannot write there ({exc.strerror or exc})") from None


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


def _source_feed(
    source, skip_through: int, warmup: int | None, detect_only
) -> Iterator[tuple[FrameMeta, np.ndarray]]:
    """The source's frames after `skip_through`; before it, the detector is shown its warm-up
    frames (all of them for `warmup` None) through `detect_only`."""
    for frame, image in source.frames():
        if frame.frame <= skip_through:
            if warmup is None or frame.frame > skip_through - warmup:
                detect_only(frame, image)
            continue
        yield frame, image


def _stamped(frames: Iterator[tuple[FrameMeta, object]], captured: dict[int, float], after: int = -1):
    """The frames, each one after `after` stamped with its capture time into `captured`."""
    for meta, image in frames:
        if meta.frame > after:
            captured[meta.frame] = time.perf_counter()
        yield meta, image


def run(loaded: LoadedConfig, run_dir: Path, force: bool = False, quiet: bool = False) -> Manifest:
    """Run the whole chain on the config's source into `run_dir`. With `detector.workers` > 1
    the detector runs in worker processes and its results come back through a reorder buffer."""
    _prepare_run_dir(run_dir, force)
    source = open_source(loaded.config.source)
    with source:
        manifest = _new_manifest(loaded, DETECTOR, None)
        manifest.source = _source_entry(source)
        stills = _stills(loaded, source, run_dir)
        logs = RunLogs(run_dir, manifest, STAGES, True, loaded.config.output.batch_frames, stills=stills)
        progress = Progress(getattr(source, "frames_total", None), quiet)
        _run_source(loaded, source, logs, run_dir, -1, progress, stills)
    return manifest


def _stills(loaded: LoadedConfig, source, run_dir: Path) -> Stills | None:
    """The run's stills for its page, if its config keeps them for this source (`output.stills`)."""
    c = loaded.config.output.stills
    if c.keep == "never" or (c.keep == "live" and not source.live):
        return None
    return Stills(run_dir, c.every_s, c.held_s, c.width_px)


def _kept(frames: Iterator[tuple[FrameMeta, np.ndarray]], stills: Stills | None):
    """The frames, each shown to the stills on its way (all of them as they are, without)."""
    if stills is None:
        yield from frames
        return
    for meta, image in frames:
        stills.see(meta, image)
        yield meta, image


def _run_source(
    loaded: LoadedConfig,
    source,
    logs: RunLogs,
    run_dir: Path,
    skip_through: int,
    progress: Progress | None = None,
    stills: Stills | None = None,
) -> None:
    """The whole chain on the source's frames after `skip_through` (each shown to `stills` on
    its way, where the run keeps them). A resumed run (its logs already cut to `skip_through`)
    first replays the stages after the detector from them and shows the detector its warm-up
    frames, in the same worker layout as the first part."""
    workers = loaded.config.detector.workers
    warmup = warmup_frames(loaded)
    captured: dict[int, float] = {}
    manifest = logs.manifest
    if workers == 1:
        chain = Chain(loaded.plugins, STAGES)
        chain.start(source.info.in_run(run_dir))
        _replay(chain, run_dir, skip_through, first=1)
        feed = _kept(_source_feed(source, skip_through, warmup, chain.detect_only), stills)
        try:
            _loop(chain, logs, _stamped(feed, captured), run_dir, captured=captured, progress=progress)
        finally:
            _record_source_notes(source, manifest, run_dir)
        return
    (detector,) = loaded.for_stage(DETECTOR)
    chain = Chain(loaded.plugins, STAGES[1:])
    chain.start(source.info.in_run(run_dir))
    _replay(chain, run_dir, skip_through, first=0)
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

    frames = parallel.run(
        _stamped(_kept(source.frames(), stills), captured, skip_through), skip_through, warmup
    )
    try:
        _loop(chain, logs, frames, run_dir, step, captured, progress)
    finally:
        stats = parallel.stats
        runtime = manifest.runtime
        runtime["workers"] = workers
        for key in ("dropped_frames", "failed_frames", "worker_restarts", "retried_frames"):
            runtime[key] = int(runtime.get(key, 0)) + getattr(stats, key)
        runtime["worker_messages"] = (list(runtime.get("worker_messages", [])) + stats.messages)[:20]
        _record_source_notes(source, manifest, run_dir)


def warmup_frames(loaded: LoadedConfig) -> int | None:
    """How many frames before a resume point the run's detector must see again (None: all)."""
    counts = []
    for chosen in loaded.for_stage(DETECTOR):
        value = getattr(chosen.spec.cls, "resume_warmup_frames", 0)
        counts.append(value(chosen.settings) if callable(value) else value)
    if any(n is None for n in counts):
        return None
    return max((int(n) for n in counts), default=0)


def _replay(chain: Chain, run_dir: Path, through: int, first: int) -> None:
    """Bring the chain's stages from `first` on to their state after frame `through`, by feeding
    them the frames and the log of the stage before them as the run kept them (a resumed run's
    logs, just cut to `through`), a batch at a time."""
    if through < 0 or first >= len(chain.stages):
        return
    upstream = STAGES[STAGES.index(chain.stages[first]) - 1]
    path = log_path(run_dir, upstream.log)
    frames = read_batches(log_path(run_dir, FRAMES_LOG), FRAME_RECORD)
    feed = batch_feed(frames, read_batches(path, upstream.record), upstream.record, -1, through, str(path))
    for frame, records in feed:
        chain.step(frame, records, first=first)


def _record_source_notes(source, manifest: Manifest, run_dir: Path) -> None:
    """Frames the source did not give (outages, damage), and the camera's moves away from its
    calibrated view and back (the view guard), into the manifest."""
    if source.gap_count:
        manifest.runtime["stream_gaps"] = list(source.gaps)
        manifest.runtime["stream_gap_count"] = source.gap_count
    guard = source.view_guard
    if guard is not None and guard.change_count:
        manifest.runtime["view_changes"] = list(guard.changes)
        manifest.runtime["view_change_count"] = guard.change_count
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
    check_plugin_files(src, src_dir)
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
    reused = (FRAMES_LOG, *(s.log for s in STAGES[: STAGES.index(upstream) + 1]))
    manifest.counts = {name: count for name, count in src.counts.items() if name in reused}
    chain = Chain(loaded.plugins, stages)
    logs = RunLogs(run_dir, manifest, stages, False, loaded.config.output.batch_frames)
    chain.start(_stream_info(src).in_run(run_dir))
    if PROJECTOR not in stages and (src_dir / RUN_CAMERA).is_file():  # the projector's camera, kept
        shutil.copyfile(src_dir / RUN_CAMERA, run_dir / RUN_CAMERA)
    for frame in kept_frames(src_dir):  # a live source's pictures, which its page draws from
        still_path(run_dir, frame).parent.mkdir(exist_ok=True)
        _link_or_copy(still_path(src_dir, frame), still_path(run_dir, frame))
    _loop(chain, logs, _log_feed(src_dir, src, upstream, -1, src.committed_frame), run_dir)
    return manifest


def _log_feed(run_dir: Path, manifest: Manifest, upstream: Stage, after: int, through: int | None):
    """The frames of a run's logs with `after < frame <= through`, each with the upstream stage's
    records for it, read a batch at a time (`log_feed.batch_feed`)."""
    return batch_feed(
        log_batches(run_dir, FRAMES_LOG, FRAME_RECORD, manifest),
        log_batches(run_dir, upstream.log, upstream.record, manifest),
        upstream.record,
        after,
        through,
        str(log_path(run_dir, upstream.log)),
    )


def _link_or_copy(src: Path, dst: Path) -> None:
    if not src.is_file():
        raise FormatError(f"log {src} does not exist")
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
    check_plugin_files(manifest, run_dir)
    loaded = validate_config(manifest.config, str(run_dir / MANIFEST), run_dir)
    if loaded.stage_hashes() != manifest.stage_hashes:
        raise ConfigError(f"{run_dir}: a plugin's version, code or settings changed since the run started")
    committed = manifest.committed_frame if manifest.committed_frame is not None else -1
    stages = stages_from(manifest.first_stage)
    with_frames = stages[0] is DETECTOR
    upstream = None if with_frames else STAGES[STAGES.index(stages[0]) - 1]
    # each log's rows through the committed frame, read and written again a batch at a time
    kept = {s.log: _through(log_batches(run_dir, s.log, s.record, manifest), committed) for s in stages}
    if with_frames:
        kept[FRAMES_LOG] = _through(log_batches(run_dir, FRAMES_LOG, FRAME_RECORD, manifest), committed)
        if log_path(run_dir, LATENCY_LOG).is_file():
            kept[LATENCY_LOG] = _through(
                read_batches(log_path(run_dir, LATENCY_LOG), LATENCY_RECORD, 0), committed
            )
    manifest.frames = _frames_through(run_dir, manifest, committed)
    manifest.status = RunStatus.RUNNING
    manifest.ended_at = None
    logs = RunLogs(run_dir, manifest, stages, with_frames, loaded.config.output.batch_frames, kept)
    if upstream is None:  # the detector is resumed: the frames come from the source again
        source = open_source(loaded.config.source)
        with source:
            _run_source(loaded, source, logs, run_dir, committed)
        return manifest
    chain = Chain(loaded.plugins, stages)
    chain.start(_stream_info(manifest).in_run(run_dir))
    _loop(
        chain,
        logs,
        _after_replay(chain, _log_feed(run_dir, manifest, upstream, -1, None), committed),
        run_dir,
    )
    return manifest


def _after_replay(chain: Chain, feed, through: int):
    """The frames of `feed` after `through`; those before are stepped through the chain unlogged,
    to bring its stages to their state after `through` (a resumed rerun)."""
    for frame, records in feed:
        if frame.frame <= through:
            chain.step(frame, records)
        else:
            yield frame, records


def _through(batches: Iterator[pa.RecordBatch], frame: int) -> Iterator[pa.RecordBatch]:
    """The batches' rows up to and including `frame`."""
    for batch in batches:
        yield frames_window(batch, -1, frame)


def _frames_through(run_dir: Path, manifest: Manifest, through: int) -> int:
    """How many frames of the run's frames log are at or before `through`."""
    batches = log_batches(run_dir, FRAMES_LOG, FRAME_RECORD, manifest)
    return sum(frames_window(batch, -1, through).num_rows for batch in batches)
