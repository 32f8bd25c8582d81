"""The `split_on_artefacts` policy: motion no vehicle can make cuts a track's kinematics in two.

Real trackers hand a track from one vehicle to another (two vehicles crossing, a merged box
that splits again) and from a static false detection (a signal head read as a truck) to a
passing car. Read as one vehicle's motion, the hand-over is a 100-270 degree turn, a U-turn, or
a start out of a long rest. Two tests find it, and either cuts the track into pieces that are
decided apart, nothing inferred across the cut (a piece's ends are not the vehicle's appearing
or vanishing):

* **a position jump**: the ground point moves farther between two states than a vehicle at
  `speed_max_mps` could, plus four standard errors of the two positions (a jump of identity
  between vehicles side by side in the near field, or to a car passing a static false box).
  The track's kinematics end at the last state before the jump (their windows are truncated
  there, so nothing after it leaks in) and begin again at the jump.
* **a departure from rest faster than any launch**: once the track's positions have stayed
  within four standard errors (plus 0.3 m of box breathing) of one place for `rest_s`, the
  vehicle is at rest there. A vehicle last seen within that radius r of it tau seconds ago left
  it at most at sqrt(2 a_max r) and has sped up by a_max since, so it is within
  r + sqrt(2 a_max r) tau + a_max tau^2 / 2; a point farther than that plus four standard errors
  is another object taking the track over (a static false box handed to a passing car). Where
  the position is known only to a metre or more, a car passing within a few metres of the box
  fits that bound and is not caught.
* **an acceleration no vehicle has**: under way (>= `speed_min_mps`), a total acceleration
  sqrt(a_r^2 + (v a_theta)^2) above `accel_max_mps2`, or at any speed a change of speed faster
  than that. Tyres give about 1 g (emergency braking 0.8-0.9 g); the default, 15 m/s^2, leaves
  half a g for the fitted velocity's own error where a box changes shape in a turn (at 10 m/s^2
  the demo's bgsub boxes lost two true turns). The fitted
  velocity smears a hand-over over its window, so the samples within `quiet_s` of such a sample
  (the reach of the velocity and slope windows) are left out on both sides: the kinematic plugin
  holds samples back by `quiet_s` before deciding on them.

Impacts are the collision plugin's business: a crash's deceleration beyond 1 g cuts the track
here, and the collision is still reported there.
"""

import math
from collections import deque
from dataclasses import dataclass

from traffic3d.core.kinematics.track import Sample


@dataclass(frozen=True)
class ArtefactParams:
    """The physical limits past which a track's motion is a tracking artefact: top speed, top acceleration,
    the speed a heading is judged at, and the windows' reach."""

    speed_max_mps: float  # no road vehicle moves faster
    accel_max_mps2: float  # nor accelerates, brakes or corners harder
    speed_min_mps: float  # heading is judged only under way
    quiet_s: float  # the reach of the velocity and slope windows
    rest_s: float = 2.0  # positions this long in one place are a vehicle at rest


def position_jump(
    p: ArtefactParams, dt_s: float, from_xy: tuple[float, float], to_xy: tuple[float, float], sigma_m: float
) -> bool:
    """Whether the ground point moved farther in dt_s than a vehicle can (sigma_m: the larger
    position standard error of the two states)."""
    step = math.hypot(to_xy[0] - from_xy[0], to_xy[1] - from_xy[1])
    return step > p.speed_max_mps * dt_s + 4.0 * math.sqrt(2.0) * sigma_m


def impossible_motion(p: ArtefactParams, s: Sample) -> bool:
    """Whether a sample's acceleration is beyond any vehicle's."""
    if s.accel_mps2 is not None and abs(s.accel_mps2) > p.accel_max_mps2:
        return True
    if s.speed_mps is None or s.speed_mps < p.speed_min_mps or s.turn_rate_radps is None:
        return False
    lateral = s.speed_mps * s.turn_rate_radps
    return math.hypot(s.accel_mps2 or 0.0, lateral) > p.accel_max_mps2


class RestWatch:
    """Where a track has been at rest, and whether a new position leaves that place faster than
    a vehicle can launch. The place is the centre of the box that bounds the last `rest_s` of
    positions, kept by sliding minima and maxima (O(1) a position)."""

    BREATHING_M = 0.3  # a box at rest still breathes by this much on the road

    def __init__(self, p: ArtefactParams):
        self.p = p
        self.times: deque[float] = deque()
        # (t, value): min x, max x, min y, max y
        self.extremes: list[deque[tuple[float, float]]] = [deque(), deque(), deque(), deque()]
        self.anchor: tuple[float, float, float] | None = None  # x, y, radius
        self.last_at_rest_s = 0.0

    def leaves_too_fast(self, t: float, x: float, y: float, sigma_m: float) -> bool:
        """Add a position; True when it is another object's (the caller starts a new piece)."""
        radius = 4.0 * sigma_m + self.BREATHING_M
        if self.anchor is not None:
            ax, ay, anchor_radius = self.anchor
            distance = math.hypot(x - ax, y - ay)
            if distance <= anchor_radius:
                self.last_at_rest_s = t
            else:
                # it left the place within its radius r at most at sqrt(2 a r), and sped up since
                tau, a = t - self.last_at_rest_s, self.p.accel_max_mps2
                reach = anchor_radius + math.sqrt(2 * a * anchor_radius) * tau + 0.5 * a * tau * tau
                if distance > reach + 4.0 * sigma_m:
                    self.reset()
                    return True
        oldest = t - self.p.rest_s
        self.times.append(t)
        while self.times[0] < oldest:
            self.times.popleft()
        for k, (value, sign) in enumerate(((x, 1.0), (x, -1.0), (y, 1.0), (y, -1.0))):
            window = self.extremes[k]
            while window and sign * window[-1][1] >= sign * value:
                window.pop()
            window.append((t, value))
            while window[0][0] < oldest:
                window.popleft()
        if self.times[-1] - self.times[0] >= 0.9 * self.p.rest_s:
            (_, x0), (_, x1), (_, y0), (_, y1) = (w[0] for w in self.extremes)
            # every position within `radius` of the box's centre: at rest there
            if math.hypot(x1 - x0, y1 - y0) <= 2.0 * radius:
                centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
                # a new place of rest; a vehicle creeping off keeps the place it rested at
                if self.anchor is None or math.dist(centre, self.anchor[:2]) > self.anchor[2]:
                    self.anchor = (centre[0], centre[1], radius)
                    self.last_at_rest_s = t
        return False

    def reset(self) -> None:
        """Forget the track's rest (its kinematics were cut)."""
        self.times.clear()
        for window in self.extremes:
            window.clear()
        self.anchor = None
