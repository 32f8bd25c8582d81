"""One track's kinematics, computed incrementally from its ground positions.

1. Velocity at each sample: the least-squares slope of x and y over a centred window. Its width
   follows the point's ground uncertainty sigma (metres, from the camera Jacobian): the slope of
   N points over a span T has a standard error of about sqrt(12 sigma^2 dt / T^3), so the span
   that keeps the speed error at `speed_sigma_mps` is T = (12 sigma^2 dt / speed_sigma^2)^(1/3),
   clamped to [min, max]. A fixed span is the special case min = max.
2. Speed v_r = |v| and heading v_theta = atan2(vy, vx), unwrapped along the track. Below
   `heading_min_speed_mps` the heading is undefined: it is held, and left out of the turn-rate
   fit, so that noise at rest cannot invent a turn.
3. Acceleration a_r and angular rate a_theta: least-squares slopes of v_r and v_theta over
   the window t0 - w .. t0 + w.

Windows are clipped to the track. With `speed_sigma_max_mps`, a velocity whose window is cut
short (a track's first and last moments) and whose standard error exceeds it is no velocity: a
track's birth is no motion evidence until its speed is known (a box's first frames read 5-10
km/h for a car at rest, 60-90 km/h for a far one). With `full_windows` a sample whose window would run past either
end of the track gets no slopes (the paper's literal rule); otherwise its window is truncated,
so a track's first and last moments still count. Samples come out with a lag of the largest
half-windows; `finish()` releases the rest when the track ends.
"""

import math
from bisect import bisect_left
from dataclasses import dataclass, field

from traffic3d.core.kinematics.running_fit import RunningFit


@dataclass(frozen=True)
class KinematicsParams:
    """The kinematic plugin's settings for one track's kinematics (no defaults here: they are
    the config's, `plugins/kinematic.py`)."""

    fps: float
    accel_window_s: float  # w: half-width of the slope window
    velocity_min_span_s: float
    velocity_max_span_s: float
    speed_sigma_mps: float
    heading_min_speed_mps: float
    full_windows: bool
    default_sigma_m: float
    speed_sigma_max_mps: float  # 0: any; else a speed known worse than this is no speed
    # sigma at which the velocity half-window grows from each size to the next (see below)
    _steps_m: tuple[float, ...] = field(default=(), init=False, compare=False, repr=False)
    _min_half: int = field(default=1, init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        # the half-window round(T(sigma) fps / 2), T = (12 sigma^2 dt / speed_sigma^2)^(1/3)
        # clamped to [min, max] span, is a step function of sigma: h(sigma) = h_min + the number of
        # steps at or below sigma, where the step to h + 1 is at T = (2h + 1) / fps
        dt = 1.0 / self.fps
        object.__setattr__(self, "_min_half", self._half_of_span(self.velocity_min_span_s))
        steps = [
            math.sqrt(((2 * h + 1) * dt) ** 3 * self.speed_sigma_mps**2 / (12.0 * dt))
            for h in range(self._min_half, self.max_velocity_half)
        ]
        object.__setattr__(self, "_steps_m", tuple(steps))

    def _half_of_span(self, span_s: float) -> int:
        return max(1, round(span_s * self.fps / 2))

    def velocity_half_samples(self, sigma_m: float) -> int:
        """Half-window in samples for a position error sigma_m (metres)."""
        return self._min_half + bisect_left(self._steps_m, sigma_m)

    @property
    def max_velocity_half(self) -> int:
        """The velocity window's largest half-width, in samples."""
        return self._half_of_span(self.velocity_max_span_s)

    @property
    def accel_half(self) -> int:
        """The slope window's half-width w, in samples."""
        return max(1, round(self.accel_window_s * self.fps))


@dataclass(slots=True)
class Sample:
    """One sample with all its kinematics; slopes are None where no window fits."""

    frame: int
    t: float
    speed_mps: float | None  # None where no velocity window fits
    heading_rad: float | None  # unwrapped; None until the vehicle first moves
    accel_mps2: float | None
    turn_rate_radps: float | None


class TrackKinematics:
    """The kinematics pipeline of one track (see the module docstring)."""

    def __init__(self, params: KinematicsParams):
        self.p = params
        self._positions = RunningFit()
        self._polar = RunningFit()  # speed (weight 0 without a velocity), heading (weight 0 when undefined)
        self._base = 0  # absolute index of _inputs[0]
        self._inputs: list[tuple[int, int, float]] = []  # (frame, velocity half-window, sigma_m)
        self._last_heading: float | None = None
        self._heading_from: int | None = None  # index of the first sample with a heading
        self._next_velocity = 0
        self._next_slope = 0
        self._accel_half = params.accel_half
        self._max_velocity_half = params.max_velocity_half

    def add(self, frame: int, t: float, x: float, y: float, sigma_m: float | None = None) -> list[Sample]:
        """Add a ground position; return the samples whose kinematics became final."""
        self._positions.append(t, x, y)
        sigma_m = sigma_m or self.p.default_sigma_m
        self._inputs.append((frame, self.p.velocity_half_samples(sigma_m), sigma_m))
        return self._advance(final=False)

    @property
    def held_samples(self) -> int:
        """How many samples its buffers hold (bounded by the windows and the trim step)."""
        return len(self._inputs) + len(self._positions.samples) + len(self._polar.samples)

    def finish(self) -> list[Sample]:
        """The track ended: release every remaining sample, with truncated windows."""
        return self._advance(final=True)

    def _advance(self, final: bool) -> list[Sample]:
        # the event stage's inner loop: attributes are read into locals once
        positions, polar, base = self._positions, self._polar, self._base
        full = self.p.full_windows
        sigma_max = self.p.speed_sigma_max_mps
        inputs = self._inputs
        n, first = positions.end, positions.first
        j = self._next_velocity
        while j < n:
            half = inputs[j - base][1]
            lo, hi = j - half, j + half
            if hi >= n and not final:
                break
            if full and (lo < 0 or hi >= n):
                velocity = None
            else:
                a, b = (lo if lo > first else first), (hi if hi < n else n - 1)
                velocity = positions.slopes(a, b)
                if velocity[0] is None or (
                    sigma_max and b - a < 2 * half and self._truncated_error(b - a + 1, j - base) > sigma_max
                ):
                    velocity = None
            self._push_polar(positions.samples[j - first][0], velocity)
            j += 1
        self._next_velocity = ready = j
        out = []
        w = self._accel_half
        m = self._next_slope
        first, polar_samples = polar.first, polar.samples
        heading_from = ready if self._heading_from is None else self._heading_from
        while m < ready:
            if m + w >= ready and not final:
                break
            # in literal mode the window must lie inside the whole track, known only at the end
            last = ready - 1 if final else m + w
            lo, hi = m - w, m + w
            accel = turn_rate = None
            if not (full and (lo < 0 or hi > last)):
                accel, turn_rate = polar.slopes(lo if lo > first else first, hi if hi < last else last)
                if accel is None:
                    turn_rate = None
                elif turn_rate is None:
                    turn_rate = 0.0
            t, speed, heading, speed_weight, _ = polar_samples[m - first]
            out.append(
                Sample(
                    inputs[m - base][0],
                    t,
                    speed if speed_weight else None,
                    heading if m >= heading_from else None,
                    accel,
                    turn_rate,
                )
            )
            m += 1
        self._next_slope = m
        if m - base > 256 + w + self._max_velocity_half:
            self._trim()
        return out

    def _truncated_error(self, points: int, i: int) -> float:
        """The speed's standard error from `points` positions of error sigma, one frame apart:
        sigma sqrt(12 / (N (N^2 - 1))) / dt (a track's first and last moments, where the window
        is cut short)."""
        return self._inputs[i][2] * math.sqrt(12.0 / (points * (points * points - 1))) * self.p.fps

    def _push_polar(self, t: float, velocity) -> None:
        speed = None
        heading_weight = 0.0
        if velocity is not None:
            vx, vy = velocity
            speed = math.hypot(vx, vy)
            if speed >= self.p.heading_min_speed_mps:
                measured = math.atan2(vy, vx)
                if self._last_heading is None:
                    self._last_heading = measured
                    self._heading_from = self._polar.end
                else:
                    self._last_heading += math.remainder(measured - self._last_heading, math.tau)
                heading_weight = 1.0
        # a speed of weight 0 is no speed, a heading before _heading_from none
        self._polar.append(
            t, speed or 0.0, self._last_heading or 0.0, 0.0 if speed is None else 1.0, heading_weight
        )

    def _trim(self) -> None:
        keep = min(self._next_velocity - self._max_velocity_half, self._next_slope - self._accel_half) - 1
        if keep - self._base < 256:
            return
        self._positions.trim(keep)
        self._polar.trim(keep)
        drop = keep - self._base
        del self._inputs[:drop]
        self._base = keep
