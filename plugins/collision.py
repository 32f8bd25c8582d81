"""`collision`: near misses warned before contact, and collisions decided on evidence of contact.

Two event types, each on its own evidence (DESIGN.md §3 for the paper's rule):

* `vehicle_near_miss`, a warning. Either the two footprints, each moved along its velocity at
  constant speed, come within `contact_margin_m` in under `ttc_max_s` (time to contact) while
  closing faster than `near_miss_closing_mps`, on `confirm_frames` frames running (a vehicle
  braking comfortably, up to `comfortable_braking_mps2`, is moved only as far as its braking
  stops it: at constant velocity every vehicle stopping at a queue's tail was a near miss, its
  time to contact with the one at rest ahead falling to 1.3 s; and two vehicles side by side,
  apart across their paths, are a conflict only if the drift of one toward the other is more
  than steering at `comfortable_steering_mps2` stops short of it: at constant velocity a lane
  change toward the centre line meets the oncoming traffic a lane beyond); or, for two
  paths crossing at `crossing_angle_min_deg` or more, crossing traffic that passes just behind,
  which no constant-velocity prediction sees: the second vehicle (unless its braking stops it
  first, at a stop line) is predicted to enter the
  area where the paths cross less than `gap_time_max_s` after the first clears it, within the
  horizon, on `confirm_frames` frames running (gap time, the post-encroachment time foreseen
  while both are still seen apart: on video the boxes of vehicles passing one behind the other
  merge as they pass); or one vehicle enters the road area the other left less than
  `pet_max_s` ago (post-encroachment time, measured; a track born on that road entered
  nothing: a blob split off the other, or a vehicle's new track at a crash; and the paths the
  two drove over that time must cross too, not only their velocities: in busy traffic a track
  handed from one vehicle to another points a checked velocity across a road it never
  drove, which raised one near miss a minute in the synthetic world's `traffic`). Neither gap
  time nor post-encroachment time is measured between a vehicle and the one seen following it
  in its lane within the last 4 s (`in_one_lane`): turning off ahead of it, the leader points
  its velocity across the follower's lane, which the follower will turn out of after it. 1.5 s is the
  threshold of serious conflicts in all three measures' literature (Hayward 1972; Allen et al.
  1978; FHWA's SSAM). Closing slower than 2.5 m/s (9 km/h) is below the speeds bumpers are
  built to take undamaged (4-8 km/h: ECE R42, 49 CFR 581) plus speed noise: a queue closing
  up, not a conflict. The closing speed is the relative velocity against the sides that meet
  (the contact's normal, where the prediction puts it): two cars in neighbouring lanes, one
  drawing level while its box drifts sideways, would meet side to side at the drift's speed.
* `vehicle_collision`, contact, then evidence of it. Contact is the current footprints (not
  predicted ones) within `contact_margin_m` plus twice their combined position uncertainty,
  both velocities measured and closing faster than `impact_closing_mps`; or, since boxes merge
  before footprints touch, a contact predicted within `merge_ttc_s` on a prediction that has
  held, followed by one track ending where the other goes on. The evidence, within
  `impulse_window_s`: both vehicles come to rest; or the velocity of either changes by more than
  `impulse_dv_mps` faster than tyres allow (`max_accel_mps2`, about 1 g: only an impact does
  that) and stays changed; or, when the boxes merged (whose velocity jumps as the box grows over
  both), the one that goes on has left its velocity before the contact by `impulse_dv_mps` for
  good. A change is measured only from a velocity that had held steady (a young track's is still
  converging). The event runs from the pair's first warning, or the prediction horizon before
  the contact, to the contact; it is reported when the evidence arrives, with that latency.

`rule: paper` keeps the paper's rule instead, which the paper evaluated: a predicted contact
within `ttc_max_s`, closing faster than `min_closing_speed_mps`, is a `vehicle_collision`.

Each vehicle of a frame is its shape (`core/kinematics/road_vehicles.py`): its footprint (a
vehicle at rest takes part with it), its velocity, and whether that velocity may be predicted
from. Left out of the frame: states faster than `max_speed_mps` and footprints no single road
vehicle has (`max_length_m`, `max_width_m`: merged blobs); left out of predictions, crossings
and contacts: velocities not measured yet, swinging further than tyres allow within
`accel_span_s` (a jumping box), or first measured less than `accel_span_s` ago (a far car's
new track converging from 60 m/s to 37 m/s on CDnet's highway: a near miss with nothing near).
Pairs are found with one vectorised distance test per frame; only pairs within reach of each
other are examined.
"""

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.actev.names import COLLISION, NEAR_MISS
from traffic3d.core.geometry.polygons import (
    contact_normal,
    polygon_distance,
    polygon_distances,
)
from traffic3d.core.hooks import hookimpl
from traffic3d.core.kinematics.conflicts import (
    crossing_angle_rad,
    gap_times,
    in_one_lane,
    post_encroachment_time,
    steered_clear,
    times_to_contact,
)
from traffic3d.core.kinematics.road_vehicles import RoadVehicles, Shape, VehicleLimits
from traffic3d.schemas import Event, FrameMeta, GroundState

REST, IMPULSE, MERGE = 1.0, 2.0, 3.0  # the evidence of contact, in the event's attributes
IMPULSE_FRAMES = 3  # frames a velocity change must hold to be an impulse
SETTLED_S = 0.5  # how long a velocity must have held to be the one a change is measured from
PATH_MIN_M = 1.0  # a vehicle that drove less over its kept footprints has no path to cross
BRAKING_SPAN_S = 0.5  # the span a vehicle's braking is measured over
PATH_SPEED_SPAN_S = 0.6  # the span a braking vehicle's speed now is read from its path over
BRAKING_MIN_MPS2 = 1.0  # braking measured below this is speed noise (0.3 m/s over 15 frames: 0.5 m/s^2)
FOLLOWING_S = 4.0  # a pair seen in one lane follows this long: a turn off the lane takes 2-3 s, the follower's headway more


class CollisionConfig(BaseModel):
    """The collision plugin's settings: the prediction, the conflict thresholds of a near miss, the evidence a
    collision needs, and the physical limits of a vehicle."""

    model_config = ConfigDict(extra="forbid")
    rule: Literal["contact", "paper"] = Field(
        "contact",
        description="contact: near misses and collisions apart; paper: a predicted contact is a collision",
    )
    horizon_s: float = Field(2.0, gt=0, le=30, description="how far ahead motion is predicted")
    step_s: float = Field(0.05, gt=0, description="time step of the prediction")
    ttc_max_s: float = Field(1.5, gt=0, description="a predicted contact sooner than this is a conflict")
    pet_max_s: float = Field(
        1.5, ge=0, description="entering where another vehicle was this recently is a conflict"
    )
    gap_time_max_s: float = Field(
        1.5, ge=0, description="crossing the other's path this soon after it is a conflict (0: off)"
    )
    crossing_angle_min_deg: float = Field(
        30.0, ge=0, le=90, description="paths crossing at less are following or passing"
    )
    contact_margin_m: float = Field(0.1, ge=0, description="footprints closer than this are in contact")
    confirm_frames: int = Field(3, ge=1, description="consecutive frames a predicted contact must hold")
    min_closing_speed_mps: float = Field(
        0.5, ge=0, description="rule paper: pairs closing slower are not warned"
    )
    near_miss_closing_mps: float = Field(
        2.5, ge=0, description="a conflict closing slower is not a near miss"
    )
    comfortable_braking_mps2: float = Field(
        3.4,
        ge=0,
        description="braking under way, up to this hard, that stops a vehicle short of a predicted conflict is "
        "ordinary driving (0: every vehicle predicted at constant velocity)",
    )
    comfortable_steering_mps2: float = Field(
        2.0,
        ge=0,
        description="a sideways drift that steering this hard stops short of a vehicle running beside is a "
        "lane change, not a conflict (0: drifts predicted at constant velocity)",
    )
    impact_closing_mps: float = Field(
        2.5, ge=0, description="a contact closing slower is a touch, not a collision"
    )
    merge_ttc_s: float = Field(
        0.5,
        ge=0,
        description="a contact predicted this soon, then one box swallowing the other, is a contact",
    )
    merge_wait_s: float = Field(
        0.5, ge=0, description="how long after the predicted contact the merge may come"
    )
    impulse_window_s: float = Field(3.0, gt=0, description="how long after contact its evidence may come")
    impulse_dv_mps: float = Field(2.0, gt=0, description="the least velocity change an impact gives")
    rest_speed_mps: float = Field(0.5, ge=0, description="slower than this is at rest")
    max_speed_mps: float = Field(
        60.0, gt=0, description="faster than 216 km/h is a tracking artefact, not a vehicle"
    )
    max_length_m: float = Field(
        25.0, gt=0, description="longer footprints are not one vehicle (road trains: 25.25 m)"
    )
    max_width_m: float = Field(
        3.0, gt=0, description="wider footprints are not one vehicle (legal width 2.55-2.6 m)"
    )
    max_accel_mps2: float = Field(
        9.81, gt=0, description="tyre friction (about 1 g) bounds a vehicle's acceleration"
    )
    accel_span_s: float = Field(
        0.25, gt=0, description="span the acceleration check compares velocities over"
    )
    heading_min_speed_mps: float = Field(1.0, ge=0, description="slower, the direction of motion is not kept")
    default_length_m: float = Field(4.5, gt=0, description="footprint length when none was fitted")
    default_width_m: float = Field(1.8, gt=0, description="footprint width when none was fitted")


class _Pair:
    __slots__ = (
        "closing_mps",
        "contact",
        "first_frame",
        "gap_streak",
        "imminent",
        "merged",
        "near_miss",
        "reported",
        "streak",
        "ttc_s",
    )

    def __init__(self, frame: int):
        self.first_frame = frame  # of the first warning
        self.streak = 0
        self.gap_streak = 0  # frames running with a gap time under gap_time_max_s
        self.ttc_s = math.inf
        self.closing_mps = 0.0
        self.near_miss = False  # a near miss reported
        self.reported = False  # a collision reported
        self.contact: tuple[int, float, float, np.ndarray | None, np.ndarray | None] | None = None
        # (frame, time, closing speed, velocity of each at contact)
        self.imminent: tuple[int, float, float, np.ndarray | None, np.ndarray | None] | None = None
        # the same, of a contact predicted within merge_ttc_s
        self.merged = False  # the contact is inferred from the boxes merging


class CollisionEvents:
    """Near misses and collisions between pairs of vehicles."""

    name = "collision"
    config_model = CollisionConfig

    def __init__(self, config: CollisionConfig):
        self.config = config
        self.fps = 30.0

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.fps = stream.fps
        self.road = RoadVehicles(_limits(self.config))
        self.pairs: dict[tuple[int, int], _Pair] = {}
        self.first_gap: dict[tuple[int, int], float] = {}
        self.born_in_wake: set[tuple[int, int]] = set()
        self.followed: dict[tuple[int, int], float] = {}  # when each pair was last seen in one lane

    @hookimpl
    def traffic3d_detect_events(self, frame: FrameMeta, states: list[GroundState]) -> list[Event]:
        now = frame.timestamp_s
        shapes = {
            s.track_id: shape for s in states if s.valid and (shape := self.road.shape(s, now)) is not None
        }
        events = []
        pairs = self._near_pairs(shapes, now)
        if pairs:
            gaps, ttcs, gap_s = self._measure(pairs, shapes, now)
            for (a_id, b_id), gap, ttc, gap_time in zip(
                pairs, gaps.tolist(), ttcs.tolist(), gap_s.tolist(), strict=True
            ):
                a, b = shapes[a_id], shapes[b_id]
                events += self._pair(frame, a_id, b_id, a, b, gap, _known(ttc), _known(gap_time))
        events += self._decide_contacts(frame, shapes)
        self._forget(now)
        return events

    # -- the vehicles of a frame ------------------------------------------------------------

    def _near_pairs(self, shapes: dict[int, Shape], now_s: float) -> list[tuple[int, int]]:
        """The pairs that could be in contact, or in conflict by time to contact or by
        post-encroachment time: one vectorised test over all pairs (two footprints a gap apart
        meet within the horizon only if their relative speed covers the gap; one enters where
        the other was within `pet_max_s` only if the other has moved that far since), so a busy
        junction costs Python only for the pairs close enough to matter."""
        ids = sorted(shapes)
        if len(ids) < 2:
            return []
        c = self.config
        footprints = np.array([shapes[i].footprint for i in ids])
        centres = footprints.mean(axis=1)
        radii = np.linalg.norm(footprints - centres[:, None], axis=2).max(axis=1)
        velocities = np.array([_velocity(shapes[i]) for i in ids])
        speeds = np.hypot(velocities[:, 0], velocities[:, 1])
        gaps = np.linalg.norm(centres[:, None] - centres[None], axis=2) - radii[:, None] - radii[None]
        relative = np.linalg.norm(velocities[:, None] - velocities[None], axis=2)
        reach = np.maximum(relative * c.horizon_s, np.maximum(speeds[:, None], speeds[None]) * c.pet_max_s)
        near = gaps <= reach + c.contact_margin_m + 2.0 * max(s.sigma_m for s in shapes.values()) + 0.5
        if c.rule == "contact":
            # a follower farther behind than it drives in FOLLOWING_S is no follower yet
            within = gaps <= np.maximum(speeds[:, None], speeds[None]) * FOLLOWING_S
            rows, cols = np.nonzero(np.triu(within, k=1))
            self._mark_following(ids, footprints, velocities, rows, cols, now_s)
        rows, cols = np.nonzero(np.triu(near, k=1))
        return [(ids[r], ids[k]) for r, k in zip(rows.tolist(), cols.tolist(), strict=True)]

    def _mark_following(
        self,
        ids: list[int],
        footprints: np.ndarray,
        velocities: np.ndarray,
        rows: np.ndarray,
        cols: np.ndarray,
        now_s: float,
    ) -> None:
        """Note which of the pairs (`rows`, `cols`: indices into `ids`) are in one lane, one
        behind the other (`in_one_lane`), near or not: a follower three seconds behind is out of
        reach until its leader turns."""
        if not len(rows):
            return
        lane = math.radians(self.config.crossing_angle_min_deg)
        found = in_one_lane(
            footprints[rows],
            velocities[rows],
            footprints[cols],
            velocities[cols],
            lane,
            self.config.heading_min_speed_mps,
        )
        for r, k in zip(rows[found].tolist(), cols[found].tolist(), strict=True):
            self.followed[(ids[r], ids[k])] = now_s

    # -- one pair ---------------------------------------------------------------------------

    def _measure(
        self, pairs: list[tuple[int, int]], shapes: dict[int, Shape], now_s: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For every pair at once: the gap between the footprints now, the time to contact and
        the gap time (NaN where there is none, or where a velocity cannot be predicted from);
        each vehicle braking comfortably is predicted to stop where its braking stops it."""
        c = self.config
        a = np.array([shapes[i].footprint for i, _ in pairs])
        b = np.array([shapes[j].footprint for _, j in pairs])
        gaps = polygon_distances(a, b)
        ttcs = np.full(len(pairs), np.nan)
        gap_s = np.full(len(pairs), np.nan)
        both = [k for k, (i, j) in enumerate(pairs) if shapes[i].predictable and shapes[j].predictable]
        if not both:
            return gaps, ttcs, gap_s
        va = np.array([shapes[pairs[k][0]].velocity for k in both])
        vb = np.array([shapes[pairs[k][1]].velocity for k in both])
        stopping = {i: self._stopping_m(i, shapes, now_s) for k in both for i in pairs[k]}  # once a vehicle
        stop_a = np.array([stopping[pairs[k][0]] for k in both])
        stop_b = np.array([stopping[pairs[k][1]] for k in both])
        ttcs[both] = times_to_contact(
            a[both], va, b[both], vb, c.horizon_s, c.step_s, c.contact_margin_m, stop_a, stop_b
        )
        if c.rule == "contact" and c.comfortable_steering_mps2 > 0:
            self._steer_clear(ttcs, np.asarray(both), pairs, a, va, b, vb)
        if c.rule == "contact" and c.gap_time_max_s > 0:
            # crossing paths: both moving, at crossing_angle_min_deg or more to each other
            speed_a, speed_b = np.linalg.norm(va, axis=1), np.linalg.norm(vb, axis=1)
            moving = np.minimum(speed_a, speed_b) >= max(c.heading_min_speed_mps, 1e-6)
            cosine = np.abs(np.einsum("pd,pd->p", va, vb)) / np.where(moving, speed_a * speed_b, 1.0)
            crossing = moving & (cosine <= math.cos(math.radians(c.crossing_angle_min_deg)))
            # but not a vehicle and the one following it in its lane: the first, turning off,
            # points its velocity across the lane the follower will turn out of after it
            for n in np.flatnonzero(crossing):
                crossing[n] = not self._following(pairs[both[n]], now_s)
            k = np.asarray(both)[crossing]
            if len(k):
                gap_s[k] = gap_times(
                    a[k], va[crossing], b[k], vb[crossing], c.horizon_s, stop_a[crossing], stop_b[crossing]
                )[0]
        return gaps, ttcs, gap_s

    def _steer_clear(
        self,
        ttcs: np.ndarray,
        both: np.ndarray,
        pairs: list[tuple[int, int]],
        a: np.ndarray,
        va: np.ndarray,
        b: np.ndarray,
        vb: np.ndarray,
    ) -> None:
        """Drop the predicted contacts of pairs side by side that an ordinary steer keeps apart
        (`steered_clear`): a vehicle changing lanes toward the centre line drifts, at constant
        velocity, into the oncoming traffic a lane beyond; 3.5 m sideways in 3 s along a sine
        peaks at 2.4 m/s^2, in 4 s at 1.4, and road design lets drivers hold 0.14-0.17 g of
        side friction on curves at 50-80 km/h (AASHTO): `comfortable_steering_mps2`, 2 m/s^2 by
        default. The lane is the direction of whichever of the two holds its course (its
        velocity closest to the path it drove over the last `pet_max_s`): across the drifting
        one's direction an oncoming pair's closing speed along the road would count as drift.
        A drift steering that hard cannot stop short of the other (a swerve, a side swipe) is
        still warned of; pairs already in one lane are predicted as before, and so are pairs
        neither of which has driven a path yet."""
        c = self.config
        k = np.flatnonzero(np.isfinite(ttcs[both]))
        lanes = [self._held_lane(pairs[both[n]], va[n], vb[n]) for n in k]
        known = [n for n, lane in enumerate(lanes) if lane is not None]
        if not known:
            return
        k = k[known]
        rows = both[k]
        clear = steered_clear(
            a[rows],
            va[k],
            b[rows],
            vb[k],
            np.array([lanes[n] for n in known]),
            c.comfortable_steering_mps2,
            math.radians(c.crossing_angle_min_deg),
            c.heading_min_speed_mps,
        )
        ttcs[rows[clear]] = np.nan

    def _held_lane(self, key: tuple[int, int], va: np.ndarray, vb: np.ndarray) -> np.ndarray | None:
        """The unit direction of the one of the pair whose velocity runs closest to the path
        it drove (the one holding its course); None where neither has a path and a speed."""
        best, lane = math.inf, None
        for track_id, v in zip(key, (va, vb), strict=True):
            speed = float(np.hypot(*v))
            path = self.road.vehicles[track_id].travel_heading(PATH_MIN_M)
            if path is None or speed < self.config.heading_min_speed_mps:
                continue
            off = abs(math.remainder(math.atan2(v[1], v[0]) - path, math.tau))
            if off < best:
                best, lane = off, v / speed
        return lane

    def _stopping_m(self, track_id: int, shapes: dict[int, Shape], now_s: float) -> float:
        """How far a vehicle braking comfortably goes before it stops: its speed squared over
        twice its braking, counted at no more than `comfortable_braking_mps2` (inf where it is
        not braking, or where that is 0). A vehicle stopping at a queue's tail, or at a stop
        line with crossing traffic beyond it, is then no conflict; one braking harder to avoid
        a contact is still warned of, as braking beyond comfort is the evasive action a conflict
        is (Archer 2005: 3.35 m/s^2 of deceleration to avoid a crash marks a conflict)."""
        comfort = self.config.comfortable_braking_mps2
        if comfort <= 0 or self.config.rule == "paper":
            return math.inf
        braking = self.road.vehicles[track_id].braking_mps2(now_s, BRAKING_SPAN_S)
        if braking < BRAKING_MIN_MPS2:
            return math.inf
        # the measured velocity is a window's, a braking car's slower by now: the path's own
        # speed at its newest footprint, where it has one, if that is the slower
        speed = float(np.hypot(*shapes[track_id].velocity))
        path_speed = self.road.vehicles[track_id].path_speed_mps(now_s, PATH_SPEED_SPAN_S)
        if path_speed is not None:
            speed = min(speed, path_speed)
        return speed * speed / (2.0 * min(braking, comfort))

    def _pair(
        self,
        frame: FrameMeta,
        a_id: int,
        b_id: int,
        a: Shape,
        b: Shape,
        gap: float,
        ttc: float | None,
        gap_time: float | None,
    ) -> list[Event]:
        """One near pair's frame: its predicted contact (warned once it holds), the conflicts of
        crossing paths, and the watch for its contact."""
        key = (a_id, b_id)
        if self._one_vehicle(key, gap):
            return []
        c = self.config
        # the closing speed matters only to a predicted contact or a contact now (`_predicted`,
        # `_watch_contact`): most near pairs of a busy junction have neither
        closing = 0.0
        if ttc is not None or gap <= self._contact_tolerance_m(a, b):
            closing = _closing_speed(a, b) if c.rule == "paper" else _closing_at_contact(a, b, ttc or 0.0)
        events = self._predicted(frame, key, ttc, closing)
        if c.rule == "paper":
            return events
        events += self._crossing(frame, key, a, b, gap_time)
        self._watch_contact(frame, key, a, b, gap, ttc, closing)
        return events

    def _one_vehicle(self, key: tuple[int, int], gap: float) -> bool:
        """Whether the pair's tracks overlapped the first time they were seen together: one
        vehicle seen twice (a split or merged blob), not two vehicles that can collide."""
        if key not in self.first_gap:
            self.first_gap[key] = gap
            a_id, b_id = key
            if self._born_in_wake(a_id, b_id) or self._born_in_wake(b_id, a_id):
                self.born_in_wake.add(key)
        return self.first_gap[key] <= self.config.contact_margin_m

    def _predicted(
        self, frame: FrameMeta, key: tuple[int, int], ttc: float | None, closing: float
    ) -> list[Event]:
        """The predicted contact: counted while it holds, and warned (by the paper's rule,
        reported as a collision) once it has held `confirm_frames` frames."""
        c = self.config
        pair = self.pairs.get(key)
        least_closing = c.min_closing_speed_mps if c.rule == "paper" else c.near_miss_closing_mps
        if ttc is not None and ttc <= c.ttc_max_s and (closing >= least_closing or ttc == 0):
            pair = pair or self.pairs.setdefault(key, _Pair(frame.frame))
            pair.streak += 1
            pair.ttc_s = min(pair.ttc_s, ttc)
            pair.closing_mps = max(pair.closing_mps, closing)
            if pair.streak >= c.confirm_frames:
                return self._warned(frame, key, pair, ttc, closing)
        elif pair is not None:
            pair.streak = 0
        return []

    def _crossing(
        self, frame: FrameMeta, key: tuple[int, int], a: Shape, b: Shape, gap_time: float | None
    ) -> list[Event]:
        """The conflicts of crossing paths, a near miss once a pair: a gap time under
        `gap_time_max_s` held `confirm_frames` frames, or a post-encroachment time under
        `pet_max_s`."""
        c = self.config
        events = []
        pair = self.pairs.get(key)
        if gap_time is not None and gap_time <= c.gap_time_max_s:
            pair = pair or self.pairs.setdefault(key, _Pair(frame.frame))
            pair.gap_streak += 1
            if pair.gap_streak >= c.confirm_frames and not pair.near_miss:
                pair.near_miss = True
                events.append(self._near_miss(frame, key, pair, "gap_time_s", gap_time))
        elif pair is not None:
            pair.gap_streak = 0
        measured_pet = not (pair is not None and pair.near_miss) and key not in self.born_in_wake
        pet = self._post_encroachment(*key, a, b, frame.timestamp_s) if measured_pet else None
        if pet is not None:
            pair = pair or self.pairs.setdefault(key, _Pair(frame.frame))
            if not pair.near_miss:
                pair.near_miss = True
                events.append(self._near_miss(frame, key, pair, "post_encroachment_s", pet))
        return events

    def _watch_contact(
        self,
        frame: FrameMeta,
        key: tuple[int, int],
        a: Shape,
        b: Shape,
        gap: float,
        ttc: float | None,
        closing: float,
    ) -> None:
        """Mark the pair's contact for the evidence that follows to decide (`_decide_contacts`):
        one to come (`imminent`: a held prediction of contact within `merge_ttc_s`, for boxes
        that merge before their footprints meet), or one now (footprints within the tolerance,
        closing at impact speed, both velocities measured)."""
        c = self.config
        pair = self.pairs.get(key)
        if (
            pair is not None
            and pair.streak >= c.confirm_frames  # a prediction that has held
            and ttc is not None
            and ttc <= c.merge_ttc_s  # of contact soon
            and closing >= c.impact_closing_mps
            and pair.contact is None
            and not pair.reported
        ):
            when = (frame.frame + round(ttc * self.fps), frame.timestamp_s + ttc)
            pair.imminent = (*when, closing, *self._settled_velocities(key, frame.timestamp_s))
        measured = a.predictable and b.predictable  # both velocities known, neither a jumping box
        if gap <= self._contact_tolerance_m(a, b) and closing >= c.impact_closing_mps and measured:
            pair = pair or self.pairs.setdefault(key, _Pair(frame.frame))
            if pair.contact is None and not pair.reported:
                pair.contact = (
                    frame.frame,
                    frame.timestamp_s,
                    closing,
                    *self._settled_velocities(key, frame.timestamp_s),
                )

    def _contact_tolerance_m(self, a: Shape, b: Shape) -> float:
        """How close two footprints count as touching: the contact margin plus twice their
        combined position uncertainty."""
        return self.config.contact_margin_m + 2.0 * math.hypot(a.sigma_m, b.sigma_m)

    def _warned(self, frame: FrameMeta, key, pair: _Pair, ttc: float, closing: float) -> list[Event]:
        """A predicted contact that has held: the paper's collision, or our near miss."""
        if self.config.rule == "paper":
            if pair.reported:
                return []
            pair.reported = True
            contact = frame.frame + math.ceil(ttc * self.fps)
            score = max(0.0, min(1.0, 1.0 - ttc / self.config.horizon_s))
            attributes = {"time_to_contact_s": ttc, "closing_speed_mps": pair.closing_mps}
            return [
                Event(
                    frame=frame.frame,
                    event_type=COLLISION,
                    start_frame=pair.first_frame,
                    end_frame=contact,
                    track_ids=list(key),
                    score=score,
                    attributes=attributes,
                )
            ]
        if pair.near_miss:
            return []
        pair.near_miss = True
        return [self._near_miss(frame, key, pair, "time_to_contact_s", ttc, closing_speed_mps=closing)]

    def _near_miss(
        self, frame: FrameMeta, key, pair: _Pair, measure: str, time_s: float, **more: float
    ) -> Event:
        """A near miss on the time measure `measure` (its attribute name), scored by how far
        under its threshold it is."""
        c = self.config
        limit = {"time_to_contact_s": c.ttc_max_s, "gap_time_s": c.gap_time_max_s}.get(measure, c.pet_max_s)
        return Event(
            frame=frame.frame,
            event_type=NEAR_MISS,
            start_frame=min(pair.first_frame, frame.frame),
            end_frame=frame.frame,
            track_ids=list(key),
            score=max(0.0, min(1.0, 1.0 - time_s / max(limit, 1e-9))),
            attributes={measure: time_s, **more},
        )

    def _post_encroachment(self, a_id: int, b_id: int, a: Shape, b: Shape, now_s: float) -> float | None:
        """The post-encroachment time of a crossing pair under `pet_max_s`, else None."""
        c = self.config
        if c.pet_max_s == 0 or a.heading_rad is None or b.heading_rad is None:
            return None
        if not (a.predictable and b.predictable):
            return None  # a crossing angle from a velocity not yet checked is no crossing
        least = math.radians(c.crossing_angle_min_deg)
        if crossing_angle_rad(a.heading_rad, b.heading_rad) < least:
            return None
        # and the paths they drove cross too: a track handed from one vehicle to another (boxes
        # merging in busy traffic) points its checked velocity across a road it never drove
        if not self._paths_cross(a_id, b_id) or self._following((a_id, b_id), now_s):
            return None
        times = []
        for now, other_id in ((a, b_id), (b, a_id)):
            past = self.road.vehicles[other_id].past()
            if past is None:
                continue
            # only the past footprints whose circles reach this one's can touch it
            reach = (
                np.linalg.norm(past.centres - now.footprint.mean(0), axis=1)
                <= past.radius_m + _radius(now.footprint) + c.contact_margin_m
            )
            if not reach.any():
                continue
            footprints, ages = past.footprints[reach], past.ages_s[reach]
            pet = post_encroachment_time(now.footprint, footprints, ages, c.contact_margin_m)
            if pet is not None:
                times.append(pet)
        return min(times) if times else None

    def _following(self, key: tuple[int, int], now_s: float) -> bool:
        """Whether one of the pair was seen behind the other in its lane (`in_one_lane`) within
        FOLLOWING_S: a vehicle turning off ahead of the one following it through a junction
        crosses no path of the follower's, which turns after it (in the synthetic world's
        turning_traffic, each right turn's follower was a gap-time near miss of it)."""
        return now_s - self.followed.get(key, -math.inf) <= FOLLOWING_S

    def _paths_cross(self, a_id: int, b_id: int) -> bool:
        """Whether the paths the two vehicles drove over their kept footprints (the last
        `pet_max_s`) cross at `crossing_angle_min_deg` or more, not only their velocities now."""
        path_a, path_b = (self.road.vehicles[k].travel_heading(PATH_MIN_M) for k in (a_id, b_id))
        if path_a is None or path_b is None:
            return False
        return crossing_angle_rad(path_a, path_b) >= math.radians(self.config.crossing_angle_min_deg)

    def _born_in_wake(self, new_id: int, other_id: int) -> bool:
        """Whether track `new_id` was born this frame on road the other has just left: a
        fragment of the other's blob, or its own new track, which appeared there and entered
        nothing (after a collision, the blobs at the scene split and merge)."""
        history = self.road.vehicles[new_id].history
        if len(history) != 1 or (past := self.road.vehicles[other_id].past()) is None:
            return False
        margin = self.config.contact_margin_m
        return post_encroachment_time(history[0][1], past.footprints, past.ages_s, margin) is not None

    # -- contact and its evidence -------------------------------------------------------------

    def _decide_contacts(self, frame: FrameMeta, shapes: dict[int, Shape]) -> list[Event]:
        c = self.config
        now = frame.timestamp_s
        events = []
        for key, pair in self.pairs.items():
            if pair.contact is None and pair.imminent is not None and not pair.reported:
                if self._merged(key, now, pair.imminent[1]):
                    # the boxes merged as the contact came: a contact, if what follows says so
                    pair.contact, pair.imminent, pair.merged = pair.imminent, None, True
                elif now > pair.imminent[1] + c.merge_wait_s:
                    pair.imminent = None
            if pair.contact is None:
                continue
            contact_frame, contact_s, closing, va, vb = pair.contact
            if not pair.merged and self._merged(key, now, contact_s):
                pair.merged = True
            evidence = None
            if all(self._at_rest(i, shapes) for i in key) and now > contact_s:
                evidence = REST
            elif pair.merged:
                # a merged box's velocity jumps as it grows over both, so no impulse rate can be
                # read from it; and boxes merge whenever vehicles pass close in the image: the
                # one that goes on must have changed its velocity for good
                evidence = MERGE if self._changed(key, contact_s, (va, vb)) else None
            elif any(self._impulse(i, shapes, contact_s, v) for i, v in zip(key, (va, vb), strict=True)):
                evidence = IMPULSE
            if evidence is not None:
                pair.reported = True
                pair.contact = None
                events.append(self._collision(frame, key, pair, contact_frame, contact_s, closing, evidence))
            elif now - contact_s > c.impulse_window_s:
                pair.contact = None  # a touch with nothing after it: no collision
        return events

    def _collision(
        self, frame, key, pair: _Pair, contact_frame: int, contact_s: float, closing: float, evidence: float
    ) -> Event:
        return Event(
            frame=frame.frame,
            event_type=COLLISION,
            # from the first warning, or the prediction horizon before the contact: the span
            # over which the conflict could be seen coming
            start_frame=max(
                0, min(pair.first_frame, contact_frame - round(self.config.horizon_s * self.fps))
            ),
            end_frame=max(contact_frame, 0),
            track_ids=list(key),
            score=max(0.0, min(1.0, closing / (2 * self.config.impact_closing_mps))),
            attributes={
                "closing_speed_mps": closing,
                "evidence": evidence,
                "decision_latency_s": round(frame.timestamp_s - contact_s, 3),
            },
        )

    def _at_rest(self, track_id: int, shapes: dict[int, Shape]) -> bool:
        shape = shapes.get(track_id)
        return (
            shape is not None
            and shape.velocity is not None
            and float(np.hypot(*shape.velocity)) <= self.config.rest_speed_mps
        )

    def _impulse(self, track_id: int, shapes: dict[int, Shape], contact_s: float, before) -> bool:
        """Whether the vehicle's velocity changed since the contact by more than `impulse_dv_mps`,
        faster than tyres allow, and stayed changed for `IMPULSE_FRAMES` frames (a box that
        jumps for a frame changes nothing)."""
        shape = shapes.get(track_id)
        if shape is None or shape.velocity is None or before is None:
            return False
        after = self.road.vehicles[track_id].velocities_after(contact_s, IMPULSE_FRAMES)
        if len(after) < IMPULSE_FRAMES:
            return False
        c = self.config
        changes = [float(np.linalg.norm(v - before)) for _, v in after]
        elapsed = after[0][0] - contact_s
        return min(changes) >= c.impulse_dv_mps and changes[0] / max(elapsed, 1e-9) > c.max_accel_mps2

    def _settled_velocities(
        self, key: tuple[int, int], now_s: float
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Each vehicle's velocity if it has held steady for `SETTLED_S` (within half of
        `impulse_dv_mps`), else None."""
        a, b = (
            self.road.vehicles[i].settled_velocity(now_s, SETTLED_S, self.config.impulse_dv_mps / 2)
            for i in key
        )
        return a, b

    def _changed(self, key: tuple[int, int], contact_s: float, before) -> bool:
        """Whether a vehicle of the pair still seen has moved off its velocity before the contact
        by `impulse_dv_mps` or more, and stayed off it `IMPULSE_FRAMES` frames (a merged box
        that drives on at its speed was two vehicles passing close)."""
        for track_id, velocity in zip(key, before, strict=True):
            vehicle = self.road.vehicles.get(track_id)
            if vehicle is None or velocity is None:
                continue
            after = vehicle.velocities_after(contact_s, IMPULSE_FRAMES)
            changes = [float(np.linalg.norm(v - velocity)) for _, v in after]
            if len(changes) == IMPULSE_FRAMES and min(changes) >= self.config.impulse_dv_mps:
                return True
        return False

    def _merged(self, key: tuple[int, int], now_s: float, contact_s: float) -> bool:
        """One of the pair unseen for a few frames while the other goes on over the place the
        lost one had reached by the contact: their boxes merged into one."""
        gone = [now_s - self.road.vehicles[i].last_s > 3.0 / self.fps for i in key]
        if gone[0] == gone[1]:
            return False
        lost, kept = (self.road.vehicles[i] for i in (key if gone[0] else key[::-1]))
        if not lost.history or not kept.history or kept.last_s < now_s:
            return False
        footprint = lost.history[-1][1]
        if lost.velocities:
            footprint = footprint + lost.velocities[-1][1] * max(0.0, min(now_s, contact_s) - lost.last_s)
        return polygon_distance(footprint, kept.history[-1][1]) <= self.config.contact_margin_m + 1.0

    def _forget(self, now_s: float) -> None:
        keep_s = max(self.config.horizon_s, self.config.pet_max_s, self.config.impulse_window_s) + 1.0
        if not self.road.forget(now_s, keep_s):
            return
        alive = self.road.vehicles.keys()
        self.first_gap = {k: g for k, g in self.first_gap.items() if k[0] in alive and k[1] in alive}
        self.born_in_wake = {k for k in self.born_in_wake if k[0] in alive and k[1] in alive}
        self.pairs = {k: p for k, p in self.pairs.items() if k[0] in alive and k[1] in alive}
        self.followed = {k: t for k, t in self.followed.items() if now_s - t <= FOLLOWING_S}

    @hookimpl
    def traffic3d_stream_end(self, last_frame):
        self.road.vehicles, self.pairs, self.first_gap, self.born_in_wake = {}, {}, {}, set()
        self.followed = {}
        return []


def _known(value: float) -> float | None:
    """None for NaN, the measures' mark of no value."""
    return None if math.isnan(value) else value


def _velocity(shape: Shape) -> np.ndarray:
    """A shape's velocity; an unmeasured one counts as none."""
    return shape.velocity if shape.velocity is not None else np.zeros(2)


def _closing_speed(a: Shape, b: Shape) -> float:
    """How fast the two close in along the line between their centres, the paper's falling
    distance (an unmeasured velocity counts as none)."""
    va, vb = _velocity(a), _velocity(b)
    direction = b.footprint.mean(0) - a.footprint.mean(0)
    gap = float(np.linalg.norm(direction))
    return float(-(vb - va) @ direction / gap) if gap > 1e-9 else float(np.linalg.norm(vb - va))


def _closing_at_contact(a: Shape, b: Shape, after_s: float) -> float:
    """How fast the two close in against the sides where they meet, once each has moved on for
    `after_s` at constant velocity: the relative velocity along that contact's normal (an
    unmeasured velocity counts as none). Cars side by side in neighbouring lanes, one drawing
    level with the other while its box drifts sideways, meet side to side at the drift's speed,
    not at the speed it draws level at."""
    va, vb = _velocity(a), _velocity(b)
    normal = contact_normal(a.footprint + va * after_s, b.footprint + vb * after_s)
    return float(-(vb - va) @ normal)


def _radius(footprint: np.ndarray) -> float:
    return float(np.linalg.norm(footprint - footprint.mean(0), axis=1).max())


def _limits(c: CollisionConfig) -> VehicleLimits:
    """What the settings say a road vehicle can be and do, and how long its past is kept (as
    long as a post-encroachment time and an impact's evidence look back)."""
    return VehicleLimits(
        max_speed_mps=c.max_speed_mps,
        max_length_m=c.max_length_m,
        max_width_m=c.max_width_m,
        max_accel_mps2=c.max_accel_mps2,
        accel_span_s=c.accel_span_s,
        heading_min_speed_mps=c.heading_min_speed_mps,
        default_length_m=c.default_length_m,
        default_width_m=c.default_width_m,
        footprints_s=c.pet_max_s,
        velocities_s=c.impulse_window_s,
    )


traffic3d_plugin = CollisionEvents
