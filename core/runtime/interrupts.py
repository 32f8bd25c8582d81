"""Stopping a run cleanly: SIGINT and SIGTERM become a flag the frame loop reads, and the
error the CLI turns into exit code 128 + the signal's number; and fewer garbage collections
while frames stream through."""

import gc
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from traffic3d.core.errors import Traffic3dError


class RunInterrupted(Traffic3dError):
    """The run was stopped by a signal; its logs are closed and resumable."""

    def __init__(self, signum: int, run_dir: Path, committed_frame: int | None):
        self.signum = signum
        name = signal.Signals(signum).name
        super().__init__(
            f"interrupted by {name}; logs of {run_dir} closed after frame {committed_frame}; "
            f"continue with: traffic3d run --resume {run_dir}"
        )


@contextmanager
def stop_on_signals() -> Iterator[list[int]]:
    """Turn SIGINT and SIGTERM into a flag the loop reads after each frame."""
    received: list[int] = []
    if not _in_main_thread():
        yield received
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(signum: int, _frame: object) -> None:
        received.append(signum)

    for s in previous:
        signal.signal(s, handler)
    try:
        yield received
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextmanager
def few_collections() -> Iterator[None]:
    """Collect young objects less often while frames stream through.

    Each frame allocates dozens of records, none of them in reference cycles; Python's default
    (a collection every 700 allocations) then spends a fifth of a light chain's time in the
    cycle collector. Memory stays bounded: records are freed by reference counting.
    """
    previous = gc.get_threshold()
    gc.set_threshold(50_000, *previous[1:])
    try:
        yield
    finally:
        gc.set_threshold(*previous)


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()
