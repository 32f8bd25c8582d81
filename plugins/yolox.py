"""`yolox`: COCO vehicles (car, bus, truck) from a YOLOX ONNX model through onnxruntime.

Letterbox to `input_size`, one forward pass, grid decoding, class-agnostic NMS over the three
vehicle classes (per-class NMS would leave a car box and a truck box on one vehicle), score
threshold. The model file is `model` (a path), else `model_name` in the models directory
(`$TRAFFIC3D_MODELS` or the user's cache; `traffic3d models fetch yolox-nano`). With
`outlines: foreground` a background model runs beside the network and each box gets the outline
of the foreground inside it (for the 3D box); with `outlines: box` (the default) it has none.
Needs the `yolox` extra (onnxruntime).
"""

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.detection.background import Background, outline_in_box
from traffic3d.core.detection.yolo import COCO_VEHICLES, decode, letterbox, nms
from traffic3d.core.errors import ConfigError, FormatError
from traffic3d.core.hooks import hookimpl
from traffic3d.core.models.store import model_path
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.schemas import Detection


class YoloxConfig(BaseModel):
    """The YOLOX detector's settings: the ONNX model, its input size, the score and NMS thresholds, threads,
    and how boxes are outlined."""

    model_config = ConfigDict(extra="forbid")
    model: ConfigPath | None = Field(
        None, description="the ONNX file; default: model_name in the models directory"
    )
    model_name: str = Field("yolox-nano", description="a known model to find in the models directory")
    input_size: int = Field(416, ge=32, multiple_of=32, description="network input side, pixels")
    score_min: float = Field(0.3, ge=0, le=1, description="objectness times class score to keep a box")
    nms_iou: float = Field(0.45, gt=0, le=1, description="largest IoU between two kept boxes")
    threads: int = Field(1, ge=1, description="onnxruntime intra-op threads")
    outlines: Literal["box", "foreground"] = Field(
        "box", description="outline each box by the foreground inside it"
    )


def open_session(path, threads: int):
    """An onnxruntime session over the model file on the CPU with `threads` threads; without onnxruntime it
    says which extra to install."""
    try:
        import onnxruntime as ort
    except ImportError:
        raise ConfigError("detector yolox needs onnxruntime: pip install 'traffic3d[yolox]'") from None
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    try:
        return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as exc:
        raise FormatError(
            f"model file {path} is not a model onnxruntime can load: {str(exc).splitlines()[0][:200]}"
        ) from None


class Yolox:
    """YOLOX vehicles, optionally outlined by a background model."""

    name = "yolox"
    config_model = YoloxConfig

    @staticmethod
    def resume_warmup_frames(config: YoloxConfig) -> int | None:
        """Boxes alone remember nothing; foreground outlines come from a background model that
        remembers every frame it saw, so a resume shows it the whole stream again."""
        return None if config.outlines == "foreground" else 0

    def __init__(self, config: YoloxConfig):
        self.config = config
        path = config.model or model_path(config.model_name)
        if not path.is_file():
            raise ConfigError(
                f"detector.yolox.model {path} does not exist; fetch one with: traffic3d models fetch "
                f"yolox-nano (into $TRAFFIC3D_MODELS or ~/.cache/traffic3d/models), or give its path"
            )
        self.session = open_session(path, config.threads)
        model_input = self.session.get_inputs()[0]
        self.input_name = model_input.name
        side = [d for d in model_input.shape[2:] if isinstance(d, int)]
        if side and any(d != config.input_size for d in side):
            raise ConfigError(
                f"detector.yolox.input_size {config.input_size}: the model {path} takes "
                f"{'x'.join(map(str, model_input.shape[2:]))} inputs; set input_size to {side[0]}"
            )

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.background = (
            Background(stream.width_px, stream.height_px, 0.5)
            if self.config.outlines == "foreground"
            else None
        )

    def infer(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The network's vehicle boxes (in the image's pixels), scores and classes, after NMS."""
        c = self.config
        blob, ratio = letterbox(image, c.input_size)
        (output,) = self.session.run(None, {self.input_name: blob})
        boxes, scores, classes = decode(output, c.input_size, ratio, COCO_VEHICLES, c.score_min)
        keep = nms(boxes, scores, c.nms_iou)
        return boxes[keep], scores[keep], classes[keep]

    @hookimpl
    def traffic3d_detect(self, frame, image):
        if image is None or image.ndim != 3 or 0 in image.shape[:2]:
            raise ConfigError(f"detector yolox: frame {frame.frame} has no colour image")
        boxes, scores, classes = self.infer(image)
        background = self.background
        mask = background.apply(image) if background is not None else None
        h, w = image.shape[:2]
        out = []
        for (x1, y1, x2, y2), score, cls in zip(boxes, scores, classes, strict=True):
            box = (
                float(np.clip(x1, 0, w - 1)),
                float(np.clip(y1, 0, h - 1)),
                float(np.clip(x2, 0, w - 1)),
                float(np.clip(y2, 0, h - 1)),
            )
            if box[2] - box[0] < 1 or box[3] - box[1] < 1:
                continue
            outline = None
            if background is not None and mask is not None:
                outline = outline_in_box(mask, box, background.scale)
            out.append(
                Detection(
                    frame=frame.frame,
                    box_px=box,
                    score=float(min(score, 1.0)),
                    class_name=COCO_VEHICLES[int(cls)],
                    contour_px=outline,
                )
            )
        return out


traffic3d_plugin = Yolox
