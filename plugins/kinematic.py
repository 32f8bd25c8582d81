"""`kinematic`: training-free vehicle events from ground-plane kinematics (Yu et al., DESIGN.md §3).

Per track: velocity from the ground positions (a least-squares window whose span follows the
position's uncertainty), speed and unwrapped heading, and sliding-window least-squares slopes
of both (acceleration and angular rate); then the turning model (left, right, U-turn) and the
linear model (starts, stops) with their trigger, border and valid conditions.

The eleven physical parameters are the paper's; the method switches below them choose between
the paper's literal measures and the extensions documented in `core/kinematics/`. An event is
emitted at the first frame at which its end (and, for settled measures, the context after it)
is known; a track unseen for `track_gap_s` is closed and its open runs are decided.
"""

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from traffic3d.core.hooks import hookimpl
from traffic3d.core.kinematics.artefacts import ArtefactParams, RestWatch, impossible_motion, position_jump
from traffic3d.core.kinematics.presets import PRESETS
from traffic3d.core.kinematics.rules import LinearDetector, LinearParams, TurnDetector, TurnParams
from traffic3d.core.kinematics.track import KinematicsParams, Sample, TrackKinematics
from traffic3d.schemas import Event, FrameMeta, GroundState


class KinematicConfig(BaseModel):
    """The kinematic plugin's settings: the paper's eleven physical parameters, then the method switches (a
    preset names a set of them)."""

    model_config = ConfigDict(extra="forbid")
    preset: Literal["paper", "extended", "meva-annotations", "video"] | None = Field(
        None,
        description="a named set of the method switches (core/kinematics/presets.py); own keys override it",
    )
    # -- the turning model ---------------------------------------------------------------
    turn_rate_trigger_degps: float = Field(15.0, gt=0, description="angular rate that starts a turn")
    turn_rate_border_degps: float = Field(5.0, gt=0, description="angular rate that still counts as turning")
    turn_speed_min_mps: float = Field(
        1.0, ge=0, description="slower than this, heading changes are not turns"
    )
    turn_duration_min_s: float = Field(1.0, ge=0, description="shortest turn")
    turn_angle_min_deg: float = Field(30.0, gt=0, description="smallest heading change that is a turn")
    turn_radius_min_m: float = Field(
        0.0, ge=0, description="tighter circles are tracking artefacts (0: no limit)"
    )
    lateral_accel_max_mps2: float = Field(
        0.0, ge=0, description="more lateral acceleration is a tracking artefact (0: no limit)"
    )
    turn_angle_max_deg: float = Field(135.0, gt=0, description="larger heading changes are U-turns")
    # -- the linear model ----------------------------------------------------------------
    accel_trigger_mps2: float = Field(0.8, gt=0, description="acceleration that starts a start or stop")
    accel_border_mps2: float = Field(0.3, gt=0, description="acceleration that still counts")
    linear_duration_min_s: float = Field(1.0, ge=0, description="shortest start or stop")
    stop_speed_max_mps: float = Field(0.5, gt=0, description="at or below this a vehicle is at rest")
    move_speed_min_mps: float = Field(2.0, gt=0, description="at or above this a vehicle is moving")
    # -- method ---------------------------------------------------------------------------
    window_s: float = Field(0.5, gt=0, description="w: half-width of the slope windows")
    velocity_span_min_s: float = Field(0.7, gt=0, description="shortest span the velocity is fitted over")
    velocity_span_max_s: float = Field(
        0.7, gt=0, description="longest span (reached where a point is far and uncertain)"
    )
    speed_sigma_mps: float = Field(0.25, gt=0, description="speed error the velocity span is chosen to reach")
    default_position_sigma_m: float = Field(
        0.1, gt=0, description="position error when the projector gives none"
    )
    heading_min_speed_mps: float = Field(
        1.0, ge=0, description="below this the heading is held, not measured"
    )
    full_windows: bool = Field(
        True, description="slopes only where the whole window lies inside the track (the paper)"
    )
    turn_angle: Literal["border", "settled"] = Field(
        "border", description="turn angle over the border run, or between settled headings"
    )
    end_speeds: Literal["ends", "settled"] = Field(
        "ends", description="speeds at the run's ends, or over settled spans around it"
    )
    settle_s: float = Field(1.0, gt=0, description="span before and after a run for the settled measures")
    border_gap_s: float = Field(0.0, ge=0, description="a border run survives dips shorter than this")
    track_ends: Literal["missing", "evidence"] = Field(
        "missing",
        description="whether a track's first and last moments say the vehicle was at rest beyond them",
    )
    track_end_reach_s: float = Field(
        5.0, gt=0, description="longest slow approach to rest before a track ends (evidence)"
    )
    cut_turns: bool = Field(
        False, description="a turn cut short by its track's start or end turned at least as far as seen"
    )
    cut_u_turn_min_deg: float = Field(
        90.0, gt=0, le=180, description="a turn cut short past this angle may be a U-turn (cut_turns)"
    )
    turn_start_seen: bool = Field(
        False, description="a turn already under way at its track's first sample is none"
    )
    slow_ends: bool = Field(
        False,
        description="starts from and stops to a slow speed (under move_speed_min) count too, ranked lowest",
    )
    gentle_starts_stops: bool = Field(
        False, description="a run from rest to under way (or back) counts without reaching the trigger"
    )
    track_gap_s: float = Field(1.0, gt=0, description="a track unseen this long has ended")
    speed_sigma_max_mps: float = Field(
        0.0, ge=0, description="a track's first and last speeds known worse than this are no speeds (0: any)"
    )
    split_on_artefacts: bool = Field(
        False, description="a position jump or an acceleration no vehicle has cuts the track's kinematics"
    )
    speed_max_mps: float = Field(70.0, gt=0, description="no vehicle moves faster (split_on_artefacts)")
    accel_max_mps2: float = Field(
        15.0,
        gt=0,
        description="no vehicle accelerates, brakes or corners harder, measurement noise included (split_on_artefacts)",
    )

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("preset") in PRESETS:
            return {**PRESETS[data["preset"]], **data}
        return data

    @model_validator(mode="after")
    def _ordered(self) -> "KinematicConfig":
        if self.turn_rate_border_degps > self.turn_rate_trigger_degps:
            raise ValueError("turn_rate_border_degps must not exceed turn_rate_trigger_degps")
        if self.accel_border_mps2 > self.accel_trigger_mps2:
            raise ValueError("accel_border_mps2 must not exceed accel_trigger_mps2")
        if self.turn_angle_min_deg >= self.turn_angle_max_deg:
            raise ValueError("turn_angle_min_deg must be below turn_angle_max_deg")
        if self.stop_speed_max_mps >= self.move_speed_min_mps:
            raise ValueError("stop_speed_max_mps must be below move_speed_min_mps")
        if self.velocity_span_min_s > self.velocity_span_max_s:
            raise ValueError("velocity_span_min_s must not exceed velocity_span_max_s")
        if self.cut_turns and self.turn_start_seen:
            raise ValueError("cut_turns and turn_start_seen contradict each other: choose one")
        return self

    def turn_params(self) -> TurnParams:
        """The turning model's settings, in radians."""
        return TurnParams(
            trigger_radps=math.radians(self.turn_rate_trigger_degps),
            border_radps=math.radians(self.turn_rate_border_degps),
            turn_speed_min_mps=self.turn_speed_min_mps,
            turn_duration_min_s=self.turn_duration_min_s,
            turn_angle_min_deg=self.turn_angle_min_deg,
            turn_angle_max_deg=self.turn_angle_max_deg,
            turn_angle=self.turn_angle,
            settle_s=self.settle_s,
            border_gap_s=self.border_gap_s,
            turn_radius_min_m=self.turn_radius_min_m,
            lateral_accel_max_mps2=self.lateral_accel_max_mps2,
            cut_turns=self.cut_turns,
            cut_u_turn_min_deg=self.cut_u_turn_min_deg,
            turn_start_seen=self.turn_start_seen,
        )

    def linear_params(self) -> LinearParams:
        """The linear model's settings."""
        return LinearParams(
            accel_trigger_mps2=self.accel_trigger_mps2,
            accel_border_mps2=self.accel_border_mps2,
            linear_duration_min_s=self.linear_duration_min_s,
            stop_speed_max_mps=self.stop_speed_max_mps,
            move_speed_min_mps=self.move_speed_min_mps,
            end_speeds=self.end_speeds,
            settle_s=self.settle_s,
            border_gap_s=self.border_gap_s,
            track_ends=self.track_ends,
            track_end_reach_s=self.track_end_reach_s,
            slow_ends=self.slow_ends,
            gentle_starts_stops=self.gentle_starts_stops,
        )

    def kinematics_params(self, fps: float) -> KinematicsParams:
        """A track's kinematics settings at the stream's frame rate."""
        return KinematicsParams(
            fps=fps,
            accel_window_s=self.window_s,
            velocity_min_span_s=self.velocity_span_min_s,
            velocity_max_span_s=self.velocity_span_max_s,
            speed_sigma_mps=self.speed_sigma_mps,
            heading_min_speed_mps=self.heading_min_speed_mps,
            full_windows=self.full_windows,
            default_sigma_m=self.default_position_sigma_m,
            speed_sigma_max_mps=self.speed_sigma_max_mps,
        )

    def artefact_params(self) -> ArtefactParams | None:
        """The artefact limits (None without `split_on_artefacts`)."""
        if not self.split_on_artefacts:
            return None
        return ArtefactParams(
            speed_max_mps=self.speed_max_mps,
            accel_max_mps2=self.accel_max_mps2,
            speed_min_mps=self.move_speed_min_mps,
            quiet_s=self.velocity_span_max_s / 2 + self.window_s,
        )


@dataclass(frozen=True)
class _Settings:
    """The config, turned once per stream into what each part of a track takes."""

    kinematics: KinematicsParams
    turn: TurnParams
    linear: LinearParams
    artefacts: ArtefactParams | None
    default_sigma_m: float

    @classmethod
    def of(cls, config: KinematicConfig, fps: float) -> "_Settings":
        return cls(
            config.kinematics_params(fps),
            config.turn_params(),
            config.linear_params(),
            config.artefact_params(),
            config.default_position_sigma_m,
        )


class _Track:
    """One track's kinematics and its two models; with `split_on_artefacts`, cut into pieces at
    motion no vehicle can make (`core/kinematics/artefacts.py`), each piece decided apart."""

    __slots__ = (
        "artefacts",
        "held",
        "kinematics",
        "last",
        "last_seen_s",
        "linear",
        "quiet_until",
        "rest",
        "settings",
        "turn",
    )

    def __init__(self, settings: _Settings):
        self.settings = settings
        self.kinematics = TrackKinematics(settings.kinematics)
        self.turn = TurnDetector(settings.turn)
        self.linear = LinearDetector(settings.linear)
        self.last_seen_s = 0.0
        self.artefacts = settings.artefacts
        self.held: deque[Sample] = deque()  # samples waiting quiet_s before they are decided
        self.quiet_until = -math.inf
        self.last: tuple[float, float, float, float] | None = None  # t, x, y, sigma
        self.rest = RestWatch(self.artefacts) if self.artefacts is not None else None

    def add(self, frame: int, t: float, x: float, y: float, sigma_m: float | None) -> list:
        artefacts, rest = self.artefacts, self.rest
        if artefacts is None or rest is None:  # the event stage's inner loop: the paper's path kept short
            samples = self.kinematics.add(frame, t, x, y, sigma_m)
            return self._decide(samples) if samples else samples
        out = []
        sigma = sigma_m or self.settings.default_sigma_m
        if self.last is not None:
            t0, x0, y0, sigma0 = self.last
            jumped = position_jump(artefacts, t - t0, (x0, y0), (x, y), max(sigma0, sigma))
            if rest.leaves_too_fast(t, x, y, sigma) or jumped:
                rest.reset()
                out += self._samples(self.kinematics.finish()) + self._release() + self._cut()
                self.kinematics = TrackKinematics(self.settings.kinematics)
        self.last = (t, x, y, sigma)
        return out + self._samples(self.kinematics.add(frame, t, x, y, sigma_m))

    def _samples(self, samples: list[Sample]) -> list:
        a = self.artefacts
        if a is None:
            return self._decide(samples)
        out = []
        held = self.held
        for sample in samples:
            if impossible_motion(a, sample):
                while held and held[-1].t >= sample.t - a.quiet_s:  # its windows reach back this far
                    held.pop()
                out += self._release()
                if self.quiet_until < sample.t:
                    out += self._cut()
                self.quiet_until = sample.t + a.quiet_s
                continue
            if sample.t <= self.quiet_until:
                continue
            held.append(sample)
            ready = []
            while held[0].t < sample.t - a.quiet_s:
                ready.append(held.popleft())
            out += self._decide(ready)
        return out

    def _decide(self, samples: list[Sample]) -> list:
        out = []
        turn, linear = self.turn.push, self.linear.push
        for sample in samples:
            out += turn(sample)
            out += linear(sample)
        return out

    def _release(self) -> list:
        out = self._decide(list(self.held))
        self.held.clear()
        return out

    def _cut(self) -> list:
        """End this piece: nothing is inferred across the cut, and the next piece's start is no
        vehicle appearing."""
        out = self.turn.cut() + self.linear.cut()
        self.turn = TurnDetector(self.settings.turn)
        self.linear = LinearDetector(self.settings.linear)
        self.linear.begins_with_stream = True
        return out

    def close(self, ends_with_stream: bool = False) -> list:
        out = self._samples(self.kinematics.finish()) + self._release()
        return out + self.turn.finish() + self.linear.finish(ends_with_stream)


class KinematicEvents:
    """Turns, U-turns, starts and stops of every track, decided by the paper's kinematic rules."""

    name = "kinematic"
    config_model = KinematicConfig

    def __init__(self, config: KinematicConfig):
        self.config = config
        self.fps = 30.0
        self.settings = _Settings.of(config, self.fps)
        self.tracks: dict[int, _Track] = {}
        self.last_sweep_s = float("-inf")
        self.stream_first_s: float | None = None

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.fps = stream.fps
        self.settings = _Settings.of(self.config, self.fps)  # once a stream, not once a track
        self.tracks = {}
        self.last_sweep_s = float("-inf")
        self.stream_first_s = None

    @hookimpl
    def traffic3d_detect_events(self, frame: FrameMeta, states: list[GroundState]) -> list[Event]:
        found = []
        tracks, now = self.tracks, frame.timestamp_s
        if self.stream_first_s is None:
            self.stream_first_s = now
        for state in states:
            if not state.valid:
                continue
            track = tracks.get(state.track_id)
            if track is None:
                track = tracks[state.track_id] = _Track(self.settings)
                # a track there from the stream's first moments began before the stream did
                track.linear.begins_with_stream = now - self.stream_first_s <= self.config.track_gap_s
            track.last_seen_s = now
            candidates = track.add(state.frame, now, *state.position_m, state.position_sigma_m)
            if candidates:
                found += [(state.track_id, c) for c in candidates]
        # look for ended tracks a few times a second, not at every frame
        if frame.timestamp_s - self.last_sweep_s < self.config.track_gap_s / 4:
            return [self._event(frame.frame, track_id, c) for track_id, c in found]
        self.last_sweep_s = frame.timestamp_s
        gone = [
            k for k, t in self.tracks.items() if frame.timestamp_s - t.last_seen_s > self.config.track_gap_s
        ]
        for track_id in gone:
            found += [(track_id, c) for c in self.tracks.pop(track_id).close()]
        return [self._event(frame.frame, track_id, c) for track_id, c in found]

    @hookimpl
    def traffic3d_stream_end(self, last_frame: FrameMeta | None) -> list[Event]:
        # tracks still there when the stream ends did not end: the video did
        found = [(k, c) for k, t in sorted(self.tracks.items()) for c in t.close(ends_with_stream=True)]
        self.tracks = {}
        if last_frame is None:
            return []
        return [self._event(last_frame.frame, track_id, c) for track_id, c in found]

    @staticmethod
    def _event(frame: int, track_id: int, candidate) -> Event:
        return Event(
            frame=frame,
            event_type=candidate.event_type,
            start_frame=candidate.start_frame,
            end_frame=candidate.end_frame,
            track_ids=[track_id],
            score=candidate.score,
            attributes=candidate.attributes,
        )


traffic3d_plugin = KinematicEvents
