"""`collision`: predicted collisions between vehicles on the road plane (Yu et al., DESIGN.md §3).

Every frame, each vehicle's footprint quadrangle is moved along its ground velocity at constant
speed, shape kept, over `horizon_s`; for each pair that is closing in, the first predicted time
at which the two quadrangles come within `contact_margin_m` is its time to contact. A pair whose
contact is predicted on `confirm_frames` consecutive frames, within `ttc_max_s`, becomes one
`vehicle_collision` event naming both tracks, from the first warning to the predicted contact,
with the time to contact and a score that rises as contact nears. A vehicle without a fitted
footprint gets a default-sized rectangle along its heading.

Only states that describe one vehicle whose motion is measured are predicted; the others are
left out of the frame's pairs (they say nothing about a collision either way):
* no ground velocity yet (a new track): unknown motion, not a vehicle at rest;
* faster than `max_speed_mps`;
* a footprint longer or wider than any road vehicle (`max_length_m`, `max_width_m`): two
  vehicles merged into one blob, or a segmentation artefact;
* a velocity that moved, within the last `accel_span_s`, further than tyres allow over that
  span (`max_accel_mps2`, about 1 g): the box is jumping, and its velocity is not the vehicle's.
"""

import math
from collections import deque

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.actev.names import COLLISION
from traffic3d.core.geometry.polygons import box_footprint, polygon_distance, polygon_distances
from traffic3d.core.hooks import hookimpl
from traffic3d.schemas import Event, FrameMeta, GroundState


class CollisionConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    horizon_s: float = Field(2.0, gt=0, description="how far ahead motion is predicted")
    step_s: float = Field(0.05, gt=0, description="time step of the prediction")
    ttc_max_s: float = Field(1.5, gt=0, description="warn when contact is predicted sooner than this")
    contact_margin_m: float = Field(0.1, ge=0, description="footprints closer than this are in contact")
    confirm_frames: int = Field(3, ge=1, description="consecutive frames a prediction must hold")
    min_closing_speed_mps: float = Field(
        0.5, ge=0, description="pairs closing slower than this are not warned"
    )
    max_speed_mps: float = Field(
        60.0, gt=0, description="faster than 216 km/h is a tracking artefact, not a vehicle"
    )
    max_length_m: float = Field(
        25.0, gt=0, description="longer footprints are not one vehicle (the longest road trains: 25.25 m)"
    )
    max_width_m: float = Field(
        3.0, gt=0, description="wider footprints are not one vehicle (legal width 2.55-2.6 m)"
    )
    max_accel_mps2: float = Field(
        9.81, gt=0, description="tyre friction (about 1 g) bounds a vehicle's acceleration before impact"
    )
    accel_span_s: float = Field(
        0.25, gt=0, description="span the acceleration check compares velocities over"
    )
    default_length_m: float = Field(4.5, gt=0, description="footprint length when none was fitted")
    default_width_m: float = Field(1.8, gt=0, description="footprint width when none was fitted")


def time_to_contact(
    a: np.ndarray, va: np.ndarray, b: np.ndarray, vb: np.ndarray, config: CollisionConfig
) -> float | None:
    """First predicted time two moving footprints come within the contact margin, or None."""
    reach = np.linalg.norm(a.mean(0) - b.mean(0)) - (_radius(a) + _radius(b))
    relative = np.linalg.norm(va - vb)
    if reach > relative * config.horizon_s + config.contact_margin_m:
        return None  # cannot meet within the horizon
    taus = np.arange(0.0, config.horizon_s + 1e-9, config.step_s)
    shift = (vb - va)[None, None, :] * taus[:, None, None]  # b as seen from a, at every step
    near = polygon_distances(np.broadcast_to(a, (len(taus), *a.shape)), b[None] + shift)
    hits = np.flatnonzero(near <= config.contact_margin_m)
    return float(taus[hits[0]]) if len(hits) else None


def _extent(footprint: np.ndarray) -> tuple[float, float]:
    """(length, width) of a footprint quadrangle: its longer and shorter side."""
    sides = np.linalg.norm(np.roll(footprint, -1, axis=0) - footprint, axis=1)
    return float(sides.max()), float(sides.min())


def _radius(footprint: np.ndarray) -> float:
    return float(np.linalg.norm(footprint - footprint.mean(0), axis=1).max())


class _Pair:
    __slots__ = ("closing_mps", "first_frame", "last_frame", "reported", "streak", "ttc_s")

    def __init__(self, frame: int):
        self.first_frame = frame
        self.last_frame = frame
        self.streak = 0
        self.ttc_s = math.inf
        self.closing_mps = 0.0
        self.reported = False


class CollisionEvents:
    """Pairs of vehicles predicted to collide, warned before contact."""

    name = "collision"
    config_model = CollisionConfig

    def __init__(self, config: CollisionConfig):
        self.config = config
        self.pairs: dict[tuple[int, int], _Pair] = {}
        self.fps = 30.0

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.pairs = {}
        self.first_gap: dict[tuple[int, int], float] = {}
        self.velocities: dict[int, deque[tuple[float, np.ndarray]]] = {}
        self.fps = stream.fps

    def _shape(self, s: GroundState, now_s: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The state's footprint and velocity, or None when it cannot be predicted (see above)."""
        c = self.config
        if s.vx_mps is None or s.vy_mps is None:
            return None
        velocity = np.array([s.vx_mps, s.vy_mps])
        if float(np.hypot(*velocity)) > c.max_speed_mps or not self._accel_plausible(
            s.track_id, now_s, velocity
        ):
            return None
        if s.footprint_m is not None:
            footprint = np.array(s.footprint_m)
            length, width = _extent(footprint)
            return (footprint, velocity) if length <= c.max_length_m and width <= c.max_width_m else None
        if s.heading_rad is None:
            return None
        centre = np.array([s.x_m, s.y_m])
        return box_footprint(centre, s.heading_rad, c.default_length_m, c.default_width_m), velocity

    def _accel_plausible(self, track_id: int, now_s: float, velocity: np.ndarray) -> bool:
        """Whether every velocity of the last `accel_span_s` is within reach of this one at
        `max_accel_mps2` (a jumping box swings its velocity faster than any vehicle can)."""
        c = self.config
        history = self.velocities.setdefault(track_id, deque())
        history.append((now_s, velocity))
        while now_s - history[0][0] > c.accel_span_s:
            history.popleft()
        change = max(float(np.linalg.norm(velocity - v)) for _, v in history)
        return change <= c.max_accel_mps2 * c.accel_span_s

    @hookimpl
    def traffic3d_detect_events(self, frame: FrameMeta, states: list[GroundState]) -> list[Event]:
        shapes = {}
        for s in states:
            if s.valid:
                shape = self._shape(s, frame.timestamp_s)
                if shape is not None:
                    shapes[s.track_id] = shape
        gone = [k for k, h in self.velocities.items() if frame.timestamp_s - h[-1][0] > self.config.horizon_s]
        if gone:
            for track_id in gone:
                del self.velocities[track_id]  # a track gone for a while, and its pairs with it
            alive = self.velocities.keys()
            self.first_gap = {k: g for k, g in self.first_gap.items() if k[0] in alive and k[1] in alive}
            self.pairs = {k: p for k, p in self.pairs.items() if k[0] in alive and k[1] in alive}
        ids = sorted(shapes)
        seen = set()
        events = []
        for i, a_id in enumerate(ids):
            for b_id in ids[i + 1 :]:
                (a, va), (b, vb) = shapes[a_id], shapes[b_id]
                direction = b.mean(0) - a.mean(0)
                gap = np.linalg.norm(direction)
                closing = (
                    float(-(vb - va) @ direction / gap) if gap > 1e-9 else float(np.linalg.norm(vb - va))
                )
                key = (a_id, b_id)
                if key not in self.first_gap:
                    # two tracks that overlap the first time they are seen together are one vehicle
                    # seen twice (a split or merged blob), not two vehicles that can collide
                    self.first_gap[key] = polygon_distance(a, b)
                if self.first_gap[key] <= self.config.contact_margin_m:
                    continue
                ttc = time_to_contact(a, va, b, vb, self.config)
                if (
                    ttc is None
                    or ttc > self.config.ttc_max_s
                    or (closing < self.config.min_closing_speed_mps and ttc > 0)
                ):
                    continue
                seen.add(key)
                pair = self.pairs.get(key) or self.pairs.setdefault(key, _Pair(frame.frame))
                pair.streak += 1
                pair.last_frame = frame.frame
                pair.ttc_s = min(pair.ttc_s, ttc)
                pair.closing_mps = max(pair.closing_mps, closing)
                if pair.streak >= self.config.confirm_frames and not pair.reported:
                    pair.reported = True
                    events.append(self._event(frame.frame, key, pair, ttc))
        for key in [k for k, p in self.pairs.items() if k not in seen and not p.reported]:
            del self.pairs[key]  # a warning that did not hold
        return events

    def _event(self, frame: int, key: tuple[int, int], pair: _Pair, ttc: float) -> Event:
        contact = frame + math.ceil(ttc * self.fps)
        score = max(0.0, min(1.0, 1.0 - ttc / self.config.horizon_s))
        return Event(
            frame=frame,
            event_type=COLLISION,
            start_frame=pair.first_frame,
            end_frame=contact,
            track_ids=list(key),
            score=score,
            attributes={"time_to_contact_s": ttc, "closing_speed_mps": pair.closing_mps},
        )

    @hookimpl
    def traffic3d_stream_end(self, last_frame):
        self.pairs = {}
        self.velocities = {}
        return []


traffic3d_plugin = CollisionEvents
