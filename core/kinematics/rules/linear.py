"""The linear model of Yu et al.: starts and stops of one track.

**The paper's model.** A sample *triggers* when |a_r| reaches `accel_trigger_mps2`; the *border* holds
while |a_r| >= `accel_border_mps2`. A border run in which the trigger held is a candidate. It is a
*valid* start when it lasted `linear_duration_min_s`, began at rest (v_r <= `stop_speed_max_mps`) and
ended under way (v_r >= `move_speed_min_mps`); a valid stop the other way round. Scored by how
close to rest its slow end is (1 at standstill, 0 at `stop_speed_max_mps`).

A run is decided by the first row of `RULES` that applies to it: each row is the paper's rule or
one named policy, a method below with its own paragraph; a row that applies either emits
candidates, holds the run for what follows, or drops it. The rows of a policy whose switch is
off never apply, so with every switch off the table is the paper's model.

**Policies**, each with its own switch (off, the paper's behaviour, unless said):

* `signs` (always on): a linear run keeps the sign of its acceleration. A braking straight into
  a pull-away is a stop and then a start; bridged by `border_gap_s` into one run by |a_r|, its end
  speeds would make it neither. With the paper's `border_gap_s` of 0, |a_r| falls under the border
  between the two anyway, so the paper's rule is unchanged.
* `end_speeds`, the speeds at the ends. `ends` (the paper): v_r(t_s) and v_r(t_e). `settled`: the
  lowest and highest speed over `settle_s` before t_s and after t_e, so a vehicle that creeps
  the last metre after the braking phase still counts as stopped.
* `track_ends`. `missing` (the paper): a run is judged on the speeds it reached. `evidence`: a
  vehicle does not appear or vanish at speed (annotated tracks begin "when motion is evident"
  and end "when motion has stopped"; a background-subtraction detector sees a vehicle only while
  it moves; boxes interpolated between key frames make the last metres of a stop look like a
  creep). Its rows, within `track_end_reach_s` of the track's start or end:
  `start_from_track_start` (slow since the track began, then an acceleration to under way: the
  track's start stands in for the rest), `held_start` (from rest to under way but still short of
  `move_speed_min_mps`: a start once it gets there, or when the track ends with it under way),
  `stop_from_track_start` (under way since the track began, braking to an observed rest), and
  `held_stop` (braking to slower than `move_speed_min_mps` and staying slow until the track
  ends: a stop at the track's end). Such inferred events score at most 0.5, below observed
  ones. The stream's own first and last frames are not track ends (`begins_with_stream`,
  `finish(ends_with_stream=True)`).
* `gentle_starts_stops`: a run that never reached the trigger is kept, and it is a
  start or stop when its speeds show the change of state itself; it scores half as much as one
  the trigger saw. The trigger only tells a real acceleration from speed noise, and noise does
  not carry a vehicle from v_stop_max to v_move_min; car-park pull-aways of 0.3-0.5 m/s^2 stay
  under the trigger all the way.
* `slow_ends`: a run through v_move_min that never reached rest is a start from a slow speed or
  a stop to one, scored at most 0.25, below all others (MEVA: a start is "from stopped or a slow
  velocity", a stop counts "even if the car never completely stops"). A held stop whose vehicle
  speeds up again, or stays slow past `track_end_reach_s`, becomes one.
"""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from traffic3d.core.actev.names import STARTS, STOPS
from traffic3d.core.kinematics.rules.runs import Candidate, Run, RunDetector
from traffic3d.core.kinematics.track import Sample


@dataclass(frozen=True)
class LinearParams:
    """The linear model's settings: the paper's trigger, border, duration and speed limits, and the switches
    of its extensions."""

    # the paper's
    accel_trigger_mps2: float
    accel_border_mps2: float
    linear_duration_min_s: float
    stop_speed_max_mps: float
    move_speed_min_mps: float
    # the policies'
    end_speeds: Literal["ends", "settled"]
    settle_s: float
    border_gap_s: float
    track_ends: Literal["missing", "evidence"]
    track_end_reach_s: float
    slow_ends: bool
    gentle_starts_stops: bool


@dataclass(frozen=True)
class Case:
    """What the rules read of one closed run: its end speeds and where it lies in its track."""

    run: Run
    start_low: float
    start_high: float
    end_low: float
    end_high: float
    long_enough: bool  # it lasted duration_min_s
    began_at_rest: bool  # track_ends evidence: slow since the track's start, which stands in for rest
    began_under_way: bool  # track_ends evidence: under way since the track's start, then braking
    at_end: bool  # decided at the track's end


DROP: list[Candidate] = []  # a rule that applies and emits nothing


class LinearDetector:
    """Starts and stops of one track: runs of acceleration past the trigger within the border (the paper's
    model), valid when they go from rest to under way or back; fed sample by sample, it returns each event
    once it is decided."""

    def __init__(self, params: LinearParams):
        self.p = params
        # signs: a braking straight into a pull-away is a stop and then a start, not one run
        self.runs = RunDetector(
            params.settle_s,
            params.border_gap_s,
            params.end_speeds == "settled",
            signed=True,
            untriggered=params.gentle_starts_stops,
        )
        self._first: Sample | None = None
        self._last: Sample | None = None
        # the track was already there when the stream began: its start says nothing of rest
        self.begins_with_stream = False
        self.slow_so_far = True  # every speed since the track began was below move_speed_min
        self.moving_so_far = True  # every speed since the track began was above stop_speed_max
        self.held: list[tuple[Run, tuple[float, float, float, float]]] = []  # held stops
        # held starts: (run, lowest start speed, whether the rest was inferred)
        self.held_starts: list[tuple[Run, float, bool]] = []

    # -- the samples ----------------------------------------------------------------------

    @property
    def first(self) -> Sample:
        """The track's first sample: nothing is decided before one."""
        assert self._first is not None, "no sample yet"
        return self._first

    @property
    def last(self) -> Sample:
        """The track's latest sample."""
        assert self._last is not None, "no sample yet"
        return self._last

    def push(self, s: Sample) -> list[Candidate]:
        """Add the next sample; return the starts and stops it decided."""
        if self._first is None:
            self._first = s
        self._last = s
        p, runs, speed = self.p, self.runs, s.speed_mps
        slow = speed is None or speed < p.move_speed_min_mps
        moving = speed is not None and speed > p.stop_speed_max_mps
        signed = s.accel_mps2
        accel = abs(signed) if signed is not None else -1.0
        sign = 0 if signed is None or accel < p.accel_border_mps2 else (1 if signed > 0 else -1)
        run = runs.run
        closed = runs.push(s, sign, accel >= p.accel_trigger_mps2)
        opened = runs.run
        if opened is not None and opened is not run:
            opened.slow_before = self.slow_so_far and slow
            opened.moving_before = self.moving_so_far and moving
        self.slow_so_far &= slow
        self.moving_so_far &= moving
        out = self._decide(closed) if closed else []
        if self.held:
            out = out + self._held_stops(s, slow)
        if self.held_starts:
            out = out + self._held_starts(s, slow)
        return out

    def finish(self, ends_with_stream: bool = False) -> list[Candidate]:
        """The events still open when the track ends. A track that was still there when the
        stream ended (`ends_with_stream`) did not end: its end says nothing of rest, and what
        waited on it is dropped."""
        if ends_with_stream:
            out = self._decide(self.runs.finish(), at_end=False)
            self.held, self.held_starts = [], []
            return out
        out = self._decide(self.runs.finish(), at_end=True)
        for run, speeds in self.held:  # held_stop: the track ended without the vehicle moving off
            out.append(self._stop(run, speeds[1], 0.0, self.last.frame, inferred=True))
        for run, low, began_at_rest in self.held_starts:  # held_start: it ended under way
            out.append(
                self._start(run, low, self.last.speed_mps or 0.0, inferred=True, began_at_rest=began_at_rest)
            )
        self.held, self.held_starts = [], []
        return out

    def cut(self) -> list[Candidate]:
        """The track's kinematics are cut here (`split_on_artefacts`): the open run and what
        waited on the track's end are dropped; a cut is no track end."""
        out = self._decide(self.runs.abandon(), at_end=False)
        self.held, self.held_starts = [], []
        return out

    # -- the table ------------------------------------------------------------------------

    def _decide(self, runs: list[Run], at_end: bool = False) -> list[Candidate]:
        out = []
        for run in runs:
            case = self._case(run, at_end)
            if case is None:
                continue
            for _, rule in RULES:
                verdict = rule(self, case)
                if verdict is not None:
                    out += verdict
                    break
        return out

    def _case(self, run: Run, at_end: bool) -> Case | None:
        p = self.p
        speeds = self._speeds(run)
        if speeds is None:
            return None
        start_low, start_high, _, end_high = speeds
        evidence = p.track_ends == "evidence"
        near_track_start = not self.begins_with_stream and run.start.t - self.first.t <= p.track_end_reach_s
        return Case(
            run,
            *speeds,
            long_enough=run.last.t - run.start.t >= p.linear_duration_min_s,
            began_at_rest=evidence
            and start_low > p.stop_speed_max_mps
            and run.slow_before
            and near_track_start,
            began_under_way=evidence and run.moving_before and start_high > end_high and near_track_start,
            at_end=at_end,
        )

    def _speeds(self, run: Run) -> tuple[float, float, float, float] | None:
        """The `end_speeds` policy: (lowest, highest) speed at the start, then at the end."""
        if self.p.end_speeds == "ends":
            a, b = run.start.speed_mps, run.last.speed_mps
            return None if a is None or b is None else (a, a, b, b)
        before = [s.speed_mps for s in [*run.before, run.start] if s.speed_mps is not None]
        after = [s.speed_mps for s in [run.last, *run.after] if s.speed_mps is not None]
        if not before or not after:
            return None
        return min(before), max(before), min(after), max(after)

    def too_short(self, c: Case) -> list[Candidate] | None:
        """The paper: a run shorter than duration_min_s is no event. (track_ends evidence: unless
        the track's start stands in for its beginning and the track is long enough since.)"""
        from_track_start = c.began_at_rest or c.began_under_way
        if c.long_enough or (
            from_track_start and c.run.last.t - self.first.t >= self.p.linear_duration_min_s
        ):
            return None
        return DROP

    def _rises_from_rest(self, c: Case) -> bool:
        return (c.long_enough or c.began_at_rest) and (
            (c.start_low <= self.p.stop_speed_max_mps and c.start_low <= c.end_low) or c.began_at_rest
        )

    def start(self, c: Case) -> list[Candidate] | None:
        """The paper's start: from rest to under way (track_ends evidence: from the rest the
        track's start stands in for, `start_from_track_start`)."""
        if self._rises_from_rest(c) and c.end_high >= self.p.move_speed_min_mps:
            return [self._start(c.run, c.start_low, c.end_high, c.began_at_rest, c.began_at_rest)]
        return None

    def held_start(self, c: Case) -> list[Candidate] | None:
        """track_ends evidence: from rest to under way but short of move_speed_min: held until
        the vehicle reaches it or the track ends (`_held_starts`), or a start at once when the
        track ends here."""
        if not (self.p.track_ends == "evidence" and self._rises_from_rest(c)):
            return None
        if c.end_low <= self.p.stop_speed_max_mps:
            return None
        if c.at_end:
            return [self._start(c.run, c.start_low, c.end_high, True, c.began_at_rest)]
        self.held_starts.append((c.run, c.start_low, c.began_at_rest))
        return DROP

    def stop_from_track_start(self, c: Case) -> list[Candidate] | None:
        """track_ends evidence: under way since the track began, braking to an observed rest, is
        a stop even when the speeds seen stayed short of move_speed_min; it begins at the
        track's start."""
        p = self.p
        if c.start_high < p.move_speed_min_mps and c.began_under_way and c.end_low <= p.stop_speed_max_mps:
            return [
                self._stop(
                    c.run, c.start_high, c.end_low, c.run.last.frame, inferred=True, from_track_start=True
                )
            ]
        return None

    def inferred_too_short(self, c: Case) -> list[Candidate] | None:
        """The paper's duration for the rows below: only starts and stops from a track's start
        may be shorter."""
        return None if c.long_enough else DROP

    def stop(self, c: Case) -> list[Candidate] | None:
        """The paper's stop: from under way to rest."""
        p = self.p
        if c.start_high >= p.move_speed_min_mps and c.end_low <= p.stop_speed_max_mps:
            return [self._stop(c.run, c.start_high, c.end_low, c.run.last.frame, inferred=False)]
        return None

    def held_stop(self, c: Case) -> list[Candidate] | None:
        """track_ends evidence: from under way to slower than move_speed_min, not yet at rest:
        held until the track ends with the vehicle still slow (a stop), or it speeds up again or
        the wait runs out (`_held_stops`); a stop at once when the track ends here."""
        p = self.p
        if not (p.track_ends == "evidence" and c.start_high >= p.move_speed_min_mps):
            return None
        if c.end_low >= p.move_speed_min_mps:
            return None
        if c.at_end:
            return [self._stop(c.run, c.start_high, 0.0, self.last.frame, inferred=True, seen_low=c.end_low)]
        self.held.append((c.run, (c.start_low, c.start_high, c.end_low, c.end_high)))
        return DROP

    def slow_end(self, c: Case) -> list[Candidate] | None:
        """slow_ends: a run through move_speed_min that never reached rest is a start from a
        slow speed, or a slowing from under way to a slow speed."""
        found = self._slow_end(c.run, (c.start_low, c.start_high, c.end_low, c.end_high))
        return None if found is None else [found]

    # -- what waits for the track ---------------------------------------------------------

    def _held_stops(self, s: Sample, slow: bool) -> list[Candidate]:
        """A held stop is dropped when the vehicle speeds up again or the wait runs out: it slowed
        down without stopping (a slow end, with that policy)."""
        out, keep = [], []
        for r, sp in self.held:
            if slow and s.t - r.last.t <= self.p.track_end_reach_s:
                keep.append((r, sp))
            elif (slowed := self._slow_end(r, sp)) is not None:
                out.append(slowed)
        self.held = keep
        return out

    def _held_starts(self, s: Sample, slow: bool) -> list[Candidate]:
        """A held start is confirmed when the vehicle reaches move_speed_min, dropped when it is
        back at rest or the wait runs out."""
        out, keep = [], []
        at_rest = s.speed_mps is not None and s.speed_mps <= self.p.stop_speed_max_mps
        for run, low, began_at_rest in self.held_starts:
            if not slow and s.speed_mps is not None:  # not slow: it has a speed
                out.append(
                    self._start(run, low, s.speed_mps, inferred=began_at_rest, began_at_rest=began_at_rest)
                )
            elif not at_rest and s.t - run.last.t <= self.p.track_end_reach_s:
                keep.append((run, low, began_at_rest))
        self.held_starts = keep
        return out

    # -- the candidates -------------------------------------------------------------------

    def _slow_end(self, run: Run, speeds: tuple[float, float, float, float]) -> Candidate | None:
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

    def _start(self, run: Run, low: float, high: float, inferred: bool, began_at_rest: bool) -> Candidate:
        """A start from `low` to `high`; `inferred` when the track's ends stood in for what was not
        seen; it begins at the track's start when the rest before it was inferred."""
        first = self.first.frame if began_at_rest else run.start.frame
        return self._candidate(STARTS, run, first, run.last.frame, low, high, low, inferred)

    def _stop(
        self,
        run: Run,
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
        run: Run,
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
            score *= 0.5  # gentle: a change the trigger never saw ranks below one it saw
        attributes = {
            "duration_s": run.last.t - run.start.t,
            "speed_start_mps": speed_start,
            "speed_end_mps": speed_end,
            "inferred_from_track_end": float(inferred is True),
            "slow_end": float(inferred == "slow"),
        }
        return Candidate(kind, first, last, score, attributes)


Rule = Callable[[LinearDetector, Case], list[Candidate] | None]

# The decision table, in order: the first row that applies decides the run.
RULES: tuple[tuple[str, Rule], ...] = (
    ("too_short", LinearDetector.too_short),
    ("start", LinearDetector.start),
    ("held_start", LinearDetector.held_start),
    ("stop_from_track_start", LinearDetector.stop_from_track_start),
    ("inferred_too_short", LinearDetector.inferred_too_short),
    ("stop", LinearDetector.stop),
    ("held_stop", LinearDetector.held_stop),
    ("slow_end", LinearDetector.slow_end),
)
