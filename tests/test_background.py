"""The background model and a vehicle that stops: it fades into the background after a tenth to a
quarter of the model's history (or of the frames seen so far, while fewer: MOG2 learns its
first frames at 1/n), so a longer history keeps stopped vehicles in sight."""

import numpy as np
import pytest

from traffic3d.core.detection.background import Background

W, H = 160, 120
CAR = (slice(40, 70), slice(50, 100))  # a red car at rest, 30 x 50 px


def _frame(car: bool) -> np.ndarray:
    image = np.full((H, W, 3), 90, np.uint8) + np.random.default_rng(0).integers(
        0, 3, (H, W, 3), dtype=np.uint8
    )
    if car:
        image[CAR] = (30, 30, 200)
    return image


@pytest.mark.parametrize(
    ("history", "seen_min", "seen_max"),
    [(300, 5, 60), (3000, 150, 400)],
    ids=["300 frames", "3000 frames, 1000 seen"],
)
def test_a_stopped_vehicle_stays_foreground_for_a_fraction_of_the_history(history, seen_min, seen_max):
    model = Background(W, H, 1.0, history=history, var_threshold=16.0, shadows=False)
    road = _frame(False)
    for _ in range(1000):  # the empty road, learned
        model.apply(road)
    seen = 0
    while seen < 500 and (model.apply(_frame(True)) > 0)[CAR].mean() > 0.9:
        seen += 1
    assert seen_min <= seen <= seen_max
