"""A background model of a fixed camera's frames (OpenCV MOG2 or KNN), with shadows dropped and
the mask cleaned by morphology. Used by `bgsub` for its blobs and by `yolox` for the outlines of
its boxes."""

import cv2
import numpy as np


class Background:
    """A background model (OpenCV's MOG2 or KNN) on frames shrunk by `scale`, giving each frame's foreground
    mask with shadows removed and its blobs cleaned by morphology."""

    def __init__(
        self,
        width_px: int,
        height_px: int,
        scale: float,
        method: str = "mog2",
        history: int = 500,
        var_threshold: float = 16.0,
        shadows: bool = True,
        open_px: int = 3,
        close_px: int = 7,
        roi: np.ndarray | None = None,
    ):
        self.model: cv2.BackgroundSubtractor
        if method == "mog2":
            self.model = cv2.createBackgroundSubtractorMOG2(history, var_threshold, shadows)
        else:
            self.model = cv2.createBackgroundSubtractorKNN(history, 400.0, shadows)
        self.scale = scale
        self.size = (max(1, round(width_px * scale)), max(1, round(height_px * scale)))
        self.roi = (
            None
            if roi is None
            else cv2.resize(roi.astype(np.uint8), self.size, interpolation=cv2.INTER_NEAREST) > 0
        )
        self.open_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (open_px, open_px))
        self.close_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px))

    def resized(self, image: np.ndarray) -> np.ndarray:
        """The image at processing scale."""
        return image if self.scale == 1 else cv2.resize(image, self.size, interpolation=cv2.INTER_AREA)

    def apply(self, image: np.ndarray) -> np.ndarray:
        """The cleaned foreground mask at processing scale (uint8, 0 or 255); 127 (shadow) is dropped."""
        raw = self.model.apply(self.resized(image))
        mask = np.where(raw == 255, 255, 0).astype(np.uint8)
        if self.roi is not None:
            mask[~self.roi] = 0
        opened = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self.open_kernel)
        return cv2.morphologyEx(opened, cv2.MORPH_CLOSE, self.close_kernel)

    def raw(self, image: np.ndarray) -> np.ndarray:
        """The model's own mask at processing scale: 255 foreground, 127 shadow, 0 background."""
        return self.model.apply(self.resized(image))


def outline_in_box(
    mask: np.ndarray, box_px: tuple[float, float, float, float], scale: float
) -> list[tuple[float, float]] | None:
    """The convex hull of the largest foreground region inside a box (full-frame pixels), or None."""
    x1, y1, x2, y2 = (round(v * scale) for v in box_px)
    h, w = mask.shape[:2]
    x1, y1, x2, y2 = max(0, x1), max(0, y1), min(w, x2), min(h, y2)
    if x2 - x1 < 2 or y2 - y1 < 2:
        return None
    contours, _ = cv2.findContours(
        np.ascontiguousarray(mask[y1:y2, x1:x2]), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
    )
    if not contours:
        return None
    largest = max(contours, key=cv2.contourArea)
    if cv2.contourArea(largest) < 0.2 * (x2 - x1) * (y2 - y1):
        return None
    hull = cv2.convexHull(largest).reshape(-1, 2)
    return (
        [(float((px + x1) / scale), float((py + y1) / scale)) for px, py in hull] if len(hull) >= 3 else None
    )
