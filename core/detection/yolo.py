"""YOLOX pre- and post-processing: letterbox, grid decoding, class-agnostic NMS (numpy)."""

import cv2
import numpy as np

from traffic3d.core.tracking.boxes import iou_matrix

STRIDES = (8, 16, 32)
COCO_VEHICLES = {2: "car", 5: "bus", 7: "truck"}


def letterbox(image: np.ndarray, size: int) -> tuple[np.ndarray, float]:
    """Resize keeping the aspect ratio into a size x size canvas of 114 (top-left aligned);
    return the network input (1, 3, size, size) float32 BGR 0..255 and the scale."""
    h, w = image.shape[:2]
    r = min(size / h, size / w)
    resized = cv2.resize(image, (round(w * r), round(h * r)), interpolation=cv2.INTER_LINEAR)
    canvas = np.full((size, size, 3), 114, np.uint8)
    canvas[: resized.shape[0], : resized.shape[1]] = resized
    return np.ascontiguousarray(canvas.transpose(2, 0, 1)[None], dtype=np.float32), r


def _grids(size: int) -> tuple[np.ndarray, np.ndarray]:
    grids, strides = [], []
    for s in STRIDES:
        n = size // s
        ys, xs = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        grids.append(np.stack([xs.ravel(), ys.ravel()], axis=1))
        strides.append(np.full((n * n, 1), s))
    return np.concatenate(grids).astype(np.float32), np.concatenate(strides).astype(np.float32)


_GRID_CACHE: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def decode(
    output: np.ndarray, size: int, ratio: float, classes: dict[int, str], score_min: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw output (1, N, 5 + 80) to boxes in image pixels (K, 4), scores (K,), class ids (K,)."""
    if size not in _GRID_CACHE:
        _GRID_CACHE[size] = _grids(size)
    grid, stride = _GRID_CACHE[size]
    out = output.reshape(-1, output.shape[-1])
    if len(out) != len(grid):
        raise ValueError(f"model output has {len(out)} rows, expected {len(grid)} for input size {size}")
    ids = np.array(sorted(classes))
    scores_all = out[:, 4:5] * out[:, 5 + ids]
    best = scores_all.argmax(axis=1)
    scores = scores_all[np.arange(len(out)), best]
    keep = scores >= score_min
    xy = (out[keep, :2] + grid[keep]) * stride[keep]
    wh = np.exp(out[keep, 2:4]) * stride[keep]
    boxes = np.concatenate([xy - wh / 2, xy + wh / 2], axis=1) / ratio
    return boxes, scores[keep], ids[best[keep]]


def nms(boxes: np.ndarray, scores: np.ndarray, iou_max: float) -> np.ndarray:
    """Indices kept by greedy non-maximum suppression, highest score first (all classes together)."""
    order = np.argsort(-scores)
    keep = []
    while len(order):
        i = order[0]
        keep.append(i)
        rest = order[1:]
        order = rest[iou_matrix(boxes[i : i + 1], boxes[rest])[0] <= iou_max]
    return np.array(keep, dtype=np.int64)
