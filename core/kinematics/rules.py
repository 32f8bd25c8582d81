"""The training-free event rules of Yu et al. on one track's kinematic samples (DESIGN.md §3).

Each model has a frame-level trigger, a looser border condition, and an event-level validity
test. A run is a stretch of samples where the border holds; it becomes an event candidate when
the trigger held somewhere inside it, and it closes when the border fails (for longer than
`gap_s`, 0 in the paper) or the track ends. A candidate is emitted once its closing context is
known: at once for the paper's measures, or `settle_s` later for the settled ones.

Measures, the paper's and the extensions (each a config switch, so both can be scored):
* turn angle, `border`: v_theta(t_e) - v_theta(t_s), wrapped to (-180, 180] (the paper);
  `settled`: the mean heading over `settle_s` after the run minus the mean over `settle_s`
  before it, unwrapped. The border run covers only the sharp part of a turn, and a U-turn's
  180 degrees wraps onto a small angle, so the paper's measure under-reads both.
* speeds at the ends, `ends`: v_r(t_s) and v_r(t_e) (the paper); `settled`: the lowest and
  highest speed over `settle_s` before t_s and after t_e, so a vehicle that creeps the last
  metre after the braking phase still counts as stopped.
"""

import math
from collections import deque
from dataclasses import dataclass
from typing import Literal

from traffic3d.core.actev.names import STARTS, STOPS, TURNS_LEFT, TURNS_RIGHT, U_TURN
from traffic3d.core.kinematics.track import Sample


@dataclass(frozen=True)
class TurnParams:
    trigger_radps: float
    border_radps: float
    speed_min_mps: float
    duration_min_s: float
    angle_min_deg: float
    angle_max_deg: float
    angle: Literal["border", "settled"] = "border"
    settle_s: float = 1.0
    gap_s: float = 0.0


@dataclass(frozen=True)
class LinearParams:
    trigger_mps2: float
    border_mps2: float
    duration_min_s: float
    stop_speed_max_mps: float
    move_speed_min_mps: float
    speeds: Literal["ends", "settled"] = "ends"
    settle_s: float = 1.0
    gap_s: float = 0.0


@dataclass(frozen=True)
class Candidate:
    event_type: str
    start_frame: int
    end_frame: int
    score: float
    attributes: dict[str, float]


@dataclass
class _Run:
    start: Sample
    last: Sample
    triggered: bool
    before: list[Sample]
    after: list[Sample]
    closed_at: float | None = None  # time of the first sample past the run


class _RunDetector:
    """Border runs with their trigger flag and the samples around them."""

    def __init__(self, settle_s: float, gap_s: float, needs_after: bool):
        self.settle_s = settle_s
        self.gap_s = gap_s
        self.needs_after = needs_after
        self.history: deque[Sample] = deque()
        self.run: _Run | None = None
        self.pending: list[_Run] = []

    def push(self, sample: Sample, border: bool, trigger: bool) -> list[_Run]:
        done = []
        for run in self.pending:
            run.after.append(sample)
        still = []
        for run in self.pending:
            (done if sample.t - run.last.t >= self.settle_s else still).append(run)
        self.pending = still
        run = self.run
        if border:
            if run is None:
                before = [s for s in self.history if s.t >= sample.t - self.settle_s]
                self.run = _Run(sample, sample, trigger, before, [])
            else:
                run.last = sample
                run.triggered |= trigger
        elif run is not None and sample.t - run.last.t > self.gap_s:
            self.run = None
            if run.triggered:
                if self.needs_after:
                    run.after = [sample]
                    self.pending.append(run)
                else:
                    done.append(run)
        self.history.append(sample)
        while self.history and self.history[0].t < sample.t - self.settle_s:
            self.history.popleft()
        return done

    def finish(self) -> list[_Run]:
        done = list(self.pending)
        if self.run is not None and self.run.triggered:
            done.append(self.run)
        self.pending, self.run = [], None
        return done


def _mean_heading(samples: list[Sample]) -> float | None:
    values = [s.heading_rad for s in samples if s.heading_rad is not None]
    return sum(values) / len(values) if values else None


class TurnDetector:
    def __init__(self, params: TurnParams):
        self.p = params
        self.runs = _RunDetector(params.settle_s, params.gap_s, params.angle == "settled")

    def push(self, s: Sample) -> list[Candidate]:
        rate = abs(s.turn_rate_radps) if s.turn_rate_radps is not None else -1.0
        moving = s.speed_mps is not None and s.speed_mps >= self.p.speed_min_mps
        border = moving and rate >= self.p.border_radps
        trigger = moving and rate >= self.p.trigger_radps
        return self._classify(self.runs.push(s, border, trigger))

    def finish(self) -> list[Candidate]:
        return self._classify(self.runs.finish())

    def _angle_deg(self, run: _Run) -> float | None:
        if self.p.angle == "border":
            if run.start.heading_rad is None or run.last.heading_rad is None:
                return None
            return math.degrees(-math.remainder(-(run.last.heading_rad - run.start.heading_rad), math.tau))
        before = _mean_heading([*run.before, run.start])
        after = _mean_heading([run.last, *run.after])
        if before is None or after is None:
            return None
        return math.degrees(after - before)

    def _classify(self, runs: list[_Run]) -> list[Candidate]:
        out = []
        for run in runs:
            duration = run.last.t - run.start.t
            angle = self._angle_deg(run)
            if angle is None or duration < self.p.duration_min_s or abs(angle) <= self.p.angle_min_deg:
                continue
            magnitude = abs(angle)
            if magnitude > self.p.angle_max_deg:
                kind, score = U_TURN, min(magnitude / 180.0, 1.0)
            else:
                kind = TURNS_LEFT if angle > 0 else TURNS_RIGHT
                score = max(0.0, 1.0 - abs(magnitude - 90.0) / 90.0)
            out.append(
                Candidate(
                    kind,
                    run.start.frame,
                    run.last.frame,
                    score,
                    {"turn_angle_deg": angle, "duration_s": duration},
                )
            )
        return out


class LinearDetector:
    def __init__(self, params: LinearParams):
        self.p = params
        self.runs = _RunDetector(params.settle_s, params.gap_s, params.speeds == "settled")

    def push(self, s: Sample) -> list[Candidate]:
        accel = abs(s.accel_mps2) if s.accel_mps2 is not None else -1.0
        return self._classify(self.runs.push(s, accel >= self.p.border_mps2, accel >= self.p.trigger_mps2))

    def finish(self) -> list[Candidate]:
        return self._classify(self.runs.finish())

    def _speeds(self, run: _Run) -> tuple[float, float, float, float] | None:
        """(lowest, highest) speed at the start, then at the end."""
        if self.p.speeds == "ends":
            a, b = run.start.speed_mps, run.last.speed_mps
            return None if a is None or b is None else (a, a, b, b)
        before = [s.speed_mps for s in [*run.before, run.start] if s.speed_mps is not None]
        after = [s.speed_mps for s in [run.last, *run.after] if s.speed_mps is not None]
        if not before or not after:
            return None
        return min(before), max(before), min(after), max(after)

    def _classify(self, runs: list[_Run]) -> list[Candidate]:
        out = []
        p = self.p
        for run in runs:
            duration = run.last.t - run.start.t
            speeds = self._speeds(run)
            if speeds is None or duration < p.duration_min_s:
                continue
            start_low, start_high, end_low, end_high = speeds
            starts = start_low <= p.stop_speed_max_mps and end_high >= p.move_speed_min_mps
            stops = start_high >= p.move_speed_min_mps and end_low <= p.stop_speed_max_mps
            if starts and stops:  # both readings fit: go by which end is slower
                starts, stops = start_low < end_low, start_low >= end_low
            attributes = {
                "duration_s": duration,
                "speed_start_mps": start_low if starts else start_high,
                "speed_end_mps": end_high if starts else end_low,
            }
            if starts:
                out.append(
                    Candidate(
                        STARTS,
                        run.start.frame,
                        run.last.frame,
                        max(0.0, 1.0 - start_low / p.stop_speed_max_mps),
                        attributes,
                    )
                )
            elif stops:
                out.append(
                    Candidate(
                        STOPS,
                        run.start.frame,
                        run.last.frame,
                        max(0.0, 1.0 - end_low / p.stop_speed_max_mps),
                        attributes,
                    )
                )
        return out
