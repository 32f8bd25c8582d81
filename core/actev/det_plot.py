"""DET curves (Pmiss against Rfa or Tfa) drawn with OpenCV, one line per activity."""

from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.actev.scoring import ScoreResult

_COLOURS = [
    (180, 119, 31),
    (14, 127, 255),
    (44, 160, 44),
    (40, 39, 214),
    (189, 103, 148),
    (75, 86, 140),
    (194, 119, 227),
]
WIDTH, HEIGHT, MARGIN = 900, 640, 80


def draw_det(result: ScoreResult, kind: str, path: Path) -> None:
    """Draw the DET curves of every scored activity (Pmiss against Rfa, or against Tfa with `kind="tfa"`) as a
    PNG at `path`, as the official scorer's DET_RFA.png and DET_TFA.png."""
    image = np.full((HEIGHT, WIDTH, 3), 255, np.uint8)
    curves = {}
    for name, r in result.activities.items():
        pts = [(p.rfa if kind == "rfa" else p.tfa, p.p_miss) for p in r.points]
        curves[name] = [(x, y) for x, y in pts if x is not None]
    x_max = max([x for c in curves.values() for x, _ in c] + [1.0 if kind == "rfa" else 0.2])
    x0, y0, x1, y1 = MARGIN, HEIGHT - MARGIN, WIDTH - 240, MARGIN // 2

    def to_px(x: float, y: float) -> tuple[int, int]:
        return int(x0 + (x1 - x0) * x / x_max), int(y0 + (y1 - y0) * y)

    cv2.rectangle(image, (x0, y1), (x1, y0), (0, 0, 0), 1)
    for k in range(6):
        y = k / 5
        cv2.line(image, to_px(0, y), to_px(x_max, y), (225, 225, 225), 1)
        cv2.putText(
            image, f"{y:.1f}", (x0 - 45, to_px(0, y)[1] + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1
        )
        x = x_max * k / 5
        cv2.putText(
            image, f"{x:.2g}", (to_px(x, 0)[0] - 12, y0 + 20), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1
        )
    label = "Rfa (false alarms per minute)" if kind == "rfa" else "Tfa (fraction of non-activity time)"
    cv2.putText(image, label, (x0 + 120, HEIGHT - 25), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1)
    cv2.putText(image, "Pmiss", (10, y1 + 10), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1)
    for i, (name, points) in enumerate(curves.items()):
        colour = _COLOURS[i % len(_COLOURS)]
        polyline = [to_px(0, 1.0)] + [to_px(x, y) for x, y in points]
        if points:
            polyline.append(to_px(x_max, points[-1][1]))
        cv2.polylines(image, [np.array(polyline, np.int32)], False, colour, 2)
        cv2.putText(image, name, (x1 + 15, y1 + 25 + 22 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1)
    cv2.imwrite(str(path), image)
