"""`bench perception-noise` measures on known answers: a vehicle at rest whose detections jitter
by a known share of its size and go missing in known runs."""

import numpy as np
import pytest

from traffic3d.core.bench.perception_noise import _runs, roadtrack_noise


def _sequence(root, name, jitter, missing: set[int], frames=400, seed=0):
    folder = root / "sequences" / "P" / name
    folder.mkdir(parents=True)
    rng = np.random.default_rng(seed)
    x, y, w, h = 200.0, 150.0, 60.0, 40.0  # a vehicle at rest, 40 px tall
    (folder / "gt.txt").write_text("".join(f"{f},1,{x},{y},{w},{h},1,3\n" for f in range(1, frames + 1)))
    lines = []
    for f in range(1, frames + 1):
        if f in missing:
            continue
        left, top, right, bottom = (x, y, x + w, y + h) + rng.normal(0, jitter, 4) * np.array([w, h, w, h])
        lines.append(f"{f},-1,{left},{top},{right - left},{bottom - top},0.9,2,-1,-1\n")
    (folder / "det.txt").write_text("".join(lines))


def test_edge_jitter_and_runs_of_misses_are_measured_as_made(tmp_path):
    (tmp_path / "sequences" / "N").mkdir(parents=True)
    missing = set(range(50, 60)) | set(range(200, 204))  # runs of 10 and 4 frames
    _sequence(tmp_path, "01-01_09_K1_0", 0.02, missing)
    _sequence(tmp_path, "01-01_09_K1_1", 0.02, set(), seed=1)
    figures = roadtrack_noise(tmp_path)
    assert figures["edge_jitter_of_box_size_median_tall"] == pytest.approx(0.02, rel=0.15)
    assert figures["annotated_frames"] == 800
    assert figures["missed_share"] == pytest.approx(14 / 800)
    assert figures["miss_runs"] == 2 and figures["miss_run_frames_mean"] == 7.0


@pytest.mark.parametrize(
    "flags, runs",
    [([], []), ([True, True, False, True], [2, 1]), ([False, False], []), ([True] * 5, [5])],
)
def test_runs_of_true(flags, runs):
    assert _runs(flags) == runs
