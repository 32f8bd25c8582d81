"""A detector shared by many cameras: named Ray actors, each holding one instance of a
stateless detector plugin (its model loaded once, on its GPU when it reserves one), called
through its own plugin manager like any detector.

The actors are named `traffic3d-detector-<pool>-<k>` and found again by every camera that
names the same pool, so the cameras of a fleet share them. A camera keeps one frame in flight
(it waits for each frame's detections: files wait, as in a run; a live source drops what it
cannot keep up with and counts it). The pool's detector sees the first camera's stream; the
others must have the same image size.
"""

from pathlib import Path

import pluggy

from traffic3d.core import hooks
from traffic3d.core.errors import ConfigError
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.loader import resolve_for_stage
from traffic3d.core.runtime.stages import DETECTOR


def ensure_pool(ray, config) -> list:
    """The pool's actors (a `ray_pool` plugin's settings), created by the first caller and found
    by the rest. The fleet's driver creates them before its cameras start, so that they live as
    long as the fleet rather than as long as the first camera."""
    actor = ray.remote(PooledDetector)
    return [
        actor.options(
            name=f"traffic3d-detector-{config.pool}-{k}",
            get_if_exists=True,
            num_cpus=config.num_cpus,
            num_gpus=config.num_gpus,
        ).remote(config.detector, config.settings, config.base_dir or ".")
        for k in range(config.size)
    ]


class PooledDetector:
    """The actor's body: one detector plugin, started once."""

    def __init__(self, ref: str, settings: dict, base_dir: str):
        spec = resolve_for_stage(ref, DETECTOR, Path(base_dir))
        if getattr(spec.cls, "resume_warmup_frames", 0) is None:
            raise ConfigError(
                f"detector '{ref}' keeps a model of each stream (resume_warmup_frames): it cannot be pooled"
            )
        plugin = spec.cls(spec.config_model.model_validate(settings, context={"base_dir": Path(base_dir)}))
        self.pm = pluggy.PluginManager(hooks.PROJECT)
        self.pm.add_hookspecs(hooks)
        self.pm.register(plugin, name=f"detector:{spec.name}")
        self.size: tuple[int, int] | None = None
        self.frames = 0

    def start(self, source: str, fps: float, width_px: int, height_px: int) -> None:
        """Start the pooled detector on the first camera's stream; a later camera must have the same frame
        size."""
        if self.size is None:
            self.pm.hook.traffic3d_stream_start(stream=StreamInfo(source, fps, width_px, height_px))
            self.size = (width_px, height_px)
        elif self.size != (width_px, height_px):
            raise ConfigError(
                f"detector pool: {source} is {width_px}x{height_px}, the pool's detector serves "
                f"{self.size[0]}x{self.size[1]}"
            )

    def detect(self, frame, image) -> list:
        """The detections of one camera's frame."""
        self.frames += 1
        return self.pm.hook.traffic3d_detect(frame=frame, image=image)

    def served(self) -> int:
        """How many frames this actor has detected on."""
        return self.frames
