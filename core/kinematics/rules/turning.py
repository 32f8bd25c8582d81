"""The turning model of Yu et al.: left turns, right turns and U-turns of one track.

**The paper's model.** A sample *triggers* when the vehicle is under way (speed >=
`turn_speed_min_mps`) and its angular rate |a_theta| reaches `turn_rate_trigger_degps`; the *border* holds
while |a_theta| >= `turn_rate_border_degps`. A border run in which the trigger held is a candidate, and it
is *valid* when it lasted `turn_duration_min_s` and turned by more than `turn_angle_min_deg`: a left or
right turn by the sign of the angle, a U-turn past `turn_angle_max_deg`. Turns score by how close
they came to 90 degrees, U-turns by how close to 180. Runs go by |a_theta|: far away, heading
noise can flip the rate's sign inside one turn.

**Policies**, each with its own switch (off, the paper's behaviour, unless said):

* `turn_angle`, the turn's measure. `border` (the paper): v_theta(t_e) - v_theta(t_s), wrapped to
  (-180, 180]. `settled`: the mean heading over `settle_s` after the run minus the mean over
  `settle_s` before it, unwrapped. The border run covers only the sharp part of a turn, and a
  U-turn's 180 degrees wraps onto a small angle, so the paper's measure under-reads both.
* `drivable` (`turn_radius_min_m`, `lateral_accel_max_mps2`; 0: no limit): an angular rate that
  would put the vehicle on a circle tighter than `turn_radius_min_m`, or give it more lateral
  acceleration than tyres allow, is no turn but a tracking artefact (a swapped identity, a box
  that jumps, heading noise at walking pace). Such a sample cannot trigger a turn; it may
  continue one a drivable sample began. (The kinematic plugin's `split_on_artefacts` goes
  further and cuts the track's kinematics in two at it; see `core/kinematics/pieces.py`.)
* `turn_start_seen`: a turn must be seen to begin. A run already open at the track's first
  sample measures its angle from the track's first heading, the least known of all: a vehicle
  emerging at a side of the image, whose detector box falls short of the border and grows round
  it as it comes in (YOLOX on a city street: a car entering at the side read as a 39 degree left
  turn). Such a run is no turn. A turn under way when its track begins (a vehicle entering the
  view while turning, or found again mid-turn) is lost with it; `cut_turns` makes the opposite
  choice, for annotated tracks that begin with their activity, and the two cannot be combined.
* `cut_turns`: a run already open at the track's first sample or still open at its last turned
  at least as far as seen, so the valid condition |theta| > theta_min cannot refute it and its
  class is open upwards. Under theta_min it is a turn scored at half the paper's score (below
  every turn seen whole); past `cut_u_turn_min_deg` (a junction turn is over by 90 degrees) it
  is its class and also a U-turn scored at half the paper's. For annotated tracks, which begin
  and end with the activity (MEVA: a U-turn's annotation "begins when the vehicle has ceased
  linear motion").
"""

import math
from dataclasses import dataclass
from typing import Literal

from traffic3d.core.actev.names import TURNS_LEFT, TURNS_RIGHT, U_TURN
from traffic3d.core.kinematics.rules.runs import Candidate, Run, RunDetector
from traffic3d.core.kinematics.track import Sample


@dataclass(frozen=True)
class TurnParams:
    """The turning model's settings: the paper's trigger, border, speed, duration and angle limits, and the
    switches of its extensions."""

    # the paper's
    trigger_radps: float
    border_radps: float
    turn_speed_min_mps: float
    turn_duration_min_s: float
    turn_angle_min_deg: float
    turn_angle_max_deg: float
    # the policies'
    turn_angle: Literal["border", "settled"]
    settle_s: float
    border_gap_s: float
    turn_radius_min_m: float  # 0: no limit
    lateral_accel_max_mps2: float  # 0: no limit
    cut_turns: bool
    cut_u_turn_min_deg: float
    turn_start_seen: bool = False


def drivable(p: TurnParams, speed_mps: float, rate_radps: float) -> bool:
    """The `drivable` policy: whether a vehicle can turn this fast. Its path's radius v / w is no
    tighter than `turn_radius_min_m`, and its lateral acceleration v w no more than tyres allow."""
    if p.turn_radius_min_m and rate_radps * p.turn_radius_min_m > speed_mps:
        return False
    return not (p.lateral_accel_max_mps2 and speed_mps * rate_radps > p.lateral_accel_max_mps2)


def _mean_heading(samples: list[Sample]) -> float | None:
    values = [s.heading_rad for s in samples if s.heading_rad is not None]
    return sum(values) / len(values) if values else None


def turn_angle_deg(p: TurnParams, run: Run) -> float | None:
    """The `turn_angle` policy: the paper's angle over the border run, or between settled headings."""
    if p.turn_angle == "border":
        if run.start.heading_rad is None or run.last.heading_rad is None:
            return None
        return math.degrees(-math.remainder(-(run.last.heading_rad - run.start.heading_rad), math.tau))
    before = _mean_heading([*run.before, run.start])
    after = _mean_heading([run.last, *run.after])
    if before is None or after is None:
        return None
    return math.degrees(after - before)


class TurnDetector:
    """Left turns, right turns and U-turns of one track: runs of angular rate past the trigger within the
    border (the paper's model), classified by the heading change; fed sample by sample, it returns each event
    once it is decided."""

    def __init__(self, params: TurnParams):
        self.p = params
        self.runs = RunDetector(
            params.settle_s, params.border_gap_s, params.turn_angle == "settled", signed=False
        )

    def push(self, s: Sample) -> list[Candidate]:
        """Add the next sample; return the turns it decided."""
        p = self.p
        rate = abs(s.turn_rate_radps) if s.turn_rate_radps is not None else -1.0
        speed = s.speed_mps if s.speed_mps is not None else -1.0
        moving = speed >= p.turn_speed_min_mps
        border = 1 if moving and rate >= p.border_radps else 0
        trigger = moving and rate >= p.trigger_radps and drivable(p, speed, rate)
        closed = self.runs.push(s, border, trigger)
        return self._valid(closed) if closed else []

    def finish(self) -> list[Candidate]:
        """The track ended: the turns of the runs still open."""
        return self._valid(self.runs.finish())

    def cut(self) -> list[Candidate]:
        """The track's kinematics are cut here (`split_on_artefacts`): the open run is dropped."""
        return self._valid(self.runs.abandon())

    def _valid(self, runs: list[Run]) -> list[Candidate]:
        """The paper's valid condition and classes, with the `cut_turns` policy."""
        out = []
        p = self.p
        for run in runs:
            if p.turn_start_seen and run.at_track_start:
                continue
            duration = run.last.t - run.start.t
            angle = turn_angle_deg(p, run)
            if angle is None or duration < p.turn_duration_min_s:
                continue
            cut = p.cut_turns and (run.at_track_start or run.at_track_end)
            magnitude = abs(angle)
            if magnitude <= p.turn_angle_min_deg and not cut:
                continue
            attributes = {
                "turn_angle_deg": angle,
                "duration_s": duration,
                "inferred_from_track_end": float(cut),
            }
            if magnitude > p.turn_angle_max_deg:
                kind, score = U_TURN, min(magnitude / 180.0, 1.0)
            else:
                kind = TURNS_LEFT if angle > 0 else TURNS_RIGHT
                score = max(0.0, 1.0 - abs(magnitude - 90.0) / 90.0)
                if magnitude <= p.turn_angle_min_deg:
                    score *= 0.5  # cut_turns: may be a turn, ranked below every turn seen whole
            out.append(Candidate(kind, run.start.frame, run.last.frame, score, attributes))
            if cut and kind != U_TURN and magnitude >= p.cut_u_turn_min_deg:
                # cut_turns: past the end of an ordinary turn and still turning, it may be going round
                out.append(
                    Candidate(U_TURN, run.start.frame, run.last.frame, 0.5 * magnitude / 180.0, attributes)
                )
        return out
