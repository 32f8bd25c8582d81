"""Box conversions and IoU, vectorised."""

import numpy as np


def xyxy_to_xyah(boxes: np.ndarray) -> np.ndarray:
    """(x1, y1, x2, y2) to (centre x, centre y, aspect w/h, height)."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    w = b[:, 2] - b[:, 0]
    h = np.maximum(b[:, 3] - b[:, 1], 1e-6)
    return np.column_stack([b[:, 0] + w / 2, b[:, 1] + h / 2, w / h, h])


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of every box of a (N, 4) with every box of b (M, 4): (N, M)."""
    a = np.asarray(a, np.float64).reshape(-1, 4)
    b = np.asarray(b, np.float64).reshape(-1, 4)
    # the corners of every pair's intersection at once: (N, M, 2) each
    sides = np.minimum(a[:, None, 2:], b[None, :, 2:]) - np.maximum(a[:, None, :2], b[None, :, :2])
    np.clip(sides, 0, None, out=sides)
    inter = sides[..., 0] * sides[..., 1]
    size_a, size_b = a[:, 2:] - a[:, :2], b[:, 2:] - b[:, :2]
    union = (size_a[:, 0] * size_a[:, 1])[:, None] + (size_b[:, 0] * size_b[:, 1])[None, :] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-12), 0.0)
