"""A vehicle's 3D box from its image contour and three vanishing points (Yu et al. 2018,
after Dubská and Sochor).

The three vanishing points are the images of the box's axes: `a` along the direction of motion,
`b` on the road perpendicular to it, and `z` vertical. From each vanishing point two lines touch
the contour's convex hull. Each tangent line back-projects to a plane through the camera centre
that contains that axis and touches the box along one of its edges; which edge follows from the
plane's normal. With the box as centre (c_a, c_b) on the road, length L, width W and height H,

    n.(c - C) + |n.a| L/2 + |n.b| W/2 + max(n.z, 0) H = 0

for each plane (normal n oriented so the vehicle lies on its negative side): six linear
equations, five unknowns, solved by least squares. Working with planes rather than intersecting
image lines means a vanishing point at infinity (motion parallel to the image plane) needs no
special case, and the bottom face comes out directly on the road as the footprint quadrangle.
The contour is undistorted first, so that the tangents are straight.
"""

from dataclasses import dataclass

import cv2
import numpy as np

from traffic3d.core.geometry.camera import Camera

_SIDE_TOLERANCE = 1e-7


@dataclass(frozen=True)
class Box3D:
    """A vehicle's 3D box standing on the road: footprint centre, heading of its length axis, and its length,
    width and height, in metres."""

    centre_m: np.ndarray  # (2,) footprint centre on the road
    heading_rad: float  # direction of the length axis
    length_m: float
    width_m: float
    height_m: float

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The unit vectors along the box's length and across it, on the road."""
        a = np.array([np.cos(self.heading_rad), np.sin(self.heading_rad)])
        return a, np.array([-a[1], a[0]])

    def footprint(self) -> np.ndarray:
        """(4, 2) road corners: rear-right, front-right, front-left, rear-left (counter-clockwise)."""
        a, b = self.axes()
        half_l, half_w = self.length_m / 2, self.width_m / 2
        signs = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
        return np.array([self.centre_m + sl * half_l * a + sw * half_w * b for sl, sw in signs])

    def corners(self) -> np.ndarray:
        """(8, 3) corners: the footprint at z = 0, then the roof in the same order."""
        foot = self.footprint()
        bottom = np.column_stack([foot, np.zeros(4)])
        top = np.column_stack([foot, np.full(4, self.height_m)])
        return np.vstack([bottom, top])


def tangent_lines(point: np.ndarray, hull: np.ndarray) -> np.ndarray | None:
    """The two lines (2, 3) through a homogeneous point that touch a convex polygon (N, 2),
    each oriented so the polygon lies on its non-positive side; None when the point is inside."""
    lines, ok = _tangents(point[None], hull)
    return lines[0] if ok[0] else None


def _tangents(points: np.ndarray, hull: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For V homogeneous points (V, 3) at once: the two lines through each that touch the convex
    polygon `hull` (N, 2), each oriented so the polygon lies on its non-positive side ((V, 2, 3)),
    and whether each point has them ((V,); not where it lies inside the polygon)."""
    homogeneous = np.column_stack([hull, np.ones(len(hull))])
    lines = np.cross(points[:, None, :], homogeneous[None, :, :])  # (V, N, 3): through each hull point
    norms = np.linalg.norm(lines[..., :2], axis=2)
    usable = norms > 1e-12
    lines = lines / np.where(usable, norms, 1.0)[..., None]
    sides = lines @ homogeneous.T  # (V, N lines, N points)
    tol = _SIDE_TOLERANCE * (np.abs(homogeneous[:, :2]).max() + 1.0)
    all_neg = np.all(sides <= tol, axis=2)
    all_pos = np.all(sides >= -tol, axis=2)
    supporting = usable & (all_neg | all_pos)
    oriented = np.where((all_pos & ~all_neg)[..., None], -lines, lines)
    # every supporting line passes through the point; oriented alike, the two tangents are the
    # two distinct ones among them (a hull edge in line with the point repeats one)
    rows = np.arange(len(points))
    first = oriented[rows, np.argmax(supporting, axis=1)]  # (V, 3)
    spread = np.where(supporting, np.linalg.norm(oriented[..., :2] - first[:, None, :2], axis=2), -1.0)
    second = oriented[rows, np.argmax(spread, axis=1)]
    ok = supporting.any(axis=1) & (spread.max(axis=1) >= 1e-9)
    return np.stack([first, second], axis=1), ok


def fit_box(camera: Camera, contour_px: np.ndarray, heading_rad: float) -> Box3D | None:
    """The 3D box of a vehicle moving along `heading_rad` whose image outline is `contour_px`
    (distorted pixels); None when the construction is degenerate (a vanishing point inside the
    outline, or tangent planes that do not fix the box)."""
    fits = fit_boxes(camera, contour_px, np.array([heading_rad]))
    return None if fits is None else fits[0][0]


def fit_boxes(
    camera: Camera, contour_px: np.ndarray, headings_rad: np.ndarray
) -> tuple[list[Box3D | None], np.ndarray] | None:
    """The 3D boxes of the outline `contour_px` (distorted pixels) along each of K headings at
    once, and the least-squares residual (m) of each box's six tangent planes, NaN where a box
    is degenerate (None in the list); None when the outline has no hull. Along the vehicle's
    own heading the six planes of an exact outline meet one box; along a heading 10 degrees off
    they touch the outline on other edges, and the box comes out misshapen and metres off."""
    contour = np.asarray(contour_px, np.float64).reshape(-1, 2)
    headings = np.atleast_1d(np.asarray(headings_rad, np.float64))
    if len(contour) < 3:
        return None
    ideal = camera.undistort_pixels(contour)
    hull = ideal[np.asarray(cv2.convexHull(ideal.astype(np.float32), returnPoints=False), np.intp).ravel()]
    if len(hull) < 3:
        return None
    k = len(headings)
    a = np.column_stack([np.cos(headings), np.sin(headings), np.zeros(k)])  # (K, 3)
    b = np.column_stack([-a[:, 1], a[:, 0], np.zeros(k)])
    z = np.array([0.0, 0.0, 1.0])
    # each axis's vanishing point (the image of its direction), unit length as homogeneous points
    directions = np.vstack([a, b, z[None]])  # (2K + 1, 3)
    points = directions @ (camera.K @ camera.R).T
    points /= np.maximum(np.linalg.norm(points, axis=1), 1e-300)[:, None]
    lines, ok = _tangents(points, hull)  # (2K + 1, 2, 3)
    planes = lines @ (camera.R.T @ camera.K.T).T  # each tangent's plane through the camera centre
    planes /= np.linalg.norm(planes, axis=2)[..., None]
    # the six planes of heading k: two of a_k's, two of b_k's, the two of the vertical's
    normals = np.concatenate(
        [planes[:k], planes[k : 2 * k], np.broadcast_to(planes[2 * k], (k, 2, 3))], axis=1
    )
    na = np.einsum("kpd,kd->kp", normals, a)
    nb = np.einsum("kpd,kd->kp", normals, b)
    nz = normals @ z
    A = np.stack([na, nb, np.abs(na) / 2, np.abs(nb) / 2, np.maximum(nz, 0.0)], axis=2)  # (K, 6, 5)
    y = normals @ camera.centre_m  # n.c = c_a n.a + c_b n.b, the centre being on the road
    valid = ok[:k] & ok[k : 2 * k] & ok[2 * k]
    u, singular, vt = np.linalg.svd(np.where(valid[:, None, None], A, np.eye(6, 5)), full_matrices=False)
    valid &= singular[:, -1] >= 1e-9 * singular[:, 0]
    solution = np.einsum("kji,kj->ki", vt, np.einsum("kpj,kp->kj", u, y) / singular)  # (K, 5)
    residual = np.linalg.norm(y - np.einsum("kpj,kj->kp", A, solution), axis=1)
    valid &= solution[:, 2:].min(axis=1) > 0
    boxes: list[Box3D | None] = []
    for i in range(k):
        if not valid[i]:
            boxes.append(None)
            continue
        c_a, c_b, length, width, height = solution[i]
        centre = c_a * a[i, :2] + c_b * b[i, :2]
        boxes.append(Box3D(centre, float(headings[i]), float(length), float(width), float(height)))
    return boxes, np.where(valid, residual, np.nan)
