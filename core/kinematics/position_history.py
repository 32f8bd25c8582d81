"""A track's recent road positions and the velocity fitted to them, as the projectors keep them.

Both projectors (`ground`, `homography`) hold one `PositionHistory` per track: the (t, x, y) of
the last `window_s` of one kind of point, the heading last measured, and when the track was last
seen, so that stale tracks can be forgotten.
"""

import math
from collections import deque

import numpy as np

from traffic3d.schemas import GroundState


class PositionHistory:
    """The recent road positions of one track, of one kind of point (footprint centres or box bottom centres),
    for its velocity, heading and the switch between kinds."""

    __slots__ = ("born_s", "from_footprint", "had_footprint", "heading_rad", "last_seen_s", "positions")

    def __init__(self) -> None:
        self.positions: deque[tuple[float, float, float]] = deque()  # (t, x, y) of one kind of point
        self.from_footprint = False  # which kind: footprint centres or bottom centres
        self.had_footprint = False  # whether any position was a footprint centre
        self.heading_rad: float | None = None
        self.last_seen_s = 0.0
        self.born_s: float | None = None  # when the first position came

    def add(self, t: float, xy: np.ndarray, from_footprint: bool, window_s: float) -> None:
        """Add a road position at time `t`, keeping `window_s` of them; a change of the kind of point
        starts the history again."""
        if self.born_s is None:
            self.born_s = t
        self.had_footprint |= from_footprint
        if from_footprint != self.from_footprint:
            self.positions.clear()  # two kinds of point do not make one trajectory
            self.from_footprint = from_footprint
        self.positions.append((t, float(xy[0]), float(xy[1])))
        while self.positions[0][0] < t - window_s:
            self.positions.popleft()

    def state(
        self,
        frame: int,
        track_id: int,
        xy: np.ndarray,
        velocity: tuple[float, float] | None,
        heading_min_speed_mps: float,
        sigma_m: float | None,
        footprint: list[tuple[float, float]] | None = None,
    ) -> GroundState:
        """The valid ground state at `xy` moving at `velocity`; the heading is measured from the
        velocity above `heading_min_speed_mps` and held (from this history) below it."""
        speed = None
        if velocity is not None:
            speed = math.hypot(*velocity)
            if speed >= heading_min_speed_mps:
                self.heading_rad = math.atan2(velocity[1], velocity[0])
        return GroundState(
            frame=frame,
            track_id=track_id,
            valid=True,
            x_m=float(xy[0]),
            y_m=float(xy[1]),
            vx_mps=None if velocity is None else velocity[0],
            vy_mps=None if velocity is None else velocity[1],
            speed_mps=speed,
            heading_rad=self.heading_rad,
            position_sigma_m=sigma_m,
            footprint_m=footprint,
        )


def slope_velocity(samples: deque, window_s: float) -> tuple[float, float] | None:
    """Least-squares velocity of (t, x, y) samples; None until they span a third of the window."""
    n = len(samples)
    if n < 2 or samples[0][0] > samples[-1][0] - window_s / 3:
        return None
    # one pass over a few dozen samples in Python costs less than making them an array
    t0 = samples[0][0]
    st = sx = sy = stt = stx = sty = 0.0
    for t, x, y in samples:
        t -= t0
        st += t
        sx += x
        sy += y
        stt += t * t
        stx += t * x
        sty += t * y
    spread = stt - st * st / n
    return (stx - st * sx / n) / spread, (sty - st * sy / n) / spread


def spectral_norms(matrices: np.ndarray) -> np.ndarray:
    """The largest singular value of each 2x2 matrix (N x 2 x 2), in closed form: the mean of
    the norms of its conformal and anti-conformal parts (no cancellation, unlike the
    eigenvalues of M^T M)."""
    a, b = matrices[:, 0, 0], matrices[:, 0, 1]
    c, d = matrices[:, 1, 0], matrices[:, 1, 1]
    return (np.hypot(a + d, b - c) + np.hypot(a - d, b + c)) / 2


def forget_stale(memory: dict[int, PositionHistory], now_s: float, horizon_s: float) -> None:
    """Drop the histories of tracks unseen for longer than `horizon_s`."""
    for track_id in [k for k, m in memory.items() if now_s - m.last_seen_s > horizon_s]:
        del memory[track_id]


def bottom_cut_by_border(
    box: tuple[float, float, float, float],
    size_px: tuple[int, int],
    margin_px: float,
    any_edge: bool,
    sides: bool = False,
) -> bool:
    """Whether the image border cuts the box where its ground point is read: the bottom edge
    (where the vehicle meets the road); a side too with `sides` (the bottom centre then slides
    along the visible part, not with the vehicle, so a vehicle leaving at the side seems to
    turn); any edge when `any_edge` (a box centre)."""
    if margin_px <= 0:
        return False
    width, height = size_px
    x1, y1, x2, y2 = box
    if y2 > height - margin_px:
        return True
    side = x1 < margin_px or x2 > width - margin_px
    return (sides and side) or (any_edge and (side or y1 < margin_px))
