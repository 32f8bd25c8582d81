"""Batch work on Ray: a function over many inputs as Ray tasks, results in input order (what
`bench meva --engine ray` and batch runs use; each task writes its own run directory, only
small results travel)."""

from collections.abc import Callable, Sequence
from typing import Any

from traffic3d.core.errors import Traffic3dError
from traffic3d.core.fleet.runner import OBJECT_STORE_BYTES, ray_module


def map_on_ray(
    function: Callable[[Any], Any],
    items: Sequence[Any],
    local_cpus: int | None = None,
    address: str | None = None,
    cpus_per_task: float = 1.0,
) -> list[Any]:
    """[function(item) for item in items], each call a Ray task; a Ray started here is shut
    down after. A task's traffic3d error comes back as that error, with its one line."""
    ray = ray_module()
    started = not ray.is_initialized()
    if started:
        ray.init(
            address=address,
            num_cpus=None if address else local_cpus,
            object_store_memory=None if address else OBJECT_STORE_BYTES,
            include_dashboard=False,
            logging_level="ERROR",
            log_to_driver=False,
        )
    try:
        remote = ray.remote(num_cpus=cpus_per_task)(function)
        refs = [remote.remote(item) for item in items]
        try:
            return ray.get(refs)
        except ray.exceptions.RayTaskError as exc:
            cause = getattr(exc, "cause", None)
            if isinstance(cause, Traffic3dError):
                raise type(cause)(str(cause)) from None
            raise
    finally:
        if started:
            ray.shutdown()
