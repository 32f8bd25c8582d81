"""True boxes turned into what a detector reports: the perception model of
`bench meva --perception degraded`.

Per frame, in this order:
1. **Misses** come in runs (occlusion, a hard pose): each object has a two-state Markov chain,
   seen or missed, with `miss_share` of its frames missed in runs of `miss_run_s` on average.
2. **Suppression**: of boxes that overlap by IoU >= `nms_iou`, only the largest is reported, as
   a detector's non-maximum suppression does when two vehicles cross or one passes behind
   another. The tracker, not this model, then makes the identity switches that follow.
3. **Edge jitter**: each edge moves by Gaussian noise of `jitter_of_size` times the box's width
   (left and right) or height (top and bottom), independently each frame.
4. **False boxes** are born at `false_per_frame` a frame (Poisson) at random places inside the
   image, car-sized for the band of the image they fall in, and last `false_life_frames` on
   average (geometric) without moving.

The defaults are the figures `traffic3d bench perception-noise` measures on real detectors (its
docstring says how): edge jitter 2.6 % of the box size (YOLO11m on RoadTrack's vehicles at rest
taller than 20 px; 3.5 % over all of them), misses 4.3 % of frames in runs of 8.2 frames at
10 fps (RoadTrack) and 5.1 % of car-sized blobs (yolox-nano on CDnet), false boxes 0.008 a frame
lasting 1.25 frames (yolox-nano on CDnet). They are rounded up, not fitted to any score.
Seeded: the same seed gives the same boxes.
"""

from dataclasses import dataclass

import numpy as np

from traffic3d.core.tracking.boxes import iou_matrix


@dataclass(frozen=True)
class DegradeParams:
    """The detector error model that turns annotated boxes into what a detector reports: edge jitter as a
    share of the box size, missed frames in runs, overlapping boxes suppressed, and short-lived false boxes
    (the figures `bench perception-noise` measures)."""

    jitter_of_size: float = 0.03
    miss_share: float = 0.05
    miss_run_s: float = 0.8
    nms_iou: float = 0.45
    false_per_frame: float = 0.01
    false_life_frames: float = 1.25
    seed: int = 0


class BoxDegrader:
    """Stateful over a stream: call `frame` once per frame, in order."""

    def __init__(self, params: DegradeParams, fps: float, width_px: int, height_px: int):
        self.p = params
        self.size = (width_px, height_px)
        self.rng = np.random.default_rng(params.seed)
        # per-frame chances of leaving each state, giving the miss share and mean run asked for
        run_frames = max(1.0, params.miss_run_s * fps)
        self.recover = 1.0 / run_frames
        share = min(params.miss_share, 0.99)
        self.lose = self.recover * share / (1.0 - share) if share > 0 else 0.0
        self.missing: dict[int, bool] = {}
        self.false_boxes: list[np.ndarray] = []
        self.box_sizes: list[tuple[float, float, float]] = []  # (bottom y, width, height) seen lately

    def frame(self, objects: list[tuple[int, tuple[float, float, float, float]]]) -> list[tuple[float, ...]]:
        """The boxes a detector reports this frame, given the true (id, box) of each object."""
        rng, p = self.rng, self.p
        kept = []
        for object_id, box in objects:
            missing = self.missing.get(object_id, False)
            missing = rng.random() >= self.recover if missing else rng.random() < self.lose
            self.missing[object_id] = missing
            if not missing:
                kept.append(box)
            self.box_sizes.append((box[3], box[2] - box[0], box[3] - box[1]))
        self.box_sizes = self.box_sizes[-500:]
        boxes = np.array(kept, float).reshape(-1, 4)
        boxes = self._suppress(boxes)
        if len(boxes):
            size = np.column_stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]] * 2)
            boxes = boxes + rng.normal(0.0, p.jitter_of_size, boxes.shape) * size
            boxes = boxes[(boxes[:, 2] - boxes[:, 0] > 1) & (boxes[:, 3] - boxes[:, 1] > 1)]
        self._false_boxes()
        return [tuple(b) for b in boxes] + [tuple(b) for b in self.false_boxes]

    def _suppress(self, boxes: np.ndarray) -> np.ndarray:
        if len(boxes) < 2:
            return boxes
        iou = iou_matrix(boxes, boxes)
        np.fill_diagonal(iou, 0.0)
        if iou.max() < self.p.nms_iou:
            return boxes
        area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
        order = np.argsort(-area)
        keep: list[int] = []
        for i in order:
            if all(iou[i, j] < self.p.nms_iou for j in keep):
                keep.append(int(i))
        return boxes[sorted(keep)]

    def _false_boxes(self) -> None:
        rng, p = self.rng, self.p
        stay = 1.0 - 1.0 / max(1.0, p.false_life_frames)
        self.false_boxes = [b for b in self.false_boxes if rng.random() < stay]
        w, h = self.size
        for _ in range(rng.poisson(p.false_per_frame)):
            bottom = rng.uniform(0.3 * h, h)
            width, height = self._size_near(bottom)
            x = rng.uniform(0, max(1.0, w - width))
            self.false_boxes.append(np.array([x, bottom - height, x + width, bottom]))

    def _size_near(self, bottom: float) -> tuple[float, float]:
        """A vehicle's size where its bottom is at this row: that of the true box seen nearest
        to it, else a tenth of the image."""
        if not self.box_sizes:
            return 0.1 * self.size[0], 0.07 * self.size[1]
        nearest = min(self.box_sizes, key=lambda s: abs(s[0] - bottom))
        return nearest[1], nearest[2]
