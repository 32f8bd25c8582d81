"""Frame-parallel detection: N worker processes, a bounded pool of shared-memory frame slots,
and a reorder buffer that releases results strictly in frame order.

Frames go to the workers round-robin (frame i to worker i mod N, so a stateful detector such as
a background model sees a regular stream), each through a shared-memory slot rather than a
pickled copy. At most `slots` frames are in flight; when none is free, a file source waits
(it never drops a frame) and a live source drops the new frame and counts it. A worker that dies
is reported and replaced; the frames it held are retried once on the new worker, and a frame
that fails twice is released with no detections and counted as failed.
"""

import multiprocessing as mp
import os
import queue
import sys
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np

from traffic3d.core.hooks import StreamInfo
from traffic3d.schemas import Detection, FrameMeta

PARENT_CHECK_S = 0.5
"""How often an idle worker looks whether the run that started it is still alive."""


@dataclass
class ParallelStats:
    """What the parallel detector did: workers, frames dropped (live sources), frames failed and retried, and
    worker restarts, with their messages."""

    workers: int
    dropped_frames: int = 0
    failed_frames: int = 0
    worker_restarts: int = 0
    retried_frames: int = 0
    messages: list[str] = field(default_factory=list)


def _worker(
    index: int,
    ref: str,
    base_dir: str,
    settings: dict,
    stream: tuple,
    shm_name: str,
    shape: tuple,
    jobs,
    results,
    parent_pid: int,
) -> None:
    """One worker: its own plugin manager holding one instance of the detector, frames from its
    job queue, detections back. Ctrl-C reaches the whole process group; the main process decides
    when workers stop, and a worker whose parent died (SIGKILL) stops by itself."""
    import os
    import signal

    import pluggy

    from traffic3d.core import hooks
    from traffic3d.core.runtime.loader import resolve

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    spec = resolve(ref, Path(base_dir))
    plugin = spec.cls(spec.config_model.model_validate(settings, context={"base_dir": Path(base_dir)}))
    pm = pluggy.PluginManager(hooks.PROJECT)
    pm.add_hookspecs(hooks)
    pm.register(plugin, name=f"detector:{spec.name}")
    memory = shared_memory.SharedMemory(name=shm_name)
    pool = np.ndarray(shape, dtype=np.uint8, buffer=memory.buf)
    try:
        pm.hook.traffic3d_stream_start(stream=StreamInfo(*stream))
        while True:
            try:
                job = jobs.get(timeout=PARENT_CHECK_S)
            except queue.Empty:
                if os.getppid() != parent_pid:
                    return  # the run was killed: nobody will read what this worker makes
                continue
            if job is None:
                break
            slot, meta, h, w = job
            try:
                detections = pm.hook.traffic3d_detect(frame=meta, image=pool[slot, :h, :w])
                results.put((index, slot, meta.frame, detections, None))
            except Exception as exc:  # a plugin bug: report it with the frame, keep serving
                results.put((index, slot, meta.frame, None, f"{type(exc).__name__}: {exc}"))
    finally:
        try:
            pm.hook.traffic3d_stream_end(last_frame=None)
        finally:
            del pool
            memory.close()


class ParallelDetector:
    """A detector run in worker processes: frames go out with their indices and come back in frame order
    through a bounded reorder buffer; a file source never drops a frame, a live one drops and counts those it
    cannot keep up with, and a dead worker is restarted and its frames retried."""

    def __init__(
        self,
        ref: str,
        base_dir: Path,
        settings: dict,
        stream: StreamInfo,
        workers: int,
        live: bool,
        slots: int | None = None,
    ):
        self.ref, self.base_dir, self.settings = ref, str(base_dir), settings
        self.stream = (stream.source, stream.fps, stream.width_px, stream.height_px)
        self.n = workers
        self.live = live
        self.slots = slots or 2 * workers + 2
        self.shape = (self.slots, stream.height_px, stream.width_px, 3)
        self.memory = shared_memory.SharedMemory(create=True, size=int(np.prod(self.shape)))
        self.pool = np.ndarray(self.shape, dtype=np.uint8, buffer=self.memory.buf)
        self.ctx = mp.get_context("spawn")
        self.results = self.ctx.Queue()
        self.jobs = [self.ctx.Queue() for _ in range(workers)]
        self.procs = [self._start(i) for i in range(workers)]
        self.free = list(range(self.slots))
        self.in_flight: dict[int, tuple[int, FrameMeta, int]] = {}  # slot -> (worker, meta, attempts)
        self.stats = ParallelStats(workers)

    def _start(self, index: int):
        proc = self.ctx.Process(
            target=_worker,
            daemon=True,
            args=(
                index,
                self.ref,
                self.base_dir,
                self.settings,
                self.stream,
                self.memory.name,
                self.shape,
                self.jobs[index],
                self.results,
                os.getpid(),
            ),
        )
        proc.start()
        return proc

    def _dispatch(self, slot: int, meta: FrameMeta, attempts: int) -> None:
        worker = meta.frame % self.n
        h, w = meta.height_px, meta.width_px
        self.in_flight[slot] = (worker, meta, attempts)
        self.jobs[worker].put((slot, meta, h, w))

    def _collect(self, done: dict[int, list[Detection]], timeout: float) -> None:
        try:
            _, slot, frame, detections, error = self.results.get(timeout=timeout)
        except queue.Empty:
            self._check_workers(done)
            return
        self.in_flight.pop(slot)
        if error is not None:
            self.stats.failed_frames += 1
            self.stats.messages.append(f"frame {frame}: detector raised {error}")
            detections = []
        done[frame] = detections
        self.free.append(slot)

    def _check_workers(self, done: dict[int, list[Detection]]) -> None:
        for i, proc in enumerate(self.procs):
            if proc.is_alive():
                continue
            self.stats.worker_restarts += 1
            self.stats.messages.append(f"detector worker {i} died (exit code {proc.exitcode}); restarted")
            print(f"traffic3d: {self.stats.messages[-1]}", file=sys.stderr)
            self.jobs[i] = self.ctx.Queue()
            self.procs[i] = self._start(i)
            for slot, (worker, meta, attempts) in list(self.in_flight.items()):
                if worker != i:
                    continue
                if attempts >= 1:  # it already failed once: give up on this frame
                    del self.in_flight[slot]
                    self.free.append(slot)
                    self.stats.failed_frames += 1
                    done[meta.frame] = []
                else:
                    self.stats.retried_frames += 1
                    self._dispatch(slot, meta, attempts + 1)

    def run(
        self,
        frames: Iterator[tuple[FrameMeta, np.ndarray]],
        skip_through: int = -1,
        warmup: int | None = 0,
    ) -> Iterator[tuple[FrameMeta, list[Detection]]]:
        """Detections for each frame after `skip_through`, in frame order (dropped frames are
        skipped). Of the frames before it, the last `warmup` (all for None) still go to their
        worker, as in the run being resumed, and their detections are dropped."""
        order: deque[FrameMeta] = deque()
        done: dict[int, list[Detection]] = {}
        try:
            for meta, image in frames:
                if warmup is not None and meta.frame <= skip_through - warmup:
                    continue
                if not self.free:
                    if self.live:
                        self._collect(done, timeout=0.0)
                    while not self.free and not self.live:
                        self._collect(done, timeout=0.05)
                if not self.free:
                    self.stats.dropped_frames += 1
                    continue
                slot = self.free.pop()
                h, w = image.shape[:2]
                self.pool[slot, :h, :w] = image
                self._dispatch(slot, meta, 0)
                order.append(meta)
                while self._results_waiting():
                    self._collect(done, timeout=0.0)
                while order and order[0].frame in done:
                    m = order.popleft()
                    detections = done.pop(m.frame)
                    if m.frame > skip_through:
                        yield m, detections
            while order:
                while order[0].frame not in done:
                    self._collect(done, timeout=0.05)
                m = order.popleft()
                detections = done.pop(m.frame)
                if m.frame > skip_through:
                    yield m, detections
        finally:
            self.close()

    def _results_waiting(self) -> bool:
        try:
            return not self.results.empty()
        except (OSError, ValueError):
            return False

    def close(self) -> None:
        """Stop the workers (killing any that do not stop within 5 s) and free the shared frame slots."""
        for q, proc in zip(self.jobs, self.procs, strict=True):
            if proc.is_alive():
                q.put(None)
        deadline = time.monotonic() + 5
        for proc in self.procs:
            proc.join(timeout=max(0.1, deadline - time.monotonic()))
            if proc.is_alive():
                proc.terminate()
        del self.pool
        self.memory.close()
        self.memory.unlink()
