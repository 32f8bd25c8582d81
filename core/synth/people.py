"""Synthetic people: each one walks a few metres on the road in front of a known camera, their
stature drawn about the adults' mean, and is seen as the image boxes of the vertical from their
feet to the top of their head (half a metre wide at the feet), with pixel noise on every side.
The answers (the camera, the statures) are exact, so `core/geometry/stature.py` can be measured
against them."""

import numpy as np

from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.stature import STATURE_M


def walking_people(
    camera: Camera,
    rng: np.random.Generator,
    people: int = 40,
    boxes_each: int = 20,
    stature_sd_m: float = 0.07,
    range_m: tuple[float, float] = (6.0, 30.0),
    noise_px: float = 0.0,
    road_height_m: float = 0.0,
    walk_m: float = 4.0,
) -> tuple[list[np.ndarray], list[float]]:
    """(each person's boxes (N, 4), their statures): people placed `range_m` ahead of the camera
    along its view and up to as far to either side, each walking `walk_m` in a random direction;
    a box is kept while it is whole in the image. A stature is N(STATURE_M, stature_sd_m)."""
    w, h = camera.image_size("synthetic people")
    forward = camera.R[2, :2] / np.linalg.norm(camera.R[2, :2])
    side = np.array([-forward[1], forward[0]])
    out: list[np.ndarray] = []
    statures: list[float] = []
    while len(out) < people:
        ahead = rng.uniform(*range_m)
        start = camera.centre_m[:2] + ahead * forward + rng.uniform(-0.8, 0.8) * ahead * side
        way = rng.uniform(0, 2 * np.pi)
        stature = float(rng.normal(STATURE_M, stature_sd_m))
        boxes = []
        for step in np.linspace(0.0, walk_m, boxes_each):
            foot = start + step * np.array([np.cos(way), np.sin(way)])
            ends, seen = camera.project(
                np.array(
                    [
                        [*foot, road_height_m],
                        [*foot, road_height_m + stature],
                        [*(foot + 0.25 * side), road_height_m],
                    ]
                )
            )
            (u_foot, v_foot), (u_head, v_head), (u_side, _) = ends
            half = abs(u_side - u_foot)
            box = np.array([min(u_foot, u_head) - half, v_head, max(u_foot, u_head) + half, v_foot])
            box += rng.normal(0.0, noise_px, 4) if noise_px else 0.0
            if seen.all() and box[0] > 0 and box[1] > 0 and box[2] < w - 1 and box[3] < h - 1:
                boxes.append(box)
        if boxes:
            out.append(np.array(boxes))
            statures.append(stature)
    return out, statures
