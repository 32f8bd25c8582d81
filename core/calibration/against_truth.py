"""A calibrated camera against the true one: the figures `bench calibration` and `bench meva
--calibration auto` report. The focal length's relative error, the tilt below the horizon and the
roll of the horizon in the image (degrees), the camera height's relative error, and the ground
distance error at 10, 30 and 50 m: a road point that far from the true camera's foot along its
view, seen by the true camera and measured by the estimate from the estimate's foot."""

import numpy as np

from traffic3d.core.geometry.camera import Camera

GROUND_DISTANCES_M = (10.0, 30.0, 50.0)


def pose_deg(camera: Camera) -> tuple[float, float]:
    """Tilt below the horizon and roll of the horizon in the image, degrees."""
    forward = camera.R[2]
    a, b, _ = camera.horizon()
    return float(np.degrees(np.arcsin(-forward[2]))), float(np.degrees(np.arctan2(-a, b)))


def compare(truth: Camera, estimate: Camera) -> dict:
    """The figures above, rounded, for `estimate` against `truth` (None where a point is unseen)."""
    (tilt_t, roll_t), (tilt_e, roll_e) = pose_deg(truth), pose_deg(estimate)
    forward = truth.R[2, :2] / np.linalg.norm(truth.R[2, :2])
    ground = {}
    for d in GROUND_DISTANCES_M:
        point = np.append(truth.centre_m[:2] + d * forward, 0.0)
        pixel, seen = truth.project(point[None])
        measured, codes = estimate.back_project(pixel)
        ok = seen[0] and not codes[0]
        ground[f"{d:g}"] = (
            round(abs(np.linalg.norm(measured[0, :2] - estimate.centre_m[:2]) - d), 3) if ok else None
        )
    return {
        "focal_rel_error": round(abs(estimate.K[0, 0] / truth.K[0, 0] - 1), 4),
        "tilt_error_deg": round(abs(tilt_e - tilt_t), 3),
        "roll_error_deg": round(abs(roll_e - roll_t), 3),
        "height_rel_error": round(abs(estimate.centre_m[2] / truth.centre_m[2] - 1), 4),
        "ground_distance_error_m": ground,
    }
