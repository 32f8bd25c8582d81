"""Synthetic traffic for calibration: vehicles driving straight down the lanes of one or two
roads at right angles, each one's road-contact point seen by a known camera with pixel noise.
The answers (the camera) are exact, so calibration from traffic can be measured against them."""

import numpy as np

from traffic3d.core.calibration.from_traffic import Trajectory
from traffic3d.core.geometry.box3d import Box3D
from traffic3d.core.geometry.camera import Camera


def lane_traffic(
    camera: Camera,
    rng: np.random.Generator,
    along_lanes_m: tuple[float, ...] = (0.0, 3.5, 7.0),
    across_lanes_m: tuple[float, ...] = (30.0, 33.5),
    along_per_lane: int = 12,
    across_per_lane: int = 12,
    wander_m: float = 0.25,
    noise_px: float = 0.3,
    points: int = 40,
    boxes: bool = False,
) -> list[Trajectory]:
    """Vehicles along x at lateral offsets `along_lanes_m` and along y at `across_lanes_m`, each
    off its lane centre by N(0, wander_m), from 5-15 m to 45-60 m, seen with N(0, noise_px); a
    vehicle is kept while at least 5 of its points are in the image. With `boxes`, each is a car
    of length N(4.5, 0.4) m, width N(1.8, 0.08) m and height N(1.5, 0.1) m (a European fleet),
    whose image box (the bounds of its 3D box's corners, each side with the same noise) is kept."""
    w, h = camera.image_size("synthetic lane traffic")
    out: list[Trajectory] = []
    for axis, lanes, count in ((0, along_lanes_m, along_per_lane), (1, across_lanes_m, across_per_lane)):
        for lane in lanes:
            for _ in range(count):
                t = np.linspace(rng.uniform(5, 15), rng.uniform(45, 60), points)
                road = np.zeros((points, 3))
                road[:, axis] = t
                road[:, 1 - axis] = lane + rng.normal(0, wander_m)
                pixels, ok = camera.project(road)
                inside = (
                    ok & (pixels[:, 0] > 0) & (pixels[:, 0] < w) & (pixels[:, 1] > 0) & (pixels[:, 1] < h)
                )
                if inside.sum() >= 5:
                    noisy = pixels[inside] + rng.normal(0, noise_px, (int(inside.sum()), 2))
                    frames = np.flatnonzero(inside)
                    seen = None
                    if boxes:
                        size = rng.normal([4.5, 1.8, 1.5], [0.4, 0.08, 0.1])
                        seen = _image_boxes(camera, road[inside], axis, size)
                        seen += rng.normal(0, noise_px, seen.shape)
                    out.append(Trajectory(len(out), frames, noisy, seen))
    return out


def _image_boxes(camera: Camera, road: np.ndarray, axis: int, size: np.ndarray) -> np.ndarray:
    """The image boxes (N, 4) of a car of `size` (length, width, height) centred at each road point."""
    heading = 0.0 if axis == 0 else np.pi / 2
    out = []
    for x, y, _ in road:
        pixels, _ = camera.project(Box3D(np.array([x, y]), heading, *map(float, size)).corners())
        out.append([*pixels.min(axis=0), *pixels.max(axis=0)])
    return np.array(out)
