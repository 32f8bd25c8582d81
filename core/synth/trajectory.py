"""Scripted ground trajectories: straight runs, arcs, speed changes and waits, sampled at the
frame rate into positions, headings and speeds."""

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trajectory:
    """Ground motion sampled per frame: t (s), x, y (m), heading (rad), speed (m/s)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    speed: np.ndarray


@dataclass
class Script:
    """Builds a trajectory piece by piece, starting at a pose and a speed."""

    x: float
    y: float
    heading_deg: float
    speed: float
    fps: float = 30.0
    start_s: float = 0.0
    _pts: list[tuple[float, float, float, float]] = field(default_factory=list)
    marks: dict[str, int] = field(default_factory=dict)  # named sample indices, e.g. turn start

    def __post_init__(self) -> None:
        self.h = math.radians(self.heading_deg)
        self._emit()

    def _emit(self) -> None:
        self._pts.append((self.x, self.y, self.h, self.speed))

    def mark(self, name: str) -> "Script":
        """Name the last sample, for the scene's events to refer to."""
        self.marks[name] = len(self._pts) - 1
        return self

    def _step(self, turn_rate: float = 0.0, accel: float = 0.0, target: float | None = None) -> None:
        dt = 1.0 / self.fps
        v0 = self.speed
        v1 = v0 + accel * dt
        if target is not None:
            v1 = min(v1, target) if accel >= 0 else max(v1, target)
        v1 = max(v1, 0.0)
        distance = (v0 + v1) / 2 * dt
        mid = self.h + turn_rate * dt / 2
        self.x += distance * math.cos(mid)
        self.y += distance * math.sin(mid)
        self.h += turn_rate * dt
        self.speed = v1
        self._emit()

    def straight(self, seconds: float) -> "Script":
        """Drive straight on at the current speed for `seconds`."""
        for _ in range(round(seconds * self.fps)):
            self._step()
        return self

    def arc(self, radius_m: float, angle_deg: float) -> "Script":
        """Turn at the current speed by angle (positive: left) on a circle of radius_m."""
        length = abs(math.radians(angle_deg)) * radius_m
        seconds = length / max(self.speed, 1e-6)
        steps = max(1, round(seconds * self.fps))
        rate = math.radians(angle_deg) / (steps / self.fps)
        for _ in range(steps):
            self._step(turn_rate=rate)
        return self

    def lane_change(self, lateral_m: float, seconds: float) -> "Script":
        """Move `lateral_m` sideways (positive: to the left) over `seconds` at the current speed, on
        two equal arcs, the first turning toward the new lane and the second back onto its line.
        Their angle θ and radius R follow from the lane change's length L (the speed times
        `seconds`): the two arcs shift the vehicle by 2R(1 - cos θ) over 2R sin θ, so
        tan(θ / 2) = |lateral_m| / L."""
        length = self.speed * seconds
        angle = 2 * math.atan2(abs(lateral_m), length)
        radius = length / (2 * math.sin(angle))
        side = math.copysign(1.0, lateral_m)
        return self.arc(radius, side * math.degrees(angle)).arc(radius, -side * math.degrees(angle))

    def change_speed(self, target: float, accel: float) -> "Script":
        """Speed up or brake at `accel` to `target` m/s."""
        a = abs(accel) if target > self.speed else -abs(accel)
        while abs(self.speed - target) > 1e-9:
            self._step(accel=a, target=target)
        return self

    def wait(self, seconds: float) -> "Script":
        """Stand still for `seconds`."""
        self.speed = 0.0
        return self.straight(seconds)

    def trajectory(self) -> Trajectory:
        """The script's samples as a trajectory (times, positions, headings, speeds)."""
        pts = np.array(self._pts)
        t = self.start_s + np.arange(len(pts)) / self.fps
        return Trajectory(t, pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3])

    def time_of(self, mark: str) -> float:
        """The time of a named sample, in seconds."""
        return self.start_s + self.marks[mark] / self.fps
