"""The frame's long smooth edges, traced for the labelling page's `edge` tool: on BrnoCompSpeed's
real stills seen through a lens of known bend, three clicked edges give the lens back."""

import cv2
import numpy as np
import pytest

from traffic3d.core.calibration.edge_chains import edge_chains
from traffic3d.core.calibration.lens_distortion import fit_radial_distortion, off_a_line_rms_px
from traffic3d.core.synth.lens_warp import through_lens, through_lens_points, without_lens_points


def _straight_in_the_world(chain: np.ndarray, k1: float, w: int, h: int) -> bool:
    """What the user sees at once (a kerb, a pole) and the test knows from the true lens."""
    return off_a_line_rms_px(without_lens_points(chain, k1, w, h)) < 0.5


@pytest.mark.parametrize("k1", [-0.1, -0.25, -0.4], ids=["a mild lens", "a wide lens", "MEVA's widest"])
@pytest.mark.parametrize("camera", ["session0_center", "session1_right", "session2_left"])
def test_three_traced_edges_straight_in_the_world_give_the_lens_within_2_percent(shared, camera, k1):
    still = cv2.imread(str(shared / "data" / "brnocompspeed" / camera / "screen.png"))
    h, w = still.shape[:2]
    chains = edge_chains(through_lens(still, k1))
    straight = [c for c in chains if _straight_in_the_world(c, k1, w, h)]
    assert len(straight) >= 10, "a motorway still holds many long straight edges"
    fitted = fit_radial_distortion(straight[:3], np.array([w / 2, h / 2]), w, h)
    assert fitted.k1_reference == pytest.approx(k1, rel=0.02)
    assert fitted.rms_after_px < 0.5 < fitted.rms_before_px


def test_edges_are_long_traced_once_and_follow_the_lines_drawn():
    """Lines drawn on a grey frame: every line is traced, each traced edge
    lies on a drawn line to the pixel and is at least 8 % of the diagonal long, and no edge is
    kept twice."""
    frame = np.full((480, 640, 3), 90, np.uint8)
    segments = [((40, 440), (600, 370)), ((100, 40), (140, 340)), ((300, 100), (620, 260))]
    for a, b in segments:
        cv2.line(frame, a, b, (230, 230, 230), 3, cv2.LINE_AA)
    chains = edge_chains(frame)
    for a, b in segments:
        along = np.linspace(a, b, 50)[3:-3]  # the line, its rounded ends aside
        on = [c for c in chains if _distance_to_segment(c, np.array(a, float), np.array(b, float)).max() < 4]
        assert on, f"the line from {a} to {b} is traced"
        traced = np.concatenate(on)
        assert (np.min(np.linalg.norm(along[:, None] - traced[None], axis=2), axis=1) < 4).all()
    diagonal = np.hypot(640, 480)
    for chain in chains:
        assert np.hypot(*(chain[-1] - chain[0])) >= 0.08 * diagonal
        off = min(
            _distance_to_segment(chain, np.array(a, float), np.array(b, float)).max() for a, b in segments
        )
        assert off < 4.0 and off_a_line_rms_px(chain) < 0.5  # a 3 px line's sides lie 1.5-3 px off it
    covered = np.zeros((480, 640), bool)
    for chain in chains:
        ij = np.round(chain).astype(int)
        assert covered[ij[:, 1], ij[:, 0]].mean() < 0.5, "an edge traced twice"
        mask = np.zeros((480, 640), np.uint8)
        cv2.polylines(mask, [ij.reshape(-1, 1, 2).astype(np.int32)], False, 1, thickness=3)
        covered |= mask.astype(bool)


def _distance_to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    t = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    return np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1)


def test_a_frame_without_edges_has_none():
    assert edge_chains(np.full((240, 320, 3), 90, np.uint8)) == []


def test_the_lens_moves_points_as_it_moves_the_image():
    """A bright dot of the lens-free frame lands where `through_lens_points` puts it."""
    frame = np.zeros((480, 640), np.uint8)
    cv2.circle(frame, (600, 60), 3, 255, -1)
    seen = through_lens(frame, -0.3)
    ys, xs = np.nonzero(seen > 100)
    expected = through_lens_points(np.array([[600.0, 60.0]]), -0.3, 640, 480)[0]
    assert np.hypot(xs.mean() - expected[0], ys.mean() - expected[1]) < 0.5


def test_points_through_the_lens_and_back_are_where_they_were():
    points = np.array([[10.0, 10.0], [320.0, 240.0], [630.0, 20.0], [5.0, 470.0]])
    back = without_lens_points(through_lens_points(points, -0.35, 640, 480), -0.35, 640, 480)
    assert np.allclose(back, points, atol=1e-6)
