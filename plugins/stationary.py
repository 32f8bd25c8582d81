"""`stationary`: vehicles at rest on the carriageway (a breakdown, a crash, a stopped queue head),
reported as soon as the rest is known and followed frame by frame while it lasts.

Per track, the road positions of the last `window_max_s` are kept. At each frame the speed is
the least-squares slope of the positions over the last `min_duration_s`; its standard error is
the larger of what the projector's `position_sigma_m` gives and what the scatter of the
positions about the fitted line gives (the measured jitter of this track's boxes). When that
error is above `speed_sigma_max_mps` (a far vehicle, a few pixels tall), the window grows, up to
`window_max_s`, until the speed is known well enough to tell rest from motion (or is clearly,
by three errors, that of a vehicle under way); a track whose speed cannot be known that well is
not judged.

A vehicle is at rest when that speed is at or below `speed_max_mps`, and under way again when
it reaches `speed_move_mps` (the gap between the two keeps noise from toggling the state).
With `require_motion_before`, only a track that was seen under way first can come to rest: a
box that never moved is as likely a sign or a shadow detected as a vehicle as a parked one. It
is off by default, because a stopped vehicle that the tracker loses and picks up again (a few
frames without its detection) continues as a new track that has never moved; a track born in
the stream's first second is exempt either way (the video's start is not the vehicle's).

Two records per stop, both `vehicle_stationary` naming the track:
* when the rest is confirmed, the early report, with the `ongoing` attribute 1, from the
  first frame of the window that showed it (`start_frame`) to this frame; its latency
  (`latency_s`) is the time from that first frame to the report;
* when the vehicle moves again, its track is unseen for `track_gap_s`, or the stream ends, the
  complete record: `start_frame` as above, `end_frame` the last frame seen at rest, and
  `confirmed_frame` the frame of the early report (the frames from it to `end_frame` are the
  ones at which the vehicle was being reported as stopped).
The score rises with the time at rest: 0.5 when the rest has lasted `min_duration_s`.
"""

import math
from collections import deque

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from traffic3d.core.actev.names import STATIONARY
from traffic3d.core.hooks import hookimpl
from traffic3d.schemas import Event, FrameMeta, GroundState
from traffic3d.schemas.event import ONGOING


class StationaryConfig(BaseModel):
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
    speed_sigma_max_mps: float = Field(
        0.5, gt=0, description="a speed less certain than this cannot tell rest from motion"
    )
    require_motion_before: bool = Field(
        False, description="only a track seen under way (or there from the stream's start) can come to rest"
    )
    track_gap_s: float = Field(2.0, gt=0, le=3600, description="a track unseen this long has ended")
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
    samples: np.ndarray, span_s: float, sigma_max_mps: float, window_max_s: float, moving_mps: float
) -> tuple[float, float, int] | None:
    """(speed, its standard error, index of the window's first sample) of the shortest window
    from `span_s` up to `window_max_s` (doubling) whose speed is known to `sigma_max_mps`, or
    is clearly (three errors) above `moving_mps`; None if there is none.

    `samples` rows are (frame, t, x, y, sigma), oldest first, the newest the current frame.
    """
    now = samples[-1, 1]
    span = span_s
    while True:
        first = int(np.searchsorted(samples[:, 1], now - span - 1e-9))
        window = samples[first:]
        if len(window) >= 3 and now - window[0, 1] >= 0.8 * span:
            t = window[:, 1] - window[:, 1].mean()
            spread = float(t @ t)
            vx = float(t @ (window[:, 2] - window[:, 2].mean())) / spread
            vy = float(t @ (window[:, 3] - window[:, 3].mean())) / spread
            residuals = np.hypot(
                window[:, 2] - window[:, 2].mean() - vx * t, window[:, 3] - window[:, 3].mean() - vy * t
            )
            scatter = math.sqrt(float(residuals @ residuals) / max(len(window) - 2, 1) / 2)
            sigma = max(float(np.median(window[:, 4])), scatter) / math.sqrt(spread)
            speed = math.hypot(vx, vy)
            if sigma <= sigma_max_mps or speed - 3 * sigma >= moving_mps:
                return speed, sigma, first
        if span >= window_max_s or now - samples[0, 1] < span:
            return None
        span = min(2 * span, window_max_s)


class _Track:
    __slots__ = ("confirmed_frame", "last_frame", "last_rest_frame", "moved", "onset_frame", "samples", "xy")

    def __init__(self) -> None:
        self.samples: deque[tuple[float, float, float, float, float]] = deque()
        self.moved = False
        self.onset_frame: int | None = None  # set while at rest
        self.confirmed_frame = 0
        self.last_rest_frame = 0
        self.last_frame = 0
        self.xy = (0.0, 0.0)


class StationaryEvents:
    """Vehicles at rest for at least `min_duration_s`, reported at once and until they move."""

    name = "stationary"
    config_model = StationaryConfig

    def __init__(self, config: StationaryConfig):
        self.config = config
        self.tracks: dict[int, _Track] = {}
        self.fps = 30.0
        self.first_s: float | None = None

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.tracks = {}
        self.fps = stream.fps
        self.first_s: float | None = None

    @hookimpl
    def traffic3d_detect_events(self, frame: FrameMeta, states: list[GroundState]) -> list[Event]:
        c = self.config
        if self.first_s is None:
            self.first_s = frame.timestamp_s
        events = []
        for s in states:
            if not s.valid:
                continue
            track = self.tracks.get(s.track_id)
            if track is None:
                track = self.tracks[s.track_id] = _Track()
                track.moved = frame.timestamp_s <= self.first_s + 1.0  # there when the video began

            track.last_frame = frame.frame
            sigma = s.position_sigma_m if s.position_sigma_m is not None else c.default_position_sigma_m
            track.samples.append((frame.frame, frame.timestamp_s, s.x_m, s.y_m, sigma))
            while track.samples[0][1] < frame.timestamp_s - c.window_max_s - 1e-9:
                track.samples.popleft()
            event = self._step(frame, s.track_id, track)
            if event is not None:
                events.append(event)
        for track_id in [
            k for k, t in self.tracks.items() if (frame.frame - t.last_frame) / self.fps > c.track_gap_s
        ]:
            events += self._close(frame.frame, track_id)
        return events

    def _step(self, frame: FrameMeta, track_id: int, track: _Track) -> Event | None:
        c = self.config
        measured = window_speed(
            np.array(track.samples), c.min_duration_s, c.speed_sigma_max_mps, c.window_max_s, c.speed_move_mps
        )
        if measured is None:
            return None
        speed, _, first = measured
        if track.onset_frame is not None:  # at rest: until it moves again
            if speed >= c.speed_move_mps:
                return self._complete(frame.frame, track_id, track)
            track.last_rest_frame = frame.frame
            track.xy = (track.samples[-1][2], track.samples[-1][3])
            return None
        if speed >= c.speed_move_mps:
            track.moved = True
        if speed > c.speed_max_mps or (c.require_motion_before and not track.moved):
            return None
        onset = int(track.samples[first][0])
        track.onset_frame, track.confirmed_frame, track.last_rest_frame = onset, frame.frame, frame.frame
        track.xy = (track.samples[-1][2], track.samples[-1][3])
        rest_s = frame.timestamp_s - track.samples[first][1]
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
                "x_m": track.xy[0],
                "y_m": track.xy[1],
            },
        )

    def _score(self, rest_s: float) -> float:
        return rest_s / (rest_s + self.config.min_duration_s)

    def _complete(self, frame: int, track_id: int, track: _Track) -> Event:
        onset = track.onset_frame
        track.onset_frame = None
        track.moved = True
        rest_s = (track.last_rest_frame - onset) / self.fps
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
                "x_m": track.xy[0],
                "y_m": track.xy[1],
            },
        )

    def _close(self, frame: int, track_id: int) -> list[Event]:
        track = self.tracks.pop(track_id)
        return [] if track.onset_frame is None else [self._complete(frame, track_id, track)]

    @hookimpl
    def traffic3d_stream_end(self, last_frame):
        if last_frame is None:
            self.tracks = {}
            return []
        return [e for track_id in sorted(self.tracks) for e in self._close(last_frame.frame, track_id)]


traffic3d_plugin = StationaryEvents
