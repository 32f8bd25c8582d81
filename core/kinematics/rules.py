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
* turns cut short (`cut_turns`, off in the paper): a run already open at the track's first
  sample or still open at its last turned at least as far as seen, so the valid condition
  |theta| > theta_min cannot refute it and its class is open upwards. Under theta_min it is a
  turn scored at half the paper's score (below every turn seen whole); past
  `cut_u_turn_min_deg` (a junction turn is over by 90 degrees) it is its class and also a
  U-turn scored at half the paper's. For annotated tracks, which begin and end with the
  activity (MEVA: a U-turn's annotation "begins when the vehicle has ceased linear motion").
* signs (always): a linear run keeps the sign of its acceleration. A braking straight into a
  pull-away is a stop and then a start; bridged by `gap_s` into one run by |a_r|, its end
  speeds would make it neither. (With the paper's `gap_s` of 0, |a_r| falls under the border
  between the two anyway, so the paper's rule is unchanged.) Turn runs go by |a_theta| as in
  the paper: far away, heading noise can flip the rate's sign inside one turn, and the settled
  angle does not depend on the run's sign.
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
  observed ones. A start or stop whose rest or motion the track's start stands in for is timed
  from the track's start for t_linear_min, as its reported interval is.
* gentle starts and stops (`gentle_starts_stops`, off in the paper): a linear run that never
  reached the trigger is kept, and it is a start or stop when its speeds show the change of
  state itself (from rest to under way, or back, observed or with a track end standing in); it
  scores half as much as one the trigger saw. The trigger only tells a real acceleration from speed noise,
  and noise does not carry a vehicle from v_stop_max to v_move_min; car-park pull-aways of
  0.3-0.5 m/s^2 stay under the trigger all the way.
* slow ends (`slow_ends`, off in the paper): a run through v_move_min that never reached rest
  is a start from a slow speed or a stop to one, scored at most 0.25, below all others (MEVA: a
  start is "from stopped or a slow velocity", a stop counts "even if the car never completely
  stops"). A held stop whose vehicle speeds up again, or stays slow past `track_end_reach_s`,
  becomes one.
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
    cut_turns: bool = False  # a turn cut short by its track's start or end is a lower bound
    cut_u_turn_min_deg: float = 90.0  # a turn cut short past this may be a U-turn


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
    slow_ends: bool = False  # starts from and stops to a slow speed count too (ranked lowest)
    gentle: bool = False  # runs from rest to under way (or back) count without the trigger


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
    sign: int  # signed runs: +1 speeding up, -1 braking; runs by magnitude: 1
    at_track_end: bool = False  # the run was still open when the track ended
    at_track_start: bool = False  # the run was already open at the track's first sample
    slow_before: bool = False  # the vehicle was slower than move_speed_min from the track's start to here
    moving_before: bool = False  # the vehicle was faster than stop_speed_max from the track's start to here


class _RunDetector:
    """Border runs with their trigger flag and the samples around them. With `signed`, a run
    keeps one sign: a reversal closes it and opens the next, even within `gap_s`."""

    def __init__(
        self, settle_s: float, gap_s: float, needs_after: bool, signed: bool, untriggered: bool = False
    ):
        self.settle_s = settle_s
        self.gap_s = gap_s
        self.needs_after = needs_after
        self.signed = signed
        self.untriggered = untriggered  # runs the trigger never reached are kept too
        self.history: deque[Sample] = deque()
        self.run: _Run | None = None
        self.pending: list[_Run] = []

    def push(self, sample: Sample, sign: int, trigger: bool) -> list[_Run]:
        """`sign`: +1 or -1 where the border holds with that sign, 0 where it fails."""
        done = []
        t = sample.t
        oldest = t - self.settle_s
        if self.pending:
            still = []
            for run in self.pending:
                run.after.append(sample)
                (done if run.last.t <= oldest else still).append(run)
            self.pending = still
        run = self.run
        history = self.history
        if run is not None and (
            (sign == -run.sign and self.signed) or (not sign and t - run.last.t > self.gap_s)
        ):
            self._close(run, sample, done)
            run = None
        if sign:
            if run is None:
                before = [s for s in history if s.t >= oldest]
                self.run = _Run(sample, sample, trigger, before, [], sign, at_track_start=not history)
            else:
                run.last = sample
                run.triggered |= trigger
        history.append(sample)
        while history[0].t < oldest:
            history.popleft()
        return done

    def _close(self, run: _Run, sample: Sample, done: list[_Run]) -> None:
        self.run = None
        if run.triggered or self.untriggered:
            if self.needs_after:
                run.after = [sample]
                self.pending.append(run)
            else:
                done.append(run)

    def finish(self) -> list[_Run]:
        done = list(self.pending)
        if self.run is not None and (self.run.triggered or self.untriggered):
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
        # heading noise far away can flip the rate's sign inside a turn: its runs go by magnitude
        self.runs = _RunDetector(params.settle_s, params.gap_s, params.angle == "settled", signed=False)

    def push(self, s: Sample) -> list[Candidate]:
        rate = abs(s.turn_rate_radps) if s.turn_rate_radps is not None else -1.0
        moving = s.speed_mps is not None and s.speed_mps >= self.p.speed_min_mps
        sign = 1 if moving and rate >= self.p.border_radps else 0  # turn runs go by magnitude
        # a heading change no vehicle can make is a tracking artefact: it may not start a turn
        trigger = moving and rate >= self.p.trigger_radps and self._drivable(s.speed_mps, rate)
        closed = self.runs.push(s, sign, trigger)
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
        p = self.p
        for run in runs:
            duration = run.last.t - run.start.t
            angle = self._angle_deg(run)
            if angle is None or duration < p.duration_min_s:
                continue
            # a turn cut short by its track's start or end turned at least this far
            cut = p.cut_turns and (run.at_track_start or run.at_track_end)
            magnitude = abs(angle)
            if magnitude <= p.angle_min_deg and not cut:
                continue
            attributes = {
                "turn_angle_deg": angle,
                "duration_s": duration,
                "inferred_from_track_end": float(cut),
            }
            if magnitude > p.angle_max_deg:
                kind, score = U_TURN, min(magnitude / 180.0, 1.0)
            else:
                kind = TURNS_LEFT if angle > 0 else TURNS_RIGHT
                score = max(0.0, 1.0 - abs(magnitude - 90.0) / 90.0)
                if magnitude <= p.angle_min_deg:
                    score *= 0.5  # may be a turn: below every turn seen whole
            out.append(Candidate(kind, run.start.frame, run.last.frame, score, attributes))
            if cut and kind != U_TURN and magnitude >= p.cut_u_turn_min_deg:
                # past the end of an ordinary turn and still turning: it may be going round
                out.append(
                    Candidate(U_TURN, run.start.frame, run.last.frame, 0.5 * magnitude / 180.0, attributes)
                )
        return out


class LinearDetector:
    def __init__(self, params: LinearParams):
        self.p = params
        # a braking straight into a pull-away is a stop and then a start, not one run
        self.runs = _RunDetector(
            params.settle_s, params.gap_s, params.speeds == "settled", signed=True, untriggered=params.gentle
        )
        self.first: Sample | None = None
        self.last: Sample | None = None
        # the track was already there when the stream began: its start says nothing of rest
        self.begins_with_stream = False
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
        p, runs, speed = self.p, self.runs, s.speed_mps
        slow = speed is None or speed < p.move_speed_min_mps
        moving = speed is not None and speed > p.stop_speed_max_mps
        signed = s.accel_mps2
        accel = abs(signed) if signed is not None else -1.0
        sign = (1 if signed > 0 else -1) if accel >= p.border_mps2 else 0
        run = runs.run
        closed = runs.push(s, sign, accel >= p.trigger_mps2)
        opened = runs.run
        if opened is not None and opened is not run:
            opened.slow_before = self.slow_so_far and slow
            opened.moving_before = self.moving_so_far and moving
        self.slow_so_far &= slow
        self.moving_so_far &= moving
        out = self._classify(closed) if closed else closed
        # a held stop is dropped when the vehicle speeds up again or the wait runs out: then it
        # slowed down without stopping
        if self.held:
            keep = []
            for r, sp in self.held:
                if slow and s.t - r.last.t <= self.p.track_end_reach_s:
                    keep.append((r, sp))
                elif (slowed := self._slow_end(r, sp)) is not None:
                    out = [*out, slowed]
            self.held = keep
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

    def finish(self, ends_with_stream: bool = False) -> list[Candidate]:
        """The events still open when the track ends. A track that was still there when the
        stream ended (`ends_with_stream`) did not end: its end says nothing of rest, and what
        waited on it is dropped."""
        if ends_with_stream:
            out = self._classify(self.runs.finish(), at_end=False)
            self.held, self.held_starts = [], []
            return out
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
            speeds = self._speeds(run)
            if speeds is None:
                continue
            start_low, start_high, end_low, end_high = speeds
            long_enough = run.last.t - run.start.t >= p.duration_min_s
            near_track_start = (
                not self.begins_with_stream and run.start.t - self.first.t <= p.track_end_reach_s
            )
            began_at_rest = (
                evidence and start_low > p.stop_speed_max_mps and run.slow_before and near_track_start
            )
            began_under_way = evidence and run.moving_before and start_high > end_high and near_track_start
            # a start or stop that the track's start stands in for began no later than the track
            from_track_start = began_at_rest or began_under_way
            if not long_enough and not (from_track_start and run.last.t - self.first.t >= p.duration_min_s):
                continue
            from_rest = start_low <= p.stop_speed_max_mps or began_at_rest
            rises = start_low <= end_low or began_at_rest
            if (long_enough or began_at_rest) and from_rest and rises:
                if end_high >= p.move_speed_min_mps:
                    out.append(self._start(run, start_low, end_high, began_at_rest, began_at_rest))
                    continue
                if evidence and end_low > p.stop_speed_max_mps:
                    # under way but still short of move_speed_min: wait for it, or for the track's end
                    if at_end:
                        out.append(self._start(run, start_low, end_high, True, began_at_rest))
                    else:
                        self.held_starts.append((run, start_low, began_at_rest))
                    continue
            if start_high < p.move_speed_min_mps and began_under_way and end_low <= p.stop_speed_max_mps:
                # under way since the track began, braking to an observed rest: it was moving before
                out.append(
                    self._stop(run, start_high, end_low, run.last.frame, inferred=True, from_track_start=True)
                )
                continue
            if not long_enough:
                continue
            if start_high >= p.move_speed_min_mps:
                if end_low <= p.stop_speed_max_mps:
                    out.append(self._stop(run, start_high, end_low, run.last.frame, inferred=False))
                    continue
                if evidence and end_low < p.move_speed_min_mps:
                    if at_end:  # the track ends right here, slow: it came to rest
                        out.append(
                            self._stop(run, start_high, 0.0, self.last.frame, inferred=True, seen_low=end_low)
                        )
                    else:
                        self.held.append((run, speeds))
                    continue
            if (slow_end := self._slow_end(run, speeds)) is not None:
                out.append(slow_end)
        return out

    def _slow_end(self, run: _Run, speeds: tuple[float, float, float, float]) -> Candidate | None:
        """With `slow_ends`, a run through move_speed_min that never reached rest: a start from a
        slow speed to one under way, or a slowing from under way to a slow speed."""
        if not (self.p.slow_ends and run.triggered):
            return None
        start_low, start_high, end_low, end_high = speeds
        moving = self.p.move_speed_min_mps
        if start_low < moving <= end_high and start_low < end_low:
            return self._candidate(
                STARTS, run, run.start.frame, run.last.frame, start_low, end_high, start_low, "slow"
            )
        if end_low < moving <= start_high and end_high < start_high:
            return self._candidate(
                STOPS, run, run.start.frame, run.last.frame, start_high, end_low, end_low, "slow"
            )
        return None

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
        inferred: bool | Literal["slow"],
    ) -> Candidate:
        """Scored by how close to rest the slow end is: observed ones in [0, 1] by v_stop_max,
        ones whose rest a track end stood in for in [0, 0.5] by the slowest speed seen, and
        slow ends (no rest at all) in [0, 0.25], both by v_move_min."""
        if inferred == "slow":
            score = 0.25 * max(0.0, 1.0 - rest_speed / self.p.move_speed_min_mps)
        elif inferred:
            score = 0.5 * max(0.0, 1.0 - rest_speed / self.p.move_speed_min_mps)
        else:
            score = max(0.0, 1.0 - rest_speed / self.p.stop_speed_max_mps)
        if not run.triggered:
            score *= 0.5  # a gentle change ranks below one the trigger saw
        attributes = {
            "duration_s": run.last.t - run.start.t,
            "speed_start_mps": speed_start,
            "speed_end_mps": speed_end,
            "inferred_from_track_end": float(inferred is True),
            "slow_end": float(inferred == "slow"),
        }
        return Candidate(kind, first, last, score, attributes)
