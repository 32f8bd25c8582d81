"""The long smooth edges of a frame, traced to the pixel, for the labelling page's `edge` tool:
the user picks the ones that are straight in the world (a kerb, a lane line, a pole, a roof
line), and each becomes a `straight` polyline of the lens fit (`lens_distortion.py`) in one click
instead of a dozen careful ones.

Which edges are straight in the world is left to the user. The frame alone does not say: a road
that bends bends its lane lines the way a lens does on one side of the image, and measured on
BrnoCompSpeed's stills a fit to every long edge took such a bend for a lens of k1 +0.31 (README,
"calibration from traffic"). A person sees at once which edges are a kerb and which a curve.

Canny edges (on the frame smoothed by a Gaussian of `BLUR_SIGMA_PX`) are followed as contours;
each is cut where its direction turns by more than `CORNER_DEG` over `CORNER_SPAN_PX` (a corner,
or the contour turning back along the other side of a thin edge), and the pieces whose ends lie
at least `min_length_px` apart are kept, longest first, each unless most of it lies on one
already kept.
"""

from itertools import pairwise

import cv2
import numpy as np

BLUR_SIGMA_PX = 1.2
CANNY_LOW, CANNY_HIGH = 40, 120  # on 8-bit grey: edges of painted lines, kerbs and poles, not texture
CORNER_DEG = 12.0
CORNER_SPAN_PX = 6
MIN_LENGTH_FRACTION = 0.08  # of the image diagonal: shorter edges barely show a lens's bend
STEP_PX = 3  # one point a polyline keeps every this many pixels of its edge
MAX_CHAINS = 200


def edge_chains(image: np.ndarray, min_length_px: float | None = None) -> list[np.ndarray]:
    """The frame's long smooth edges as polylines (N, 2) of pixel centres, longest first."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    h, w = grey.shape
    if min_length_px is None:
        min_length_px = MIN_LENGTH_FRACTION * float(np.hypot(w, h))
    edges = cv2.Canny(cv2.GaussianBlur(grey, (0, 0), BLUR_SIGMA_PX), CANNY_LOW, CANNY_HIGH, L2gradient=True)
    contours, _ = cv2.findContours(edges, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    pieces = [
        p for c in contours if len(c) >= min_length_px for p in _smooth_pieces(c[:, 0, :].astype(np.float64))
    ]
    pieces = [p for p in pieces if np.hypot(*(p[-1] - p[0])) >= min_length_px]
    pieces.sort(key=len, reverse=True)
    taken = np.zeros((h, w), np.uint8)
    kept: list[np.ndarray] = []
    for piece in pieces:
        ij = np.round(piece).astype(int)
        if taken[ij[:, 1], ij[:, 0]].mean() > 0.5:
            continue  # the same edge, traced along its other side
        cv2.polylines(taken, [ij.reshape(-1, 1, 2).astype(np.int32)], False, 1, thickness=5)
        kept.append(piece[::STEP_PX] if len(piece) > 2 * STEP_PX else piece)
        if len(kept) == MAX_CHAINS:
            break
    return kept


def _smooth_pieces(points: np.ndarray) -> list[np.ndarray]:
    """The contour cut at each corner: where its direction over CORNER_SPAN_PX turns by more
    than CORNER_DEG from one span to the next."""
    k = CORNER_SPAN_PX
    if len(points) < 3 * k:
        return []
    step = points[2 * k :] - points[: -2 * k]
    angle = np.arctan2(step[:, 1], step[:, 0])
    turn = np.abs(np.angle(np.exp(1j * (angle[k:] - angle[:-k]))))
    corners = np.flatnonzero(turn > np.radians(CORNER_DEG)) + k + k // 2
    cuts = [0, *corners.tolist(), len(points)]
    return [points[a:b] for a, b in pairwise(cuts) if b - a >= 3 * k]
