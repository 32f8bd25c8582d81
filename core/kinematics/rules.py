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
* drivable turns (off in the paper): an angular rate that would put the vehicle on a circle
  tighter than `radius_min_m`, or give it more lateral acceleration than `lateral_accel_max_mps2`,
  is no turn but a tracking artefact (a swapped identity, a box that jumps, heading noise at
  walking pace); such a sample cannot trigger a turn (it may continue one a drivable sample began).
* speeds at the ends, `ends`: v_r(t_s) and v_r(t_e) (the paper); `settled`: the lowest and
  highest speed over `settle_s` before t_s and after t_e, so a vehicle that creeps the last
  metre after the braking phase still counts as stopped.
* track ends, `missing` (the paper): a run is judged on the speeds it reached; `evidence`: a
  vehicle does not appear or vanish at speed. A braking run after which the vehicle stays slower
  than `move_speed_min` until its track ends, within `track_end_reach_s`, ends at rest at the
  track's end; an acceleration run before which the vehicle was slower than that since its
  track began, within `track_end_reach_s`, began at rest at the track's start; and an
  acceleration run from rest after which the vehicle is under way (faster than `stop_speed_max`)
  but still short of `move_speed_min` is a start once it reaches that speed, or when its track
  ends within `track_end_reach_s` with the vehicle not back at rest; and a braking run to an
  observed rest, before which the vehicle was under way (faster than `stop_speed_max`) since its
  track began, within `track_end_reach_s`, is a stop even when the speeds seen stayed short of
  `move_speed_min`. (Annotated tracks
  begin "when motion is evident" and end "when motion has stopped"; a background-subtraction
  detector sees a vehicle only while it moves; and boxes interpolated between key frames make
  the last metres of a stop look like a creep.) Such inferred events score at most 0.5, below
  observed ones.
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
    radius_min_m: float = 0.0  # 0: no limit (the paper)
    lateral_accel_max_mps2: float = 0.0  # 0: no limit (the paper)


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
    track_ends: Literal["missing", "evidence"] = "missing"
    track_end_reach_s: float = 5.0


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
    at_track_end: bool = False  # the run was still open when the track ended
    slow_before: bool = False  # the vehicle was slower than move_speed_min from the track's start to here
    moving_before: bool = False  # the vehicle was faster than stop_speed_max from the track's start to here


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
        if self.pending:
            still = []
            for run in self.pending:
                run.after.append(sample)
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
        history = self.history
        history.append(sample)
        oldest = sample.t - self.settle_s
        while history[0].t < oldest:
            history.popleft()
        return done

    def finish(self) -> list[_Run]:
        done = list(self.pending)
        if self.run is not None and self.run.triggered:
            self.run.at_track_end = True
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
        # a heading change no vehicle can make is a tracking artefact: it may not start a turn
        trigger = moving and rate >= self.p.trigger_radps and self._drivable(s.speed_mps, rate)
        closed = self.runs.push(s, border, trigger)
        return self._classify(closed) if closed else closed

    def finish(self) -> list[Candidate]:
        return self._classify(self.runs.finish())

    def _drivable(self, speed: float, rate: float) -> bool:
        """Whether a vehicle can turn this fast: its path's radius v / w is no tighter than
        `radius_min_m`, and its lateral acceleration v w no more than tyres allow."""
        p = self.p
        if p.radius_min_m and rate * p.radius_min_m > speed:
            return False
        return not (p.lateral_accel_max_mps2 and speed * rate > p.lateral_accel_max_mps2)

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
        self.first: Sample | None = None
        self.last: Sample | None = None
        self.slow_so_far = True  # every speed since the track began was below move_speed_min
        self.moving_so_far = True  # every speed since the track began was above stop_speed_max
        self.held: list[tuple[_Run, tuple[float, float, float, float]]] = []  # stops awaiting the track's end
        # starts from rest that were still short of move_speed_min: (run, lowest start speed,
        # whether the rest was inferred), awaiting the vehicle reaching that speed or its track's end
        self.held_starts: list[tuple[_Run, float, bool]] = []

    def push(self, s: Sample) -> list[Candidate]:
        if self.first is None:
            self.first = s
        self.last = s
        slow = s.speed_mps is None or s.speed_mps < self.p.move_speed_min_mps
        moving = s.speed_mps is not None and s.speed_mps > self.p.stop_speed_max_mps
        accel = abs(s.accel_mps2) if s.accel_mps2 is not None else -1.0
        opened = self.runs.run is None
        closed = self.runs.push(s, accel >= self.p.border_mps2, accel >= self.p.trigger_mps2)
        if opened and self.runs.run is not None:
            self.runs.run.slow_before = self.slow_so_far and slow
            self.runs.run.moving_before = self.moving_so_far and moving
        self.slow_so_far &= slow
        self.moving_so_far &= moving
        # a held stop is dropped when the vehicle speeds up again or the wait runs out
        if self.held:
            self.held = [
                (r, sp) for r, sp in self.held if slow and s.t - r.last.t <= self.p.track_end_reach_s
            ]
        out = self._classify(closed) if closed else closed
        if self.held_starts:
            out = out + self._held_starts(s, slow)
        return out

    def _held_starts(self, s: Sample, slow: bool) -> list[Candidate]:
        """A held start is confirmed when the vehicle reaches move_speed_min, dropped when it is
        back at rest or the wait runs out."""
        out, keep = [], []
        at_rest = s.speed_mps is not None and s.speed_mps <= self.p.stop_speed_max_mps
        for run, low, began_at_rest in self.held_starts:
            if not slow:
                out.append(
                    self._start(run, low, s.speed_mps, inferred=began_at_rest, began_at_rest=began_at_rest)
                )
            elif not at_rest and s.t - run.last.t <= self.p.track_end_reach_s:
                keep.append((run, low, began_at_rest))
        self.held_starts = keep
        return out

    def finish(self) -> list[Candidate]:
        out = self._classify(self.runs.finish(), at_end=True)
        for run, speeds in self.held:  # the track ended without the vehicle moving off again
            out.append(self._stop(run, speeds[1], 0.0, self.last.frame, inferred=True))
        for run, low, began_at_rest in self.held_starts:  # the track ended with the vehicle under way
            out.append(
                self._start(run, low, self.last.speed_mps or 0.0, inferred=True, began_at_rest=began_at_rest)
            )
        self.held = []
        self.held_starts = []
        return out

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

    def _classify(self, runs: list[_Run], at_end: bool = False) -> list[Candidate]:
        out = []
        p = self.p
        evidence = p.track_ends == "evidence"
        for run in runs:
            duration = run.last.t - run.start.t
            speeds = self._speeds(run)
            if speeds is None or duration < p.duration_min_s:
                continue
            start_low, start_high, end_low, end_high = speeds
            began_at_rest = (
                evidence
                and start_low > p.stop_speed_max_mps
                and run.slow_before
                and run.start.t - self.first.t <= p.track_end_reach_s
            )
            from_rest = start_low <= p.stop_speed_max_mps or began_at_rest
            rises = start_low <= end_low or began_at_rest
            if from_rest and rises and end_high >= p.move_speed_min_mps:
                out.append(self._start(run, start_low, end_high, began_at_rest, began_at_rest))
                continue
            if evidence and from_rest and rises and end_low > p.stop_speed_max_mps:
                # under way but still short of move_speed_min: wait for it, or for the track's end
                if at_end:
                    out.append(self._start(run, start_low, end_high, True, began_at_rest))
                else:
                    self.held_starts.append((run, start_low, began_at_rest))
                continue
            began_under_way = (
                evidence
                and run.moving_before
                and start_high > end_high
                and run.start.t - self.first.t <= p.track_end_reach_s
            )
            if start_high < p.move_speed_min_mps and began_under_way and end_low <= p.stop_speed_max_mps:
                # under way since the track began, braking to an observed rest: it was moving before
                out.append(
                    self._stop(run, start_high, end_low, run.last.frame, inferred=True, from_track_start=True)
                )
                continue
            if start_high >= p.move_speed_min_mps:
                if end_low <= p.stop_speed_max_mps:
                    out.append(self._stop(run, start_high, end_low, run.last.frame, inferred=False))
                elif evidence and end_low < p.move_speed_min_mps:
                    if at_end:  # the track ends right here, slow: it came to rest
                        out.append(
                            self._stop(run, start_high, 0.0, self.last.frame, inferred=True, seen_low=end_low)
                        )
                    else:
                        self.held.append((run, speeds))
        return out

    def _start(self, run: _Run, low: float, high: float, inferred: bool, began_at_rest: bool) -> Candidate:
        """A start from `low` to `high`; `inferred` when the track's ends stood in for what was not
        seen; it begins at the track's start when the rest before it was inferred."""
        first = self.first.frame if began_at_rest else run.start.frame
        return self._candidate(STARTS, run, first, run.last.frame, low, high, low, inferred)

    def _stop(
        self,
        run: _Run,
        high: float,
        low: float,
        end_frame: int,
        inferred: bool,
        seen_low: float | None = None,
        from_track_start: bool = False,
    ) -> Candidate:
        """A stop from `high` to `low`; `inferred` when a track end stood in for what was not seen:
        the rest after it (scored by `seen_low`, the slowest speed seen, or the track's last), or
        the motion before it (`from_track_start`: it begins at the track's start)."""
        seen = seen_low if seen_low is not None else (self.last.speed_mps or 0.0)
        first = self.first.frame if from_track_start else run.start.frame
        rest = low if from_track_start or not inferred else seen
        return self._candidate(STOPS, run, first, end_frame, high, low, rest, inferred)

    def _candidate(
        self,
        kind: str,
        run: _Run,
        first: int,
        last: int,
        speed_start: float,
        speed_end: float,
        rest_speed: float,
        inferred: bool,
    ) -> Candidate:
        """Scored by how close to rest the slow end is; inferred ones rank below observed ones,
        by how slow the slowest speed seen was."""
        if inferred:
            score = 0.5 * max(0.0, 1.0 - rest_speed / self.p.move_speed_min_mps)
        else:
            score = max(0.0, 1.0 - rest_speed / self.p.stop_speed_max_mps)
        attributes = {
            "duration_s": run.last.t - run.start.t,
            "speed_start_mps": speed_start,
            "speed_end_mps": speed_end,
            "inferred_from_track_end": float(inferred),
        }
        return Candidate(kind, first, last, score, attributes)
