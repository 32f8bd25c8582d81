"""The camera height, and where asked the focal length, from known road distances by least
squares.

For a camera of height 1 every road length scales with the height, so with lengths L_i measured
at height 1 and true lengths D_i the height minimising the relative residuals
r_i = log(h L_i / D_i) is h = exp(mean(log(D_i / L_i))). Lengths along the road and across it
scale differently with the focal length (the tilt follows from it) and with the horizon's
angle, so distances in both directions fix those too: the parameters with the least sum of
r_i^2 (plus any other residuals the caller adds), by nonlinear least squares from a start found
on a logarithmic grid of focal lengths.
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.camera import Camera


@dataclass(frozen=True)
class Distance:
    """A known distance on the road: its name, the image points of its two ends, and its length in metres."""

    name: str
    a_px: tuple[float, float]
    b_px: tuple[float, float]
    distance_m: float


def at_height(camera: Camera, height_m: float) -> Camera:
    """The same camera raised or lowered above its foot to `height_m`."""
    centre = np.array([camera.centre_m[0], camera.centre_m[1], height_m])
    return Camera(
        camera.K, camera.R, -camera.R @ centre, camera.distortion, camera.width_px, camera.height_px
    )


def lengths_m(camera: Camera, distances: Sequence[Distance]) -> np.ndarray:
    """Each distance's length on the road for this camera; inf where a point has no road point."""
    points = np.array([p for d in distances for p in (d.a_px, d.b_px)], np.float64)
    ground, codes = camera.back_project(points)
    ground = ground[:, :2].reshape(-1, 2, 2)
    out = np.linalg.norm(ground[:, 0] - ground[:, 1], axis=1)
    out[codes.reshape(-1, 2).any(axis=1)] = np.inf
    return out


def _height_and_residuals(unit: Camera, distances: Sequence[Distance]) -> tuple[float, np.ndarray]:
    lengths = lengths_m(unit, distances)
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 1e-12):
        return np.inf, np.full(len(distances), np.inf)
    logs = np.log(np.array([d.distance_m for d in distances]) / lengths)
    return float(np.exp(logs.mean())), logs.mean() - logs


def fit_height(unit: Camera, distances: Sequence[Distance]) -> Camera:
    """`unit` (any height) at the height that best fits the distances."""
    if not distances:
        raise CalibrationError("no known distance to fix the scale")
    height, _ = _height_and_residuals(at_height(unit, 1.0), distances)
    if not np.isfinite(height):
        raise CalibrationError("a known distance's point is at or above the horizon of this calibration")
    return at_height(unit, height)


DISTANCE_ERROR = 0.02  # a labelled distance's typical relative error: its residuals' unit


def relative_residuals(unit: Camera, distances: Sequence[Distance]) -> np.ndarray:
    """log(h L_i / D_i) at the best height, in units of DISTANCE_ERROR (large where a point has
    no road point)."""
    _, r = _height_and_residuals(at_height(unit, 1.0), distances)
    return np.where(np.isfinite(r), r, 50 * DISTANCE_ERROR) / DISTANCE_ERROR


def fit_parameters(
    unit_for: Callable[[np.ndarray], Camera],
    distances: Sequence[Distance],
    x0: np.ndarray,
    x_scale: np.ndarray,
    extra: Callable[[Camera], np.ndarray] | None = None,
    fitted: dict | None = None,
) -> Camera:
    """The camera of parameters x (any height) whose road lengths best fit the distances, by
    nonlinear least squares from x0; `extra(camera)` adds residuals in the same units (errors
    divided by their typical size). The height then follows in closed form. `fitted`, if given,
    receives the parameters (`x`) and their standard errors (`x_std`, from the Jacobian at the
    fit: what distances off by DISTANCE_ERROR each leave unfixed; inf where they fix nothing)."""
    if len(distances) < 2:
        raise CalibrationError("fitting the camera to known distances needs at least 2 of them")
    size = len(distances) + (len(extra(unit_for(x0))) if extra is not None else 0)

    def cost(x: np.ndarray) -> np.ndarray:
        try:
            unit = unit_for(x)
        except CalibrationError:
            return np.full(size, 1e3)
        r = relative_residuals(unit, distances)
        return np.concatenate([r, extra(unit)]) if extra is not None else r

    found = least_squares(cost, x0, x_scale=x_scale)
    if fitted is not None:
        information = found.jac.T @ found.jac
        try:
            covariance = np.linalg.inv(information)
            std = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
        except np.linalg.LinAlgError:
            std = np.full(len(found.x), np.inf)
        fitted.update(x=found.x, x_std=std)
    return fit_height(unit_for(found.x), distances)


def best_focal_on_grid(
    unit_for_focal: Callable[[float], Camera],
    distances: Sequence[Distance],
    focal_range_px: tuple[float, float],
) -> float:
    """A starting focal length: the best of a logarithmic grid over the range."""
    grid = np.geomspace(focal_range_px[0], focal_range_px[1], 240)
    costs = []
    for focal in grid:
        try:
            r = relative_residuals(unit_for_focal(float(focal)), distances)
        except CalibrationError:
            r = np.array([np.inf])
        costs.append(float(r @ r))
    best = int(np.argmin(costs))
    if not np.isfinite(costs[best]):
        raise CalibrationError("no focal length puts every known distance on the road")
    if best in (0, len(grid) - 1):
        raise CalibrationError(
            "the known distances do not fix the focal length (the best fit is at the edge of "
            f"{focal_range_px[0]:.0f}-{focal_range_px[1]:.0f} px): give distances both along and across the road"
        )
    return float(grid[best])


def residuals(camera: Camera, distances: Sequence[Distance]) -> list[dict]:
    """Per distance: expected and measured metres and the residual in per cent."""
    out = []
    for d, length in zip(distances, lengths_m(camera, distances), strict=True):
        finite = bool(np.isfinite(length))
        out.append(
            {
                "name": d.name,
                "expected_m": d.distance_m,
                "measured_m": round(float(length), 3) if finite else None,
                "residual_percent": round(100 * (float(length) / d.distance_m - 1), 2) if finite else None,
            }
        )
    return out
