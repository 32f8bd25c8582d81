"""The background model's hold: a vehicle that stops stays foreground for `hold_frames` instead
of fading into the background in about a tenth of `history`, and one that leaves before then
leaves no ghost."""

import numpy as np
import pytest

from traffic3d.core.detection.background import Background

W, H = 160, 120


def _frame(car: bool) -> np.ndarray:
    rng = np.random.default_rng(0)
    image = np.full((H, W, 3), 90, np.uint8) + rng.integers(0, 3, (H, W, 3), dtype=np.uint8)
    if car:
        image[40:70, 50:100] = (30, 30, 200)  # a red car at rest
    return image


def _foreground_frames(hold_frames: int, parked: int, after: int = 0) -> tuple[list[int], list[int]]:
    """Foreground pixels in the car's place per frame: while it stands `parked` frames, then for
    `after` frames once it has gone."""
    model = Background(W, H, 1.0, history=300, var_threshold=16.0, shadows=False, hold_frames=hold_frames)
    for _ in range(60):  # the empty road, learned
        model.apply(_frame(False), hold=False)
    standing = [int((model.apply(_frame(True)) > 0)[40:70, 50:100].sum()) for _ in range(parked)]
    gone = [int((model.apply(_frame(False)) > 0)[40:70, 50:100].sum()) for _ in range(after)]
    return standing, gone


@pytest.mark.parametrize(
    ("hold_frames", "seen_at_least"), [(0, 0), (150, 150)], ids=["no hold", "5 s at 30 fps"]
)
def test_a_stopped_vehicle_stays_foreground_for_the_hold(hold_frames, seen_at_least):
    standing, _ = _foreground_frames(hold_frames, parked=200)
    seen = sum(n > 0.9 * 30 * 50 for n in standing)
    assert seen >= seen_at_least
    if not hold_frames:
        assert seen < 60, "without a hold MOG2 learns it within a tenth of its history or less"


def test_a_vehicle_that_leaves_within_the_hold_leaves_no_ghost():
    _, gone = _foreground_frames(150, parked=100, after=5)
    assert max(gone[1:]) == 0
