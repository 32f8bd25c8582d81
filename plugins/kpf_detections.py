"""`kpf_detections`: the annotated boxes of a KPF file (MEVA) as a detector would report them,
without identities, so that a real tracker has to follow them.

With `degrade: true` (the default) the boxes go through the detector noise model of
`core/detection/degraded_boxes.py` (misses in runs, non-maximum suppression of overlapping
boxes, edge jitter, short-lived false boxes), seeded so that a rerun gives the same boxes; with
`degrade: false` they are reported exactly. `bench meva --perception degraded` runs it with the
`deepsort` tracker.

The model follows the stream frame by frame: a resume replays every frame before the resume
point (`resume_warmup_frames = None`), so the resumed boxes equal the uninterrupted ones.
"""

from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.detection.degraded_boxes import BoxDegrader, DegradeParams
from traffic3d.core.formats.kpf import boxes_by_frame
from traffic3d.core.hooks import hookimpl
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.schemas import Detection

_DEFAULTS = DegradeParams()


class KpfDetectionsConfig(BaseModel):
    """Which annotated KPF boxes to report as detections, and whether to pass them through the detector error
    model."""

    model_config = ConfigDict(extra="forbid")
    geom: ConfigPath = Field(description="the KPF geom.yml (per-frame boxes)")
    types: ConfigPath = Field(description="the KPF types.yml (object types)")
    object_types: list[str] = Field(default_factory=lambda: ["vehicle"], description="types to report")
    class_name: str = Field("car", description="class given to the reported boxes")
    degrade: bool = Field(True, description="pass the boxes through the detector noise model")
    jitter_of_size: float = Field(
        _DEFAULTS.jitter_of_size, ge=0, le=0.5, description="edge noise, a share of the box's size"
    )
    miss_share: float = Field(_DEFAULTS.miss_share, ge=0, lt=1, description="share of frames missed")
    miss_run_s: float = Field(_DEFAULTS.miss_run_s, gt=0, description="mean length of a run of misses")
    nms_iou: float = Field(
        _DEFAULTS.nms_iou, gt=0, le=1, description="overlapping boxes keep only the largest"
    )
    false_per_frame: float = Field(
        _DEFAULTS.false_per_frame, ge=0, le=10, description="false boxes born a frame"
    )
    false_life_frames: float = Field(
        _DEFAULTS.false_life_frames, ge=1, description="mean frames a false box lasts"
    )
    seed: int = Field(0, ge=0, description="seed of the noise")

    def params(self) -> DegradeParams:
        """The detector error model's parameters."""
        return DegradeParams(
            jitter_of_size=self.jitter_of_size,
            miss_share=self.miss_share,
            miss_run_s=self.miss_run_s,
            nms_iou=self.nms_iou,
            false_per_frame=self.false_per_frame,
            false_life_frames=self.false_life_frames,
            seed=self.seed,
        )


class KpfDetections:
    """Annotated boxes as detections: exact, or as a detector errs."""

    name = "kpf_detections"
    config_model = KpfDetectionsConfig
    resume_warmup_frames = None  # the noise model's state follows the stream from its start

    def __init__(self, config: KpfDetectionsConfig):
        self.config = config
        self.by_frame = boxes_by_frame(config.geom, config.types, set(config.object_types))
        self.degrader: BoxDegrader | None = None

    @hookimpl
    def traffic3d_stream_start(self, stream):
        if self.config.degrade:
            self.degrader = BoxDegrader(self.config.params(), stream.fps, stream.width_px, stream.height_px)

    @hookimpl
    def traffic3d_detect(self, frame, image):
        objects = self.by_frame.get(frame.frame, [])
        boxes = [box for _, box in objects] if self.degrader is None else self.degrader.frame(objects)
        return [
            Detection(frame=frame.frame, box_px=box, score=0.9, class_name=self.config.class_name)
            for box in boxes
        ]


traffic3d_plugin = KpfDetections
