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
  within four standard errors (plus 0.3 m of box breathing) of their mean for `rest_s`, the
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

import numpy as np

from traffic3d.core.kinematics.track import Sample


@dataclass(frozen=True)
class ArtefactParams:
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
    a vehicle can launch."""

    BREATHING_M = 0.3  # a box at rest still breathes by this much on the road

    def __init__(self, p: ArtefactParams):
        self.p = p
        self.recent: deque[tuple[float, float, float]] = deque()
        self.anchor: tuple[float, float, float] | None = None  # x, y, radius
        self.last_at_rest_s = 0.0

    def leaves_too_fast(self, t: float, x: float, y: float, sigma_m: float) -> bool:
        """Add a position; True when it is another object's (the caller starts a new piece)."""
        if self.anchor is not None:
            ax, ay, radius = self.anchor
            distance = math.hypot(x - ax, y - ay)
            if distance <= radius:
                self.last_at_rest_s = t
            else:
                # it left the place within `radius`, at most at sqrt(2 a r), and has sped up since
                tau, a = t - self.last_at_rest_s, self.p.accel_max_mps2
                if distance > radius + math.sqrt(2 * a * radius) * tau + 0.5 * a * tau * tau + 4.0 * sigma_m:
                    self.reset()
                    return True
        recent = self.recent
        recent.append((t, x, y))
        while recent[0][0] < t - self.p.rest_s:
            recent.popleft()
        if recent[-1][0] - recent[0][0] >= 0.9 * self.p.rest_s:
            points = np.array(recent)[:, 1:]
            centre = points.mean(axis=0)
            radius = 4.0 * sigma_m + self.BREATHING_M
            at_rest = float(np.max(np.hypot(*(points - centre).T))) <= radius
            # a new place of rest; a vehicle creeping off keeps the place it rested at
            if at_rest and (self.anchor is None or math.dist(centre, self.anchor[:2]) > self.anchor[2]):
                self.anchor = (float(centre[0]), float(centre[1]), radius)
                self.last_at_rest_s = t
        return False

    def reset(self) -> None:
        self.recent.clear()
        self.anchor = None
