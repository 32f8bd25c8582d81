"""`maskrcnn`: the paper's detector, torchvision's Mask R-CNN (ResNet-50 FPN, COCO).

Keeps car, bus and truck; turns each instance mask into an outline polygon (for the 3D box) and
gives each detection the box head's pooled region features (1024 values) as its appearance
vector, which Deep SORT matches on, as the paper does. Weights come from a file
(`weights: path/to/state_dict.pt`) or from torchvision's own cache (`weights: torchvision`,
fetched by torchvision when a network is there). Needs the `maskrcnn` extra (torch, torchvision).
"""

from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.errors import ConfigError, FormatError, SourceError
from traffic3d.core.hooks import hookimpl
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.schemas import Detection

COCO_VEHICLE_LABELS = {3: "car", 6: "bus", 8: "truck"}  # torchvision's COCO category ids


class MaskRcnnConfig(BaseModel):
    """The Mask R-CNN detector's settings."""

    model_config = ConfigDict(extra="forbid")
    weights: ConfigPath | Literal["torchvision"] = Field(
        "torchvision", description="a state-dict file, or torchvision's cache"
    )
    score_min: float = Field(0.5, ge=0, le=1, description="smallest score kept")
    mask_threshold: float = Field(0.5, gt=0, lt=1, description="mask probability that counts as the vehicle")
    min_size_px: int = Field(800, ge=64, description="the network's input short side")
    threads: int = Field(1, ge=1, description="torch intra-op threads")
    labels: dict[int, str] = Field(
        default_factory=lambda: dict(COCO_VEHICLE_LABELS), description="COCO ids kept, and their names"
    )


def build_model(config: MaskRcnnConfig):
    """torchvision's Mask R-CNN (ResNet-50 FPN) with the configured weights, in evaluation mode; without torch
    and torchvision it says which extra to install."""
    try:
        import torch
        from torchvision.models.detection import MaskRCNN_ResNet50_FPN_Weights, maskrcnn_resnet50_fpn
    except ImportError:
        raise ConfigError(
            "detector maskrcnn needs torch and torchvision: pip install 'traffic3d[maskrcnn]'"
        ) from None
    torch.set_num_threads(config.threads)
    if config.weights == "torchvision":
        try:
            model = maskrcnn_resnet50_fpn(
                weights=MaskRCNN_ResNet50_FPN_Weights.COCO_V1, min_size=config.min_size_px
            )
        except Exception as exc:
            raise SourceError(
                f"Mask R-CNN weights are not in torchvision's cache and cannot be fetched ({type(exc).__name__}); "
                "give detector.maskrcnn.weights a state-dict file"
            ) from None
    else:
        path = Path(config.weights)
        if not path.is_file():
            raise ConfigError(f"detector.maskrcnn.weights {path} does not exist")
        model = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, min_size=config.min_size_px)
        try:
            model.load_state_dict(torch.load(path, map_location="cpu", weights_only=True))
        except Exception as exc:
            raise FormatError(
                f"{path} is not a Mask R-CNN ResNet-50 FPN state dict: {str(exc).splitlines()[0][:160]}"
            ) from None
    return model.eval()


def mask_outline(mask: np.ndarray) -> list[tuple[float, float]] | None:
    """The convex hull of a mask's largest blob, as image points (None when the mask holds no blob of three
    points)."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return None
    hull = cv2.convexHull(max(contours, key=cv2.contourArea)).reshape(-1, 2)
    return [(float(x), float(y)) for x, y in hull] if len(hull) >= 3 else None


class MaskRcnn:
    """Mask R-CNN vehicles with outlines and region-feature appearance vectors."""

    name = "maskrcnn"
    config_model = MaskRcnnConfig

    def __init__(self, config: MaskRcnnConfig):
        self.config = config
        self.model = build_model(config)

    def infer(self, image: np.ndarray):
        """Boxes, scores, labels, masks (image size) and pooled box-head features of one image."""
        import torch

        m = self.model
        rgb = torch.from_numpy(np.ascontiguousarray(image[:, :, ::-1])).permute(2, 0, 1).float() / 255.0
        with torch.inference_mode():
            images, _ = m.transform([rgb])
            features = m.backbone(images.tensors)
            proposals, _ = m.rpn(images, features)
            detections, _ = m.roi_heads(features, proposals, images.image_sizes)
            boxes = detections[0]["boxes"]
            pooled = m.roi_heads.box_roi_pool(features, [boxes], images.image_sizes)
            appearance = m.roi_heads.box_head(pooled)
            out = m.transform.postprocess(detections, images.image_sizes, [image.shape[:2]])[0]
        return (
            out["boxes"].numpy(),
            out["scores"].numpy(),
            out["labels"].numpy(),
            out["masks"][:, 0].numpy(),
            appearance.numpy(),
        )

    @hookimpl
    def traffic3d_detect(self, frame, image):
        if image is None or image.ndim != 3 or 0 in image.shape[:2]:
            raise ConfigError(f"detector maskrcnn: frame {frame.frame} has no colour image")
        c = self.config
        boxes, scores, labels, masks, appearance = self.infer(image)
        out = []
        for box, score, label, mask, feature in zip(boxes, scores, labels, masks, appearance, strict=True):
            if int(label) not in c.labels or score < c.score_min:
                continue
            x1, y1, x2, y2 = (float(v) for v in box)
            if x2 - x1 < 1 or y2 - y1 < 1:
                continue
            out.append(
                Detection(
                    frame=frame.frame,
                    box_px=(x1, y1, x2, y2),
                    score=float(min(score, 1.0)),
                    class_name=c.labels[int(label)],
                    contour_px=mask_outline(mask >= c.mask_threshold),
                    appearance=[float(v) for v in feature],
                )
            )
        return out


traffic3d_plugin = MaskRcnn
