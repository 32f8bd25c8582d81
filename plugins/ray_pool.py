"""`ray_pool`: the detector of a shared pool of Ray actors (`core/fleet/detector_pool.py`), so
that the cameras of a fleet share a few model instances, on GPUs where there are some.

    detector:
      plugin: ray_pool
      ray_pool: {detector: yolox, settings: {model: ..., score_min: 0.3}, pool: city, size: 2, num_gpus: 0.5}

The pooled detector must be stateless across frames (yolox, replay; not bgsub). Frames go to
the pool one at a time per camera, round robin over its actors. Outside a fleet, the plugin
starts a local Ray.
"""

import itertools

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from traffic3d.core.errors import ConfigError
from traffic3d.core.hooks import hookimpl


class RayPoolConfig(BaseModel):
    """A pool of Ray actors each holding one detector model, shared by every camera that names the pool."""

    model_config = ConfigDict(extra="forbid")
    detector: str = Field(description="the pooled detector plugin: a name or a .py file")
    settings: dict = Field(default_factory=dict, description="the pooled detector's own settings")
    pool: str = Field(
        "default", pattern=r"^[A-Za-z0-9_.-]{1,64}$", description="cameras naming one pool share it"
    )
    size: int = Field(1, ge=1, le=256, description="detector actors in the pool")
    num_gpus: float = Field(0.0, ge=0, description="GPUs each detector actor reserves")
    num_cpus: float = Field(1.0, gt=0, description="CPUs each detector actor reserves")
    base_dir: str = Field("", description="(set from the config's folder) where a detector file is found")

    @field_validator("base_dir")
    @classmethod
    def _from_context(cls, value: str, info: ValidationInfo) -> str:
        return value or str((info.context or {}).get("base_dir") or "")

    @field_validator("detector")
    @classmethod
    def _not_itself(cls, value: str) -> str:
        if value == "ray_pool":
            raise ValueError("a pool cannot pool itself")
        return value


class RayPoolDetector:
    """Sends each frame to the named pool's detector actors (starting the pool if it is the first camera to
    name it) and returns their detections."""

    name = "ray_pool"
    config_model = RayPoolConfig

    def __init__(self, config: RayPoolConfig):
        self.config = config
        self.actors: list = []

    @hookimpl
    def traffic3d_stream_start(self, stream):
        from traffic3d.core.fleet.detector_pool import ensure_pool
        from traffic3d.core.fleet.runner import OBJECT_STORE_BYTES, ray_module

        ray = ray_module()
        if not ray.is_initialized():
            ray.init(
                object_store_memory=OBJECT_STORE_BYTES,
                include_dashboard=False,
                logging_level="ERROR",
                log_to_driver=False,
            )
        self.actors = ensure_pool(ray, self.config)
        try:
            ray.get(
                [
                    a.start.remote(stream.source, stream.fps, stream.width_px, stream.height_px)
                    for a in self.actors
                ]
            )
        except ray.exceptions.RayTaskError as exc:
            cause = getattr(exc, "cause", None)
            raise ConfigError(str(cause).splitlines()[0] if cause else str(exc).splitlines()[0]) from None
        self._next = itertools.cycle(self.actors)
        self._ray = ray

    @hookimpl
    def traffic3d_detect(self, frame, image):
        return self._ray.get(next(self._next).detect.remote(frame, image))

    @hookimpl
    def traffic3d_stream_end(self, last_frame):
        self.actors = []


traffic3d_plugin = RayPoolDetector
