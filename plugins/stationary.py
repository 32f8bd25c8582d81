"""`stationary`: vehicles at rest on the carriageway (a breakdown, a crash, a stopped queue head),
reported as soon as the rest is known and followed frame by frame while it lasts.

Per track, the road positions of the last `window_max_s` are kept. At each frame the speed is
the least-squares slope of the positions over the last `min_duration_s`; its standard error is
the larger of what the projector's `position_sigma_m` (its mean over the window) gives and what
the scatter of the positions about the fitted line gives (the measured jitter of this track's
boxes). The vehicle is judged only when the speed is known well enough to decide:
* at rest when the speed is below `speed_max_mps` by `confidence_sigmas` standard errors;
* under way when it is above `speed_move_mps` by as many (the gap between the two thresholds
  keeps noise from toggling the state).
When neither holds (a far vehicle, a few pixels tall, whose position jitters by metres), the
window doubles, up to `window_max_s`, until one does; a track that stays undecided keeps its
state. Reports are therefore as early as the camera's precision at that place allows: near
vehicles within `min_duration_s`, far ones later. A window is fitted only if the track was
detected in at least `window_coverage_min` of its frames (half, by default; a detector misses a
vehicle at rest in about 4 % of frames): a window holding a few samples at each end is a speed
from two positions, which a track that coasted unseen across a gap and then took another box
passes as a rest.

With `require_motion_before` (the default), only a vehicle seen to move can come to rest: a box
that never moved is as likely a sign, a signal head or a shadow detected as a vehicle as a
parked one. A track has moved once it is under way (as above) or once its mean position over
the last second is farther from its mean over its first second than `handover_m` or three
position errors (a vehicle first seen already slowing down; means, because a single box's
jitter, tested at every frame, would in time pass any threshold). A track born within
`min_duration_s` (at least a second) of the stream's start is exempt: no rest that began so
early could have been seen coming (a tracker confirms a box a few frames after the video starts,
and the video's start is not the vehicle's).

A vehicle keeps what was seen of it across its tracks. A new track born within `handover_m` (or
three position errors, plus what the vehicle can have covered since at its last cruising speed)
of where an earlier track was last seen, within `handover_s`, continues it, whether that track
has ended or the tracker still keeps it unseen:
* motion: a vehicle the tracker lost while it braked has moved;
* rest: a new track born where a track at rest was last seen is that stopped vehicle (lost for a
  few frames without its detection). Every record of its stops carries the attribute
  `vehicle_track_id`, the track under which it was first seen at rest (one alert per stopped
  vehicle, not one per track the tracker broke it into), and it may be at rest again without
  being seen to move (it was accepted at rest once);
* exemption: a track born where an exempt track was last seen is exempt too (the same vehicle,
  found again), though an exempt track passes no motion on.

A box that jumps from a moving vehicle onto something at rest (an occluder, a sign, another
vehicle) seems to stop faster than tyres allow. So a rest is confirmed only once its first frame
is at least `v / max_decel_mps2` after the middle of the last window in which the track was
under way at speed v: a box that halts too abruptly is reported only if the halt outlasts that
(a vehicle stopped by a crash stays, and is reported a little later). A track that continues a
vehicle that was under way (by the hand-over rule above) inherits that vehicle's last window
under way, so the bound holds across the break too: a box that a braking vehicle's lost track
seems to become must outlast the braking it skipped. Where several vehicles could have become
the track, the strictest of their bounds holds (any of them may be it).

With `robust_rest` (the default), a rest is confirmed only if the window's median slope says so
too: the speed from the medians of the slopes between every pair of its samples (Theil and Sen's
estimator, one per road axis), judged with the same standard error. A box that jumps back from
one vehicle of a column to the next (a far pair the tracker swaps) draws a sawtooth whose
least-squares slope can be near zero; the pairs across the jump pull the median far less (on
RoadTrack's K221, a far car swapped for the one 17 m behind it: 2.4 m/s against 0.4 m/s, which
with its standard error is no rest). On a vehicle at rest the two agree. The check runs only
when the least squares call a new rest, so it costs nothing while a track drives.

While the camera has left the view it was calibrated in (the source's view guard: a PTZ camera
zoomed onto the incident, say), the projector withholds every road position; a track the tracker
still follows then keeps its state, at rest or under way, and is not ended by `track_gap_s`: the
vehicle is in the image, only its place on the road is unknown. Its positions resume, in the
same calibration, when the view is back.

Two records per stop, both `vehicle_stationary` naming the track:
* when the rest is confirmed, the early report, with the `ongoing` attribute 1, from the
  first frame of the window that showed it (`start_frame`) to this frame; its latency
  (`latency_s`) is the time from that first frame to the report;
* when the vehicle moves again, its track is unseen for `track_gap_s`, or the stream ends, the
  complete record: `start_frame` as above, `end_frame` the last frame seen at rest, and
  `confirmed_frame` the frame of the early report (the frames from it to `end_frame` are the
  ones at which the vehicle was being reported as stopped).
Both carry `vehicle_track_id` (above).
The score rises with the time at rest: 0.5 when the rest has lasted `min_duration_s`.
"""

import math
from collections import deque
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from traffic3d.core.actev.names import STATIONARY, STATIONARY_VEHICLE
from traffic3d.core.hooks import hookimpl
from traffic3d.core.kinematics.sample_buffer import SampleBuffer
from traffic3d.core.sources.view_guard import VIEW_MOVED
from traffic3d.schemas import Event, FrameMeta, GroundState
from traffic3d.schemas.event import ONGOING


class StationaryConfig(BaseModel):
    """The stopped-vehicle plugin's settings: how long a rest must last, how its speed is measured, and when a
    track's rest is believed."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    min_duration_s: float = Field(
        1.5, gt=0, le=3600, description="shortest rest that is reported (and the speed's window)"
    )
    window_max_s: float = Field(
        6.0, gt=0, le=3600, description="longest window the speed of an uncertain track is fitted over"
    )
    speed_max_mps: float = Field(
        1.0, gt=0, description="at or below this a vehicle is at rest (walking pace)"
    )
    speed_move_mps: float = Field(
        2.0, gt=0, description="at or above this a vehicle at rest is under way again"
    )
    confidence_sigmas: float = Field(
        2.0, gt=0, le=10, description="standard errors by which a speed must clear a threshold to decide"
    )
    require_motion_before: bool = Field(
        True, description="only a vehicle seen under way (or there from the stream's start) can come to rest"
    )
    handover_m: float = Field(
        3.0, gt=0, description="a new track born this close to where a moving track ended continues it"
    )
    handover_s: float = Field(30.0, gt=0, le=3600, description="how long a place remembers that track")
    robust_rest: bool = Field(
        True, description="confirm a rest only if the median of the window's pairwise slopes agrees"
    )
    max_decel_mps2: float = Field(
        9.81, gt=0, description="tyre friction (about 1 g) bounds how fast a vehicle can come to rest"
    )
    track_gap_s: float = Field(2.0, gt=0, le=3600, description="a track unseen this long has ended")
    window_coverage_min: float = Field(
        0.5,
        ge=0,
        le=1,
        description="a speed is fitted only to a window with samples in this share of its frames",
    )
    default_position_sigma_m: float = Field(
        0.1, gt=0, description="position error when the projector gives none"
    )

    @model_validator(mode="after")
    def _ordered(self):
        if self.speed_move_mps <= self.speed_max_mps:
            raise ValueError("speed_move_mps must be above speed_max_mps")
        if self.window_max_s < self.min_duration_s:
            raise ValueError("window_max_s must be at least min_duration_s")
        return self


def window_speed(
    samples: np.ndarray, span_s: float, window_max_s: float, decided, coverage_min: float = 0.0
) -> tuple[float, float, int] | None:
    """(speed, its standard error, index of the window's first sample) of the shortest window
    from `span_s` up to `window_max_s` (doubling) for which `decided(speed, error)` holds, or
    None if there is none. A window is fitted only if it holds a sample in at least
    `coverage_min` of the frames it spans.

    `samples` rows are (frame, t, x, y, sigma), oldest first, the newest the current frame.
    """
    now = samples[-1, 1]
    span = span_s
    while True:
        first = int(np.searchsorted(samples[:, 1], now - span - 1e-9))
        window = samples[first:]
        frames = window[-1, 0] - window[0, 0] + 1 if len(window) else 0
        if len(window) >= max(3, coverage_min * frames) and now - window[0, 1] >= 0.95 * span:
            n = len(window)
            centre = window.sum(axis=0) / n  # frame, t, x, y, sigma
            d = window[:, 1:4] - centre[1:4]
            g = d.T @ d  # the sums of products of (t, x, y) about their means, in one product
            spread = float(g[0, 0])
            vx, vy = float(g[0, 1]) / spread, float(g[0, 2]) / spread
            # the residuals' sum of squares about the fitted lines, from the same sums
            residual = max(float(g[1, 1] + g[2, 2]) - (vx * float(g[0, 1]) + vy * float(g[0, 2])), 0.0)
            scatter = math.sqrt(residual / max(n - 2, 1) / 2)
            sigma = max(float(centre[4]), scatter) / math.sqrt(spread)
            speed = math.hypot(vx, vy)
            if decided(speed, sigma):
                return speed, sigma, first
        if span >= window_max_s or now - samples[0, 1] < span:
            return None
        span = min(2 * span, window_max_s)


def median_slope_speed(window: np.ndarray) -> float:
    """The speed from the median slopes (Theil-Sen) of x and y against t over every pair of the
    window's samples, rows (frame, t, x, y, sigma); pairs at the same time are left out."""
    t, x, y = window[:, 1], window[:, 2], window[:, 3]
    i, j = np.triu_indices(len(t), 1)
    dt = t[j] - t[i]
    apart = dt > 0
    if not apart.any():
        return 0.0
    dt = dt[apart]
    vx = float(np.median((x[j] - x[i])[apart] / dt))
    vy = float(np.median((y[j] - y[i])[apart] / dt))
    return math.hypot(vx, vy)


class _Track:
    __slots__ = (
        "born",
        "confirmed_frame",
        "cruise",
        "exempt",
        "last_frame",
        "last_rest_frame",
        "moved",
        "onset_frame",
        "samples",
        "vehicle",
    )

    def __init__(self, moved: bool, exempt: bool, vehicle: int) -> None:
        self.vehicle = vehicle  # the track under which the vehicle was first seen at rest
        self.samples = SampleBuffer(5, time_column=1)  # rows (frame, t, x, y, sigma)
        self.moved = moved  # seen to move (or continuing a track that was)
        self.born: tuple[float, float, float, int] | None = None  # t, sums of x and y, count
        self.cruise: tuple[float, float] | None = None  # (t, speed) of the last window under way
        self.exempt = exempt  # there from the stream's start, or a vehicle seen at rest before
        self.onset_frame: int | None = None  # set while at rest
        self.confirmed_frame = 0
        self.last_rest_frame = 0
        self.last_frame = 0

    @property
    def xy(self) -> tuple[float, float]:
        last = self.samples.last
        return float(last[2]), float(last[3])


class _Place(NamedTuple):
    """Where and when a track was last seen, and what it passes on to a track born there."""

    t: float
    x: float
    y: float
    sigma: float
    cruise: tuple[float, float] | None  # (t, speed) of its last window under way
    moved: bool
    vehicle: int | None  # the vehicle's identity, if it was at rest
    exempt: bool

    @property
    def speed(self) -> float:
        """Its last cruising speed (0 if never under way)."""
        return self.cruise[1] if self.cruise else 0.0


def _place(track: _Track) -> _Place:
    t, x, y, sigma = track.samples.last[1:5].tolist()
    vehicle = track.vehicle if track.onset_frame is not None else None
    return _Place(t, x, y, sigma, track.cruise, track.moved, vehicle, track.exempt)


def _moved_from_birth(
    born: tuple[float, float, float, int], samples: SampleBuffer, now: float, reach_m: float
) -> bool:
    """Whether a track's mean position over the last second lies farther than `reach_m` from
    its mean over its first second (`born`: its start and the sums and count of its positions)."""
    _, sx, sy, n = born
    recent = samples.since(now - 1.0)[:, 2:4].mean(axis=0)
    return math.hypot(float(recent[0]) - sx / n, float(recent[1]) - sy / n) > reach_m


def _earliest_rest_s(cruise: tuple[float, float], max_decel_mps2: float) -> float:
    """The earliest time a rest can begin after a window under way, (t, speed): tyres need
    speed / max_decel_mps2 to bring the vehicle to rest."""
    return cruise[0] + cruise[1] / max_decel_mps2


def _leaves_a_place(track: _Track) -> bool:
    """Whether a track has something to pass on: motion, a rest, or its exemption."""
    return track.moved or track.onset_frame is not None or track.exempt


class StationaryEvents:
    """Vehicles at rest for at least `min_duration_s`, reported at once and until they move."""

    name = "stationary"
    config_model = StationaryConfig

    def __init__(self, config: StationaryConfig):
        self.config = config
        self.traffic3d_stream_start(stream=None)

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.tracks: dict[int, _Track] = {}
        self.fps = stream.fps if stream is not None else 30.0
        self.first_s: float | None = None
        self.places: deque[_Place] = deque()  # of ended tracks with something to pass on

    @hookimpl
    def traffic3d_detect_events(self, frame: FrameMeta, states: list[GroundState]) -> list[Event]:
        c = self.config
        now = frame.timestamp_s
        if self.first_s is None:
            self.first_s = now
        while self.places and self.places[0].t < now - c.handover_s:
            self.places.popleft()
        events = []
        for s in states:
            if not s.valid:
                if s.invalid_reason == VIEW_MOVED and (held := self.tracks.get(s.track_id)) is not None:
                    held.last_frame = frame.frame  # still in the image: its state holds
                continue
            x, y = s.position_m
            sigma = s.position_sigma_m if s.position_sigma_m is not None else c.default_position_sigma_m
            track = self.tracks.get(s.track_id)
            if track is None:
                moved, vehicle, exempt, cruise = self._handed_over(now, x, y, sigma)
                # a vehicle already accepted at rest needs no new motion to be at rest again
                exempt |= now <= self.first_s + max(1.0, c.min_duration_s) or vehicle is not None
                track = _Track(moved, exempt, s.track_id if vehicle is None else vehicle)
                track.cruise = cruise  # the vehicle's braking bounds its rest across the break
                self.tracks[s.track_id] = track
            track.last_frame = frame.frame
            track.samples.append((frame.frame, now, x, y, sigma))
            if track.born is None or now - track.born[0] <= 1.0:
                t0, sx, sy, n = track.born or (now, 0.0, 0.0, 0)
                track.born = (t0, sx + x, sy + y, n + 1)  # its first second
            elif not track.moved:
                track.moved = _moved_from_birth(track.born, track.samples, now, max(c.handover_m, 3 * sigma))
            track.samples.drop_before(now - c.window_max_s - 1e-9)
            event = self._step(frame, s.track_id, track)
            if event is not None:
                events.append(event)
        for track_id in [
            k for k, t in self.tracks.items() if (frame.frame - t.last_frame) / self.fps > c.track_gap_s
        ]:
            events += self._close(frame.frame, now, track_id)
        return events

    def _handed_over(
        self, now: float, x: float, y: float, sigma: float
    ) -> tuple[bool, int | None, bool, tuple[float, float] | None]:
        """What a new track born here continues of a track last seen near here, a closed one or
        one the tracker has lost but not yet given up: whether a vehicle that had moved was seen
        here, and the identity of a vehicle that was at rest here (the nearest), which the new
        track keeps. Near: within `handover_m` or three position errors, plus what the vehicle
        can have covered since it was last seen at its last cruising speed (a vehicle lost while
        braking comes to rest farther on)."""
        reach = max(self.config.handover_m, 3 * sigma)
        lost = [
            _place(t)
            for t in self.tracks.values()
            if _leaves_a_place(t) and len(t.samples) and t.samples.last[1] < now
        ]
        moved, vehicle, exempt, nearest = False, None, False, math.inf
        cruise, earliest, decel = None, -math.inf, self.config.max_decel_mps2
        for place in [*self.places, *lost]:
            distance = math.hypot(x - place.x, y - place.y)
            if distance > max(reach, 3 * place.sigma) + place.speed * (now - place.t):
                continue
            moved |= place.moved
            exempt |= place.exempt
            if place.vehicle is not None and distance < nearest:
                vehicle, nearest = place.vehicle, distance
            if place.cruise is not None and (halt := _earliest_rest_s(place.cruise, decel)) > earliest:
                cruise, earliest = place.cruise, halt  # any of them may be this vehicle: the strictest
        return moved, vehicle, exempt, cruise

    def _at_rest(self, speed: float, sigma: float) -> bool:
        return speed + self.config.confidence_sigmas * sigma <= self.config.speed_max_mps

    def _under_way(self, speed: float, sigma: float) -> bool:
        return speed - self.config.confidence_sigmas * sigma >= self.config.speed_move_mps

    def _decided(self, speed: float, sigma: float) -> bool:
        return self._at_rest(speed, sigma) or self._under_way(speed, sigma)

    def _step(self, frame: FrameMeta, track_id: int, track: _Track) -> Event | None:
        c = self.config
        samples = track.samples.rows
        measured = window_speed(
            samples, c.min_duration_s, c.window_max_s, self._decided, c.window_coverage_min
        )
        if measured is None:
            return None  # undecided: the state stays
        speed, sigma, first = measured
        window_t = float(samples[first, 1])
        if self._under_way(speed, sigma):
            track.moved = True
            track.cruise = ((window_t + frame.timestamp_s) / 2, speed)
            return (
                self._complete(frame.frame, track_id, track, track.onset_frame)
                if track.onset_frame is not None
                else None
            )
        if track.onset_frame is not None:
            track.last_rest_frame = frame.frame
            return None
        if c.require_motion_before and not (track.moved or track.exempt):
            return None
        if track.cruise is not None and window_t < _earliest_rest_s(track.cruise, c.max_decel_mps2):
            return None  # halted faster than tyres allow: wait until the halt outlasts that
        if c.robust_rest and not self._at_rest(median_slope_speed(samples[first:]), sigma):
            return None  # the positions jump about: a box swapped between moving vehicles
        onset = int(samples[first, 0])
        track.onset_frame, track.confirmed_frame, track.last_rest_frame = onset, frame.frame, frame.frame
        rest_s = frame.timestamp_s - window_t
        x, y = track.xy
        return Event(
            frame=frame.frame,
            event_type=STATIONARY,
            start_frame=onset,
            end_frame=frame.frame,
            track_ids=[track_id],
            score=self._score(rest_s),
            attributes={
                ONGOING: 1.0,
                "latency_s": rest_s,
                "speed_mps": speed,
                "x_m": x,
                "y_m": y,
                STATIONARY_VEHICLE: float(track.vehicle),
            },
        )

    def _score(self, rest_s: float) -> float:
        return rest_s / (rest_s + self.config.min_duration_s)

    def _complete(self, frame: int, track_id: int, track: _Track, onset: int) -> Event:
        track.onset_frame = None
        rest_s = (track.last_rest_frame - onset) / self.fps
        x, y = track.xy
        return Event(
            frame=frame,
            event_type=STATIONARY,
            start_frame=onset,
            end_frame=track.last_rest_frame,
            track_ids=[track_id],
            score=self._score(rest_s),
            attributes={
                "stationary_s": rest_s,
                "confirmed_frame": float(track.confirmed_frame),
                "x_m": x,
                "y_m": y,
                STATIONARY_VEHICLE: float(track.vehicle),
            },
        )

    def _close(self, frame: int, now_s: float, track_id: int) -> list[Event]:
        track = self.tracks.pop(track_id)
        if _leaves_a_place(track):
            self.places.append(_place(track))
        return (
            [] if track.onset_frame is None else [self._complete(frame, track_id, track, track.onset_frame)]
        )

    @hookimpl
    def traffic3d_stream_end(self, last_frame):
        if last_frame is None:
            self.tracks = {}
            return []
        events = [
            e
            for track_id in sorted(self.tracks)
            for e in self._close(last_frame.frame, last_frame.timestamp_s, track_id)
        ]
        self.places.clear()
        return events


traffic3d_plugin = StationaryEvents
