"""The road vehicles a pairwise rule watches (the collision plugin's near misses and contacts):
for each track, its footprints of the last seconds and its measured velocities; for each
frame, its `Shape`.

A shape is the footprint to test (the fitted one, else a default rectangle along the heading of
the vehicle's last motion, else a default square: the box alone says no more), the velocity, and
whether a prediction may use that velocity. It may once the velocity has been measured for
`accel_span_s` and every velocity of that span is within reach of it at `max_accel_mps2` (a
jumping box swings its velocity faster than any vehicle can; a velocity first measured less than
the span ago cannot be checked yet: a far car's new track read 60 m/s behind a car at 37 m/s on
CDnet's highway with YOLOX, converging over a second). States faster than `max_speed_mps`, and
footprints no single road vehicle has (`max_length_m`, `max_width_m`: merged blobs), have no
shape.
"""

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from traffic3d.core.geometry.polygons import box_footprint
from traffic3d.schemas import GroundState


@dataclass(frozen=True)
class VehicleLimits:
    """What a road vehicle can be and do, and how long its past is kept."""

    max_speed_mps: float
    max_length_m: float
    max_width_m: float
    max_accel_mps2: float
    accel_span_s: float  # the span the acceleration check compares velocities over
    heading_min_speed_mps: float  # slower, the direction of motion is not kept
    default_length_m: float
    default_width_m: float
    footprints_s: float  # how long footprints are kept
    velocities_s: float  # how long velocities are kept (at least accel_span_s)


@dataclass(frozen=True)
class PastFootprints:
    """A vehicle's kept footprints as arrays: (T, 4, 2), their ages (s, (T,)), their centres
    (T, 2) and the largest circumradius among them."""

    footprints: np.ndarray
    ages_s: np.ndarray
    centres: np.ndarray
    radius_m: float


class Shape:
    """One vehicle in this frame: footprint, velocity (None: not measured), whether that velocity
    may be used for a prediction, the heading and the position's standard error."""

    __slots__ = ("footprint", "heading_rad", "predictable", "sigma_m", "velocity")

    def __init__(self, footprint, velocity, predictable, heading_rad, sigma_m) -> None:
        self.footprint, self.velocity, self.predictable = footprint, velocity, predictable
        self.heading_rad, self.sigma_m = heading_rad, sigma_m


class Vehicle:
    """What is remembered of one track: its recent footprints and measured velocities, the
    heading of its last motion and when it was last seen."""

    __slots__ = ("_past", "heading_rad", "history", "last_s", "velocities")

    def __init__(self) -> None:
        self.history: deque[tuple[float, np.ndarray]] = deque()  # (time, footprint)
        self.velocities: deque[tuple[float, np.ndarray]] = deque()  # (time, measured velocity)
        self.heading_rad: float | None = None
        self.last_s = -math.inf
        self._past: tuple[float, PastFootprints] | None = None  # built once a frame

    def past(self) -> PastFootprints | None:
        """The kept footprints as arrays (built once a frame); None under two."""
        if len(self.history) < 2:
            return None
        if self._past is None or self._past[0] != self.last_s:
            footprints = np.array([f for _, f in self.history])
            stamps = np.array([t for t, _ in self.history])
            centres = footprints.mean(axis=1)
            radius = float(np.linalg.norm(footprints - centres[:, None], axis=2).max())
            self._past = (self.last_s, PastFootprints(footprints, stamps[-1] - stamps, centres, radius))
        return self._past[1]

    def travel_heading(self, min_travel_m: float) -> float | None:
        """The direction of the vehicle's travel over its kept footprints (from the oldest one's
        centre to the newest's), None where it moved less than `min_travel_m`: the path it has
        driven, where its velocity is only what its box did over the last fraction of a second."""
        if len(self.history) < 2:
            return None
        dx, dy = self.history[-1][1].mean(axis=0) - self.history[0][1].mean(axis=0)
        return float(math.atan2(dy, dx)) if math.hypot(dx, dy) >= min_travel_m else None

    def braking_mps2(self, now_s: float, span_s: float) -> float:
        """How hard the vehicle is braking: minus the least-squares slope of its measured speed
        over the last `span_s` (most of it seen), 0 where it is not slowing or not known."""
        recent = []
        for t, v in reversed(self.velocities):  # newest first: only the span's are read
            if now_s - t > span_s:
                break
            recent.append((t, math.hypot(v[0], v[1])))
        if len(recent) < 3 or recent[0][0] - recent[-1][0] < 0.8 * span_s:
            return 0.0
        # the least-squares slope written out: a dozen samples a vehicle a frame, for every
        # vehicle near another, where np.polyfit's call costs more than its arithmetic (at 80
        # vehicles, `bench junction` ran half as long again with it)
        n = len(recent)
        mean_t = sum(t for t, _ in recent) / n
        mean_v = sum(v for _, v in recent) / n
        spread = sum((t - mean_t) ** 2 for t, _ in recent)
        slope = sum((t - mean_t) * (v - mean_v) for t, v in recent) / spread
        return max(0.0, -slope)

    def path_speed_mps(self, now_s: float, span_s: float) -> float | None:
        """The speed now along the vehicle's path: the slope, at the newest footprint, of a
        quadratic fitted to the distance its footprint centres covered over the last `span_s`
        (most of it seen; None where it is not, or where it has hardly moved). A velocity fitted
        over a window is the window's middle's: a quarter second old for a 0.5 s window, 0.6 m/s
        too fast for a car braking at 2.5 m/s^2."""
        recent = [(t, f.mean(axis=0)) for t, f in self.history if now_s - t <= span_s]
        if len(recent) < 5 or recent[-1][0] - recent[0][0] < 0.8 * span_s:
            return None
        points = np.array([p for _, p in recent])
        travel = points[-1] - points[0]
        length = float(np.hypot(*travel))
        if length < 0.2:
            return None
        along = (points - points[0]) @ (travel / length)
        _, slope_now, _ = np.polyfit(np.array([t for t, _ in recent]) - now_s, along, 2)
        return max(0.0, float(slope_now))

    def velocities_after(self, after_s: float, count: int) -> list[tuple[float, np.ndarray]]:
        """The last `count` measured velocities later than `after_s`, oldest first."""
        return [(t, v) for t, v in self.velocities if t > after_s][-count:]

    def settled_velocity(self, now_s: float, span_s: float, tolerance_mps: float) -> np.ndarray | None:
        """The velocity if it has held within `tolerance_mps` of its mean for `span_s` (most of
        it seen), else None: a change can only be measured from a velocity that was known (a
        young track's is still converging)."""
        recent = [(t, v) for t, v in self.velocities if now_s - t <= span_s]
        if len(recent) < 2 or recent[-1][0] - recent[0][0] < 0.8 * span_s:
            return None
        mean = np.mean([v for _, v in recent], axis=0)
        if max(float(np.linalg.norm(v - mean)) for _, v in recent) > tolerance_mps:
            return None
        return recent[-1][1]


class RoadVehicles:
    """The vehicles of a stream, by track, and each frame's shape of them."""

    def __init__(self, limits: VehicleLimits) -> None:
        self.limits = limits
        self.vehicles: dict[int, Vehicle] = {}

    def shape(self, s: GroundState, now_s: float) -> Shape | None:
        """Remember this state of its track and give its shape (None: no road vehicle's)."""
        c = self.limits
        vehicle = self.vehicles.setdefault(s.track_id, Vehicle())
        velocity = None if s.vx_mps is None or s.vy_mps is None else np.array([s.vx_mps, s.vy_mps])
        if velocity is not None and float(np.hypot(*velocity)) > c.max_speed_mps:
            return None
        predictable = velocity is not None and self._accel_plausible(vehicle, now_s, velocity)
        if velocity is not None and float(np.hypot(*velocity)) >= c.heading_min_speed_mps:
            vehicle.heading_rad = float(np.arctan2(velocity[1], velocity[0]))
        heading = s.heading_rad if s.heading_rad is not None else vehicle.heading_rad
        centre = np.array([s.x_m, s.y_m])
        if s.footprint_m is not None:
            footprint = np.array(s.footprint_m)
            length, width = _extent(footprint)
            if length > c.max_length_m or width > c.max_width_m:
                return None
        elif heading is not None:
            footprint = box_footprint(centre, heading, c.default_length_m, c.default_width_m)
        else:
            footprint = box_footprint(centre, 0.0, c.default_width_m, c.default_width_m)
        vehicle.last_s = now_s
        vehicle.history.append((now_s, footprint))
        while now_s - vehicle.history[0][0] > c.footprints_s:
            vehicle.history.popleft()
        return Shape(footprint, velocity, predictable, heading, s.position_sigma_m or 0.0)

    def _accel_plausible(self, vehicle: Vehicle, now_s: float, velocity: np.ndarray) -> bool:
        """Remember the velocity; whether it has been measured for `accel_span_s` and every
        velocity of that span is within reach of it at `max_accel_mps2`."""
        c = self.limits
        history = vehicle.velocities
        history.append((now_s, velocity))
        while now_s - history[0][0] > max(c.accel_span_s, c.velocities_s):
            history.popleft()
        if now_s - history[0][0] < c.accel_span_s - 1e-9:
            return False
        recent = [v for t, v in history if now_s - t <= c.accel_span_s]
        change = max(float(np.linalg.norm(velocity - v)) for v in recent)
        return change <= c.max_accel_mps2 * c.accel_span_s

    def forget(self, now_s: float, keep_s: float) -> bool:
        """Forget the vehicles unseen for `keep_s`; whether any were."""
        gone = [k for k, v in self.vehicles.items() if now_s - v.last_s > keep_s]
        for track_id in gone:
            del self.vehicles[track_id]
        return bool(gone)


def _extent(footprint: np.ndarray) -> tuple[float, float]:
    """(length, width) of a footprint quadrangle: its longer and shorter side."""
    sides = np.linalg.norm(np.roll(footprint, -1, axis=0) - footprint, axis=1)
    return float(sides.max()), float(sides.min())
