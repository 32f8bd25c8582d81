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
    homogeneous = np.column_stack([hull, np.ones(len(hull))])
    lines = np.cross(point[None, :], homogeneous)
    norms = np.linalg.norm(lines[:, :2], axis=1)
    keep = norms > 1e-12
    lines, norms = lines[keep], norms[keep]
    lines = lines / norms[:, None]
    sides = lines @ homogeneous.T  # (lines, points)
    scale = np.abs(homogeneous[:, :2]).max() + 1.0
    tol = _SIDE_TOLERANCE * scale
    all_neg = np.all(sides <= tol, axis=1)
    all_pos = np.all(sides >= -tol, axis=1)
    supporting = all_neg | all_pos
    if not np.any(supporting):
        return None
    oriented = np.where(all_pos[:, None] & ~all_neg[:, None], -lines, lines)[supporting]
    # every supporting line passes through the point; oriented alike, the two tangents are the
    # two distinct ones among them (a hull edge in line with the point repeats one)
    first = oriented[0]
    spread = np.linalg.norm(oriented[:, :2] - first[:2], axis=1)
    if spread.max() < 1e-9:
        return None
    return np.array([first, oriented[np.argmax(spread)]])


def fit_box(camera: Camera, contour_px: np.ndarray, heading_rad: float) -> Box3D | None:
    """The 3D box of a vehicle moving along `heading_rad` whose image outline is `contour_px`
    (distorted pixels); None when the construction is degenerate (a vanishing point inside the
    outline, or tangent planes that do not fix the box)."""
    contour = np.asarray(contour_px, np.float64).reshape(-1, 2)
    if len(contour) < 3:
        return None
    ideal = camera.undistort_pixels(contour)
    hull = ideal[np.asarray(cv2.convexHull(ideal.astype(np.float32), returnPoints=False), np.intp).ravel()]
    if len(hull) < 3:
        return None
    a = np.array([np.cos(heading_rad), np.sin(heading_rad), 0.0])
    b = np.array([-a[1], a[0], 0.0])
    z = np.array([0.0, 0.0, 1.0])
    centre = camera.centre_m
    to_world = camera.R.T @ camera.K.T
    rows, rhs = [], []
    for axis in (a, b, z):
        lines = tangent_lines(camera.vanishing_point(axis), hull)
        if lines is None:
            return None
        for line in lines:
            n = to_world @ line
            n /= np.linalg.norm(n)
            na, nb, nz = n @ a, n @ b, n @ z
            rows.append([na, nb, abs(na) / 2, abs(nb) / 2, max(nz, 0.0)])
            rhs.append(n @ centre)  # n.c = c_a n.a + c_b n.b, the centre being on the road
    A, y = np.array(rows), np.array(rhs)
    solution, _, rank, singular = np.linalg.lstsq(A, y, rcond=None)
    if rank < 5 or singular[-1] < 1e-9 * singular[0]:
        return None
    c_a, c_b, length, width, height = solution
    if min(length, width, height) <= 0:
        return None
    centre_xy = c_a * a[:2] + c_b * b[:2]
    return Box3D(centre_xy, float(heading_rad), float(length), float(width), float(height))
