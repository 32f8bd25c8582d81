"""The detector noise model of `bench meva --perception degraded`: each of its four parts gives
the statistics it is set to, and the same seed gives the same boxes."""

import numpy as np
import pytest

from traffic3d.core.detection.degraded_boxes import BoxDegrader, DegradeParams
from traffic3d.plugins.kpf_detections import KpfDetections, KpfDetectionsConfig

NONE = {"jitter_of_size": 0.0, "miss_share": 0.0, "false_per_frame": 0.0}
CAR = (100.0, 200.0, 200.0, 260.0)  # 100 x 60 px


def _stream(params: DegradeParams, objects, frames: int, fps: float = 30.0) -> list[list]:
    degrader = BoxDegrader(params, fps, 1920, 1080)
    return [degrader.frame(objects) for _ in range(frames)]


def test_with_every_part_off_the_true_boxes_come_back():
    out = _stream(DegradeParams(**NONE), [(1, CAR), (2, (500.0, 500.0, 600.0, 560.0))], 50)
    assert all(frame == [CAR, (500.0, 500.0, 600.0, 560.0)] for frame in out)


@pytest.mark.parametrize("share, run_s", [(0.05, 0.8), (0.2, 0.3), (0.1, 1.0)])
def test_misses_come_in_runs_with_the_share_and_length_asked_for(share, run_s):
    params = DegradeParams(**{**NONE, "miss_share": share, "miss_run_s": run_s, "seed": 3})
    grid = [
        (k, (20.0 * (k % 20), 20.0 * (k // 20), 20.0 * (k % 20) + 5, 20.0 * (k // 20) + 5))
        for k in range(200)
    ]
    out = [set(frame) for frame in _stream(params, grid, 600)]
    seen = np.array([[box in frame for frame in out] for _, box in grid])  # objects x frames
    runs = []
    for row in seen:
        n = 0
        for s in row:
            if not s:
                n += 1
            elif n:
                runs.append(n)
                n = 0
    assert 1 - seen.mean() == pytest.approx(share, rel=0.15)
    assert np.mean(runs) == pytest.approx(run_s * 30, rel=0.15)


def test_edge_jitter_is_the_share_of_the_box_size_asked_for():
    params = DegradeParams(**{**NONE, "jitter_of_size": 0.03, "seed": 1})
    boxes = np.array([frame[0] for frame in _stream(params, [(1, CAR)], 5000)])
    spread = (boxes - np.array(CAR)).std(axis=0)
    assert spread == pytest.approx([3.0, 1.8, 3.0, 1.8], rel=0.08)  # 3 % of 100 px and of 60 px


def test_of_two_overlapping_boxes_only_the_larger_is_reported():
    behind = (120.0, 205.0, 205.0, 255.0)  # IoU with CAR about 0.7, and smaller
    apart = (900.0, 200.0, 1000.0, 260.0)
    out = _stream(DegradeParams(**NONE), [(1, behind), (2, CAR), (3, apart)], 3)
    assert all(sorted(frame) == sorted([CAR, apart]) for frame in out)


def test_false_boxes_are_born_at_the_rate_asked_for_last_as_long_and_stay_put():
    params = DegradeParams(**{**NONE, "false_per_frame": 0.5, "false_life_frames": 4.0, "seed": 2})
    out = _stream(params, [], 20_000)
    births = sum(len(set(after) - set(before)) for before, after in zip([[], *out], out, strict=False))
    box_frames = sum(len(frame) for frame in out)
    assert births / len(out) == pytest.approx(0.5, rel=0.1)
    assert box_frames / births == pytest.approx(4.0, rel=0.1)  # a box that moved would be born again
    assert all(0 <= b[0] < b[2] <= 1920 and 0 <= b[1] < b[3] <= 1080 for frame in out for b in frame)


def test_the_same_seed_gives_the_same_boxes_and_another_seed_others():
    params = DegradeParams(seed=7, false_per_frame=0.3)
    objects = [(1, CAR), (2, (400.0, 300.0, 520.0, 380.0))]
    first, again = _stream(params, objects, 300), _stream(params, objects, 300)
    other = _stream(DegradeParams(seed=8, false_per_frame=0.3), objects, 300)
    assert first == again and first != other


def test_the_plugin_reports_the_annotated_boxes_degraded_or_exact(shared):
    clip = next(p for p in sorted((shared / "data" / "meva").iterdir()) if (p / "geom.yml").is_file())
    from traffic3d.core.hooks import StreamInfo
    from traffic3d.schemas import FrameMeta

    def boxes(degrade: bool) -> list:
        plugin = KpfDetections(
            KpfDetectionsConfig(geom=clip / "geom.yml", types=clip / "types.yml", degrade=degrade)
        )
        plugin.traffic3d_stream_start(StreamInfo("clip", 30.0, 1920, 1080))
        out = []
        for f in range(0, 3000, 10):
            meta = FrameMeta(frame=f, source="clip", timestamp_s=f / 30, width_px=1920, height_px=1080)
            out.append([d.box_px for d in plugin.traffic3d_detect(meta, None)])
        return out

    exact, degraded = boxes(False), boxes(True)
    assert sum(map(len, exact)) > 50
    assert exact != degraded
    # about as many boxes: a few missed or suppressed, a few false
    assert sum(map(len, degraded)) == pytest.approx(sum(map(len, exact)), rel=0.2)
