"""Border runs, the unit both models of the paper are decided on (DESIGN.md §3).

A run is a stretch of samples where a model's border condition holds; it carries whether its
trigger held somewhere inside it, and the samples just before and after it (for the settled
measures). It closes when the border fails for longer than `gap_s` (0 in the paper) or the track
ends, and is handed over once the context after it (`settle_s`) is known.
"""

from collections import deque
from dataclasses import dataclass

from traffic3d.core.kinematics.track import Sample


@dataclass(frozen=True)
class Candidate:
    """An event one model decided on one track: what it is, its frames, score and measures."""

    event_type: str
    start_frame: int
    end_frame: int
    score: float
    attributes: dict[str, float]


@dataclass
class Run:
    """A run of samples past a trigger and within a border: where it started, its last sample, whether it
    reached the trigger, the settled samples around it, and its sign."""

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


class RunDetector:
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
        self.run: Run | None = None
        self.pending: list[Run] = []

    def push(self, sample: Sample, sign: int, trigger: bool) -> list[Run]:
        """`sign`: +1 or -1 where the border holds with that sign, 0 where it fails."""
        done: list[Run] = []
        t = sample.t
        oldest = t - self.settle_s
        if self.pending:
            still: list[Run] = []
            for waiting in self.pending:
                waiting.after.append(sample)
                (done if waiting.last.t <= oldest else still).append(waiting)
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
                self.run = Run(sample, sample, trigger, before, [], sign, at_track_start=not history)
            else:
                run.last = sample
                run.triggered |= trigger
        history.append(sample)
        while history[0].t < oldest:
            history.popleft()
        return done

    def _close(self, run: Run, sample: Sample, done: list[Run]) -> None:
        self.run = None
        if run.triggered or self.untriggered:
            if self.needs_after:
                run.after = [sample]
                self.pending.append(run)
            else:
                done.append(run)

    def abandon(self) -> list[Run]:
        """The track's kinematics are cut here: the open run is dropped (it spans the cut), the
        closed ones are handed over with the context they have."""
        done = list(self.pending)
        self.pending, self.run = [], None
        return done

    def finish(self) -> list[Run]:
        """The track ended: the runs waiting for their settled samples, and the open run (marked as cut by
        the track's end)."""
        done = list(self.pending)
        if self.run is not None and (self.run.triggered or self.untriggered):
            self.run.at_track_end = True
            done.append(self.run)
        self.pending, self.run = [], None
        return done
