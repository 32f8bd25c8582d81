"""Draw the synthetic world: a textured road under a known camera, vehicles as shaded boxes."""

import cv2
import numpy as np

from traffic3d.core.geometry.box3d import Box3D
from traffic3d.core.geometry.camera import Camera, Invalid
from traffic3d.core.synth.scenarios import LANE_M

ROAD_HALF_M = 2 * LANE_M
SKY = (205, 175, 140)
GRASS = (70, 115, 85)
ASPHALT = (88, 88, 92)
PAINT = (225, 225, 225)
# the faces of a box by corner index (see Box3D.corners): four sides, then the roof
FACES = [(0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7), (4, 5, 6, 7)]


def _markings(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Where the road paint is: dashed centre lines, lane lines, edge lines, stop lines."""
    on_x_road = np.abs(y) < ROAD_HALF_M
    on_y_road = np.abs(x) < ROAD_HALF_M
    outside_box = ~(on_x_road & on_y_road)
    dash_x = (np.mod(x, 9.0) < 3.0) & on_x_road & outside_box
    dash_y = (np.mod(y, 9.0) < 3.0) & on_y_road & outside_box
    paint = np.zeros_like(x, bool)
    for offset in (-LANE_M, 0.0, LANE_M):
        width = 0.12 if offset == 0 else 0.1
        paint |= (np.abs(y - offset) < width / 2) & dash_x
        paint |= (np.abs(x - offset) < width / 2) & dash_y
    paint |= (np.abs(np.abs(y) - ROAD_HALF_M + 0.2) < 0.08) & on_x_road & outside_box
    paint |= (np.abs(np.abs(x) - ROAD_HALF_M + 0.2) < 0.08) & on_y_road & outside_box
    paint |= (np.abs(np.abs(x) - ROAD_HALF_M - 1.0) < 0.2) & on_x_road & (np.abs(y) < ROAD_HALF_M - 0.3)
    paint |= (np.abs(np.abs(y) - ROAD_HALF_M - 1.0) < 0.2) & on_y_road & (np.abs(x) < ROAD_HALF_M - 0.3)
    return paint


def render_background(camera: Camera, seed: int = 0) -> np.ndarray:
    """The empty scene: road, paint and grass below the horizon, sky above."""
    w, h = camera.image_size("rendering the scene")
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    points, codes = camera.back_project(np.column_stack([u.ravel(), v.ravel()]))
    x, y = points[:, 0], points[:, 1]
    road = (np.abs(y) < ROAD_HALF_M) | (np.abs(x) < ROAD_HALF_M)
    image = np.where(road[:, None], np.array(ASPHALT, float), np.array(GRASS, float))
    image[_markings(x, y)] = PAINT
    rng = np.random.default_rng(seed)
    # texture: fine noise that fades with distance, so the far road is smooth as in a real lens
    distance = np.hypot(x - camera.centre_m[0], y - camera.centre_m[1])
    grain = rng.normal(0, 1, len(x)) * np.clip(6.0 - distance / 20.0, 1.0, 6.0)
    image += grain[:, None]
    image[codes != Invalid.OK] = SKY
    return np.clip(image, 0, 255).astype(np.uint8).reshape(h, w, 3)


def draw_vehicle(
    image: np.ndarray, camera: Camera, box: Box3D, colour: tuple[int, int, int]
) -> np.ndarray | None:
    """Draw one box (back faces culled, faces shaded by their direction); return its 8 image
    corners, or None when any corner is behind the camera."""
    corners = box.corners()
    pixels, in_front = camera.project(corners)
    if not in_front.all():
        return None
    centre = camera.centre_m
    box_centre = corners.mean(axis=0)
    light = np.array([0.3, -0.5, 0.8])
    light /= np.linalg.norm(light)
    for face in FACES:
        pts = corners[list(face)]
        normal = np.cross(pts[1] - pts[0], pts[2] - pts[0])
        normal /= np.linalg.norm(normal)
        if normal @ (pts.mean(axis=0) - box_centre) < 0:
            normal = -normal
        if normal @ (pts.mean(axis=0) - centre) >= 0:
            continue  # faces away from the camera
        shade = 0.55 + 0.45 * max(0.0, float(normal @ light))
        face_colour = tuple(int(c * shade) for c in colour)
        cv2.fillConvexPoly(
            image, np.round(pixels[list(face)] * 16).astype(np.int32), face_colour, cv2.LINE_AA, shift=4
        )
    return pixels
