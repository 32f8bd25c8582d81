"""Measure a single-threaded stage on one core: a spawned child process pinned to one CPU, with
BLAS and OpenMP limited to one thread, so that neither scheduler migrations nor idle BLAS threads
enter the figure. The child runs the measurement `repeats` times; every pass is returned."""

import multiprocessing
import os
from collections.abc import Callable

_ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def on_one_core(measure: Callable[..., dict], *args, repeats: int = 3) -> list[dict]:
    """`measure(*args)` `repeats` times in one pinned child; `measure` must be importable (a
    module-level function) and return a picklable result."""
    saved = {k: os.environ.get(k) for k in _ONE_THREAD}
    os.environ.update(_ONE_THREAD)  # the spawned child reads these before it imports numpy
    try:
        with multiprocessing.get_context("spawn").Pool(1) as pool:
            return pool.apply(_pinned, (measure, args, repeats))
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _pinned(measure: Callable[..., dict], args: tuple, repeats: int) -> list[dict]:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    return [measure(*args) for _ in range(repeats)]
