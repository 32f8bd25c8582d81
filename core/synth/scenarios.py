"""The scripted scenes of the synthetic world, and their true events.

The world is a four-way intersection at the origin: a road along x and a road along y, two
3.5 m lanes each (driving on the right). A scenario is a set of vehicles with trajectories and
the events they perform, with times. `intersection` holds every other scenario, one after
another; `traffic` is two minutes of busy straight traffic through the junction, with no event;
`signal_queue` is a signal's queues, each queued vehicle stopping at the red and starting at green.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from traffic3d.core.actev.names import COLLISION, STARTS, STOPS, TURNS_LEFT, TURNS_RIGHT, U_TURN
from traffic3d.core.geometry.polygons import box_footprint, polygon_distance
from traffic3d.core.synth.trajectory import Script, Trajectory

LANE_M = 3.5
FPS = 30.0
CAR = (4.5, 1.8, 1.5)
VAN = (5.5, 2.1, 2.3)
COLOURS = [
    (40, 40, 200),
    (200, 80, 30),
    (40, 160, 40),
    (30, 180, 220),
    (160, 40, 160),
    (200, 200, 200),
    (60, 60, 60),
]


@dataclass
class Vehicle:
    """One vehicle of a synthetic scene: its track id, trajectory, size and colour."""

    track_id: int
    trajectory: Trajectory
    size_m: tuple[float, float, float] = CAR  # length, width, height
    colour: tuple[int, int, int] = (40, 40, 200)

    def footprint(self, i: int) -> np.ndarray:
        """The vehicle's footprint corners at trajectory sample `i`."""
        tr = self.trajectory
        return box_footprint(np.array([tr.x[i], tr.y[i]]), tr.heading[i], self.size_m[0], self.size_m[1])


@dataclass
class TrueEvent:
    """An event a synthetic scene scripts: its type, vehicles and time span."""

    event_type: str
    track_ids: list[int]
    start_s: float
    end_s: float


@dataclass
class Scene:
    """A synthetic scene: its vehicles and the events they make."""

    name: str
    vehicles: list[Vehicle] = field(default_factory=list)
    events: list[TrueEvent] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        """How long the scene runs: its last vehicle's last moment, and a second more."""
        return max(v.trajectory.t[-1] for v in self.vehicles) + 1.0


def _vehicle(scene: Scene, script: Script, size=CAR) -> Vehicle:
    v = Vehicle(
        len(scene.vehicles) + 1, script.trajectory(), size, COLOURS[len(scene.vehicles) % len(COLOURS)]
    )
    scene.vehicles.append(v)
    return v


def straight(t0: float = 0.0) -> Scene:
    """Two cars side by side in adjacent lanes and one the other way: no event."""
    scene = Scene("straight")
    _vehicle(scene, Script(-45, -LANE_M * 1.5, 0, 10, start_s=t0).straight(9))
    _vehicle(scene, Script(-45, -LANE_M * 0.5, 0, 10, start_s=t0).straight(9))
    _vehicle(scene, Script(45, LANE_M * 0.5, 180, 9, start_s=t0).straight(9), VAN)
    return scene


def _one_vehicle(name: str, script: Script, event_type: str) -> Scene:
    """A scene of one vehicle whose event runs from its script's "in" mark to its "out" mark."""
    scene = Scene(name)
    v = _vehicle(scene, script)
    scene.events.append(TrueEvent(event_type, [v.track_id], script.time_of("in"), script.time_of("out")))
    return scene


def left_turn(t0: float = 0.0) -> Scene:
    """One car turning left at the junction, starting at `t0` seconds."""
    script = Script(-40, -LANE_M / 2, 0, 6, start_s=t0).straight(5.5).mark("in").arc(LANE_M / 2 + 6, 90)
    return _one_vehicle("left_turn", script.mark("out").straight(4), TURNS_LEFT)


def right_turn(t0: float = 0.0) -> Scene:
    """One car turning right at the junction, starting at `t0` seconds."""
    script = Script(-40, -LANE_M / 2, 0, 5, start_s=t0).straight(6.8).mark("in").arc(5.0, -90)
    return _one_vehicle("right_turn", script.mark("out").straight(4), TURNS_RIGHT)


def u_turn(t0: float = 0.0) -> Scene:
    """One car making a U-turn at the junction, starting at `t0` seconds."""
    # from one outer lane round to the opposite outer lane: a 5.25 m radius, about the tightest a
    # car can drive (kerb-to-kerb turning circles are 10-11 m across)
    script = Script(-30, -LANE_M * 1.5, 0, 4.0, start_s=t0).straight(6).mark("in").arc(LANE_M * 1.5, 180)
    return _one_vehicle("u_turn", script.mark("out").straight(5), U_TURN)


def stop(t0: float = 0.0) -> Scene:
    """One car braking to rest and waiting, starting at `t0` seconds."""
    script = Script(-40, -LANE_M / 2, 0, 10, start_s=t0).straight(2.0).mark("in").change_speed(0, 3.0)
    return _one_vehicle("stop", script.mark("out").wait(3), STOPS)


def start(t0: float = 0.0) -> Scene:
    """One car waiting at rest, then pulling away, starting at `t0` seconds."""
    script = Script(-12, -LANE_M / 2, 0, 0, start_s=t0).wait(3).mark("in").change_speed(10, 2.5)
    return _one_vehicle("start", script.mark("out").straight(3), STARTS)


def _contact_frame(a: Vehicle, b: Vehicle) -> int | None:
    n = min(len(a.trajectory.t), len(b.trajectory.t))
    for i in range(n):
        if polygon_distance(a.footprint(i), b.footprint(i)) == 0.0:
            return i
    return None


def _halt_after(v: Vehicle, frame: int, decel: float = 5.0, rest_s: float = 2.0) -> None:
    """Cut a trajectory at a frame and bring the vehicle to rest there (after an impact)."""
    tr = v.trajectory
    s = Script(
        float(tr.x[frame]),
        float(tr.y[frame]),
        math.degrees(tr.heading[frame]),
        float(tr.speed[frame]),
        start_s=float(tr.t[frame]),
    )
    rest = s.change_speed(0, decel).wait(rest_s).trajectory()
    v.trajectory = Trajectory(
        *(
            np.concatenate([getattr(tr, k)[:frame], getattr(rest, k)])
            for k in ("t", "x", "y", "heading", "speed")
        )
    )


def _collide(scene: Scene, a: Vehicle, b: Vehicle) -> None:
    """Find the first frame the footprints touch; both vehicles then brake to rest, which is a
    stop of its own for each that lasts a second or more (shorter is part of the impact)."""
    frame = _contact_frame(a, b)
    if frame is None:
        raise AssertionError(f"scenario {scene.name}: the vehicles never touch")
    contact_s = float(a.trajectory.t[frame])
    for v in (a, b):
        _halt_after(v, frame)
        rest = int(np.argmax(v.trajectory.speed[frame:] == 0)) + frame
        if v.trajectory.t[rest] - contact_s >= 1.0:
            scene.events.append(TrueEvent(STOPS, [v.track_id], contact_s, float(v.trajectory.t[rest])))
    # the pre-crash phase: the 2 s before contact, when a time to collision under 2 s is critical
    scene.events.append(
        TrueEvent(COLLISION, [a.track_id, b.track_id], max(contact_s - 2.0, a.trajectory.t[0]), contact_s)
    )


def rear_end(t0: float = 0.0) -> Scene:
    """A car running into the back of a slower one ahead in its lane; both brake to rest after the impact, and
    each rest reached a second or more after it is a stop of its own."""
    scene = Scene("rear_end")
    leader = _vehicle(scene, Script(10, -LANE_M / 2, 0, 3, start_s=t0).straight(10))
    follower = _vehicle(scene, Script(-12, -LANE_M / 2, 0, 11, start_s=t0).straight(10))
    _collide(scene, leader, follower)
    return scene


def _crossing(name: str, delay_s: float) -> Scene:
    scene = Scene(name)
    a = _vehicle(scene, Script(-40, -LANE_M / 2, 0, 10, start_s=0).straight(8))
    # B drives north on the y road; it reaches the crossing point as A does, or delay_s later
    arrive = 40 / 10 + delay_s
    b_start_y = -10 * arrive - 1.2
    b = _vehicle(scene, Script(LANE_M / 2, b_start_y, 90, 10, start_s=0).straight(8))
    if delay_s == 0:
        _collide(scene, a, b)
    return scene


def t_bone(t0: float = 0.0) -> Scene:
    """A car driving into the side of another crossing its path; both brake to rest after the impact, and each
    rest reached a second or more after it is a stop of its own."""
    return _shift(_crossing("t_bone", 0.0), t0)


def near_miss(t0: float = 0.0) -> Scene:
    """B crosses 1.2 s after A: the paths cross, the vehicles never come within 8 m."""
    return _shift(_crossing("near_miss", 1.2), t0)


def _shift(scene: Scene, t0: float) -> Scene:
    for v in scene.vehicles:
        v.trajectory.t = v.trajectory.t + t0
    for e in scene.events:
        e.start_s += t0
        e.end_s += t0
    return scene


SINGLE = {
    "straight": straight,
    "left_turn": left_turn,
    "right_turn": right_turn,
    "u_turn": u_turn,
    "stop": stop,
    "start": start,
    "rear_end": rear_end,
    "t_bone": t_bone,
    "near_miss": near_miss,
}


def intersection() -> Scene:
    """Every scenario, one after another, 1.5 s apart."""
    scene = Scene("intersection")
    t0 = 0.0
    for build in SINGLE.values():
        part = _shift(build(), t0)
        offset = len(scene.vehicles)
        for v in part.vehicles:
            v.track_id += offset
            scene.vehicles.append(v)
        for e in part.events:
            e.track_ids = [i + offset for i in e.track_ids]
            scene.events.append(e)
        t0 = max(v.trajectory.t[-1] for v in part.vehicles) - 1.0
    return scene


# each road's lanes: (a point on the lane's centre line 70 m before the junction, heading in
# degrees); driving on the right, two lanes each way
TRAFFIC_LANES = {
    "x": [
        (-70.0, -LANE_M / 2, 0.0),
        (-70.0, -1.5 * LANE_M, 0.0),
        (70.0, LANE_M / 2, 180.0),
        (70.0, 1.5 * LANE_M, 180.0),
    ],
    "y": [
        (LANE_M / 2, -70.0, 90.0),
        (1.5 * LANE_M, -70.0, 90.0),
        (-LANE_M / 2, 70.0, 270.0),
        (-1.5 * LANE_M, 70.0, 270.0),
    ],
}
TRAFFIC_PHASE_S = 20.0  # each road's green, in turn
TRAFFIC_ENTRY_S = 8.0  # vehicles enter while the phase is this young, so each clears the junction in it


def traffic(t0: float = 0.0, cycles: int = 3, seed: int = 0) -> Scene:
    """Straight traffic through the junction, as a signal lets it: each road's four lanes in
    turn for TRAFFIC_PHASE_S, vehicles 2-4 s apart (one speed a lane and phase, 9-12 m/s, so that
    none catches up with the one ahead; one vehicle in five a van), `cycles` times. No event:
    what a camera over a busy junction sees most of the day, to calibrate from and to raise no
    alarm on."""
    rng = np.random.default_rng(seed)
    scene = Scene("traffic")
    for phase in range(2 * cycles):
        _through(scene, rng, TRAFFIC_LANES["xy"[phase % 2]], t0 + phase * TRAFFIC_PHASE_S)
    return scene


def _through(scene: Scene, rng: np.random.Generator, lanes, start_s: float) -> None:
    """Vehicles driving straight through on `lanes` ((x, y, heading) 70 m out), entering
    2-4 s apart over the phase's first TRAFFIC_ENTRY_S, one speed a lane."""
    for lane in lanes:
        _stream(scene, rng, lane, start_s, start_s + TRAFFIC_ENTRY_S, gap_s=(2.0, 4.0))


def _stream(
    scene: Scene, rng: np.random.Generator, lane, start_s: float, end_s: float, gap_s=(3.0, 5.0)
) -> None:
    """Straight traffic on one lane ((x, y, heading) 70 m out) entering from `start_s` to `end_s`:
    one speed (9-12 m/s, so that none catches up with the one ahead), vehicles `gap_s` apart, one
    in five a van."""
    x, y, heading = lane
    speed = float(rng.uniform(9.0, 12.0))
    entry = start_s + float(rng.uniform(0.0, 2.0))
    while entry < end_s:
        size = VAN if rng.random() < 0.2 else CAR
        _vehicle(scene, Script(x, y, heading, speed, start_s=entry).straight(140.0 / speed), size)
        entry += float(rng.uniform(*gap_s))


QUEUE_STOP_LINE_M = 8.5  # where the westbound arm's first vehicle stops its front (the paint at 8 m)
QUEUE_SPEED_MPS = 10.0
QUEUE_DECEL_MPS2 = 2.5  # a comfortable stop from 36 km/h: 4 s, 20 m
QUEUE_ACCEL_MPS2 = 2.0
QUEUE_GAP_M = 2.0  # bumper to bumper at rest
QUEUE_WAVE_S = 1.5  # each vehicle pulls away this long after the one ahead (the start-up wave)


def signal_queue(t0: float = 0.0, cycles: int = 2, seed: int = 1) -> Scene:
    """A signal's queue, `cycles` times: while the x road is red (TRAFFIC_PHASE_S), the y road's
    four lanes drive through, and vehicles arriving on the x road's westbound arm at 36 km/h
    brake to rest one behind the other at its stop line; at green they pull away in turn, 1.5 s
    apart, while the eastbound arm drives through. Each queued vehicle makes a stop and a start,
    the commonest events at a junction, close behind and beside one another."""
    rng = np.random.default_rng(seed)
    scene = Scene("signal_queue")
    for cycle in range(cycles):
        red = t0 + 2 * cycle * TRAFFIC_PHASE_S
        green = red + TRAFFIC_PHASE_S
        _through(scene, rng, TRAFFIC_LANES["y"], red)
        _through(scene, rng, TRAFFIC_LANES["x"][:2], green)
        for lane_y in (LANE_M / 2, 1.5 * LANE_M):
            _queue(scene, rng, lane_y, red, green)
    return scene


def _queue(scene: Scene, rng: np.random.Generator, lane_y: float, red: float, green: float) -> None:
    """The vehicles that reach the westbound stop line in lane `lane_y` during the red, each
    stopping behind the one before and pulling away a start-up wave after it."""
    v, a_stop, a_go = QUEUE_SPEED_MPS, QUEUE_DECEL_MPS2, QUEUE_ACCEL_MPS2
    front = QUEUE_STOP_LINE_M  # where the next vehicle's front stops
    arrival = red + float(rng.uniform(0.0, 2.0))
    place = 0
    while arrival < green - 6.0:
        size = VAN if rng.random() < 0.2 else CAR
        rest_x = front + size[0] / 2
        brake_x = rest_x + v * v / (2 * a_stop)
        if brake_x > 65.0:
            return  # the queue has grown back to where vehicles come into the scene
        script = Script(70.0, lane_y, 180.0, v, start_s=arrival).straight((70.0 - brake_x) / v)
        script.mark("in").change_speed(0.0, a_stop).mark("out")
        rest_s = green + QUEUE_WAVE_S * (place + 1) - script.time_of("out")
        script.wait(rest_s).mark("go").change_speed(v, a_go).mark("away").straight((rest_x + 70.0) / v)
        vehicle = _vehicle(scene, script, size)
        scene.events.append(TrueEvent(STOPS, [vehicle.track_id], script.time_of("in"), script.time_of("out")))
        scene.events.append(
            TrueEvent(STARTS, [vehicle.track_id], script.time_of("go"), script.time_of("away"))
        )
        front = rest_x + size[0] / 2 + QUEUE_GAP_M
        place += 1
        arrival += float(rng.uniform(2.5, 4.0))


RIGHT_LANE_Y = (
    -1.5 * LANE_M
)  # the eastbound arm's right-hand lane; its left-hand (overtaking) lane is -LANE_M / 2
ROAD_IN_X, ROAD_OUT_X = -70.0, 70.0  # where the eastbound traffic comes into the scene and leaves it
LANE_CHANGE_S = 3.0  # an unhurried lane change (3.5 m sideways at a peak of 5 degrees a second or less)
PULL_OUT_GAP_M = (
    20.0  # bumper to bumper when an overtaker pulls out: 2.7-3.6 s from contact at its closing speed
)
PULL_IN_GAP_M = 8.0  # and ahead of the overtaken vehicle's front when it pulls back in (opening)
BREAKDOWN_REST_S = 30.0
BREAKDOWN_PASS_M = 40.0  # the traffic behind a broken-down car pulls out this far behind it
OVERTAKES_S = (0.0, 12.0, 24.0, 36.0, 96.0, 108.0)  # when each overtaken vehicle comes in
BREAKDOWN_S = 48.0


def lane_changes(t0: float = 0.0, seed: int = 2) -> Scene:
    """Two minutes of the x road with no event but one car's stop and start. Eastbound, vans at
    23-27 km/h in the right-hand lane are overtaken by faster vehicles at 47-50 km/h, each pulling
    out into the left-hand lane 20 m behind, passing and pulling back in 8 m ahead; in the middle
    minute a car breaks down in the right-hand lane beyond the junction (a stop, 30 s at rest, a
    start), and the traffic behind it pulls out 40 m short of it and passes. Westbound, steady
    traffic in both lanes. Vehicles drawing level in neighbouring lanes, and lanes changed in
    front of and beside others, are what a road carries all day, and no conflict."""
    rng = np.random.default_rng(seed)
    scene = Scene("lane_changes")
    for start in OVERTAKES_S:
        _overtake(scene, rng, t0 + start)
    _breakdown(scene, rng, t0 + BREAKDOWN_S)
    for x, y, heading in TRAFFIC_LANES["x"][2:]:
        _stream(scene, rng, (x, y, heading), t0, t0 + OVERTAKES_S[-1])
    return scene


def _overtake(scene: Scene, rng: np.random.Generator, start_s: float) -> None:
    """A van in the right-hand lane and a faster vehicle coming up behind it that overtakes it."""
    slow_mps, fast_mps = float(rng.uniform(6.5, 7.5)), float(rng.uniform(13.0, 14.0))
    size = VAN if rng.random() < 0.2 else CAR
    lengths_m = (VAN[0] + size[0]) / 2  # from centre to centre, bumper to bumper
    _vehicle(
        scene, Script(ROAD_IN_X, RIGHT_LANE_Y, 0.0, slow_mps, start_s=start_s).straight(140.0 / slow_mps), VAN
    )
    closing_mps = fast_mps - slow_mps
    in_gap_m = PULL_OUT_GAP_M + 2.0  # bumper to bumper when the overtaker comes in
    script = Script(
        ROAD_IN_X, RIGHT_LANE_Y, 0.0, fast_mps, start_s=start_s + (in_gap_m + lengths_m) / slow_mps
    )
    script.straight((in_gap_m - PULL_OUT_GAP_M) / closing_mps).lane_change(LANE_M, LANE_CHANGE_S)
    passing_m = PULL_OUT_GAP_M + 2 * lengths_m + PULL_IN_GAP_M  # gained on the van from pulling out to in
    script.straight(max(passing_m / closing_mps - LANE_CHANGE_S, 0.0)).lane_change(-LANE_M, LANE_CHANGE_S)
    _vehicle(scene, script.straight(max(ROAD_OUT_X - script.x, 0.0) / fast_mps), size)


def _breakdown(scene: Scene, rng: np.random.Generator, start_s: float) -> None:
    """A car braking to rest in the right-hand lane 30 m beyond the junction, standing there for
    BREAKDOWN_REST_S and driving off; each vehicle that comes up behind it meanwhile pulls out
    BREAKDOWN_PASS_M short of it and passes in the left-hand lane."""
    speed_mps, decel_mps2 = 10.0, 2.5
    rest_x = 30.0 - CAR[0] / 2
    brake_x = rest_x - speed_mps**2 / (2 * decel_mps2)
    script = Script(ROAD_IN_X, RIGHT_LANE_Y, 0.0, speed_mps, start_s=start_s)
    script.straight((brake_x - ROAD_IN_X) / speed_mps).mark("in").change_speed(0.0, decel_mps2).mark("out")
    script.wait(BREAKDOWN_REST_S).mark("go").change_speed(speed_mps, 2.0).mark("away")
    car = _vehicle(scene, script.straight((ROAD_OUT_X - script.x) / speed_mps))
    scene.events.append(TrueEvent(STOPS, [car.track_id], script.time_of("in"), script.time_of("out")))
    scene.events.append(TrueEvent(STARTS, [car.track_id], script.time_of("go"), script.time_of("away")))
    pass_mps = 11.0
    pull_out_x = rest_x - CAR[0] - BREAKDOWN_PASS_M
    to_pull_out_s = (pull_out_x - ROAD_IN_X) / pass_mps
    entry = script.time_of("out") - to_pull_out_s + float(rng.uniform(0.5, 2.0))
    while entry + to_pull_out_s < script.time_of("go") - LANE_CHANGE_S:
        passing = Script(ROAD_IN_X, RIGHT_LANE_Y, 0.0, pass_mps, start_s=entry).straight(to_pull_out_s)
        passing.lane_change(LANE_M, LANE_CHANGE_S)
        _vehicle(scene, passing.straight((ROAD_OUT_X - passing.x) / pass_mps))
        entry += float(rng.uniform(4.0, 6.0))


JUNCTION_EDGE_M = 2 * LANE_M  # each road's kerb, and so the junction's edge, 7 m from its centre line
TURN_PHASE_S = 14.0  # each approach's green in turn (split phasing: one approach moves at a time)
TURN_ENTRY_S = 6.0  # vehicles come in while the phase is this young, so each clears the junction in it
APPROACH_MPS = 10.0
LEFT_TURN_MPS, RIGHT_TURN_MPS = 5.5, 4.0  # 3.5 and 3.0 m/s^2 on their arcs: ordinary driving
TURN_DECEL_MPS2 = TURN_ACCEL_MPS2 = 1.5


def turning_traffic(t0: float = 0.0, cycles: int = 2, seed: int = 3) -> Scene:
    """Each of the four approaches gets its green in turn for TURN_PHASE_S (split phasing), `cycles`
    times: its inner lane turns left into the crossing road's inner lane (an 8.75 m arc at
    20 km/h), its outer lane turns right into it too in the first cycle (5.25 m at 14 km/h) and
    drives straight through in the next; turning vehicles slow from 36 km/h before the arc and
    speed up after it; vehicles 2.5-3.5 s apart, one profile a lane, so none gains on the one
    ahead. Every turn is an event; the slowing for it is none (no rest), nor are the vehicles
    following each other through the junction, one turning as the next approaches."""
    rng = np.random.default_rng(seed)
    scene = Scene("turning_traffic")
    phase = 0
    for cycle in range(cycles):
        for heading in (0.0, 180.0, 90.0, 270.0):
            start_s = t0 + phase * TURN_PHASE_S
            _approach(scene, rng, heading, start_s, outer="right" if cycle % 2 == 0 else "through")
            phase += 1
    return scene


def _approach(scene: Scene, rng: np.random.Generator, heading_deg: float, start_s: float, outer: str) -> None:
    """One approach's green: vehicles 70 m out on its inner lane turning left, on its outer lane
    turning right or going through (`outer`), entering over the phase's first TURN_ENTRY_S."""
    for lane_m, movement in ((LANE_M / 2, "left"), (1.5 * LANE_M, outer)):
        entry = start_s + float(rng.uniform(0.0, 1.5))
        while entry < start_s + TURN_ENTRY_S:
            script = _movement(heading_deg, lane_m, movement, entry)
            vehicle = _vehicle(scene, script, VAN if rng.random() < 0.2 else CAR)
            if movement != "through":
                kind = TURNS_LEFT if movement == "left" else TURNS_RIGHT
                scene.events.append(
                    TrueEvent(kind, [vehicle.track_id], script.time_of("in"), script.time_of("out"))
                )
            entry += float(rng.uniform(2.5, 3.5))


def _movement(heading_deg: float, lane_m: float, movement: str, start_s: float) -> Script:
    """A vehicle of the approach heading `heading_deg` (0: eastbound), `lane_m` right of the
    road's centre line, from 70 m out through the junction: straight on at APPROACH_MPS, or
    slowing to its turn's speed to reach the junction's edge at it, turning on the arc that
    ends in the crossing road's inner lane, and speeding up again, out to 70 m beyond."""
    h = math.radians(heading_deg)
    forward, right = np.array([math.cos(h), math.sin(h)]), np.array([math.sin(h), -math.cos(h)])
    x, y = -70.0 * forward + lane_m * right
    script = Script(float(x), float(y), heading_deg, APPROACH_MPS, start_s=start_s)
    if movement == "through":
        return script.straight(140.0 / APPROACH_MPS)
    speed = LEFT_TURN_MPS if movement == "left" else RIGHT_TURN_MPS
    braking_m = (APPROACH_MPS**2 - speed**2) / (2 * TURN_DECEL_MPS2)
    script.straight((70.0 - JUNCTION_EDGE_M - braking_m) / APPROACH_MPS).change_speed(speed, TURN_DECEL_MPS2)
    # the arc from the lane at the junction's edge to the crossing road's inner lane: a left turn
    # crosses to LANE_M / 2 beyond the centre line, a right turn to LANE_M / 2 short of it
    radius = JUNCTION_EDGE_M + (LANE_M / 2 if movement == "left" else -LANE_M / 2)
    script.mark("in").arc(radius, 90.0 if movement == "left" else -90.0).mark("out")
    script.change_speed(APPROACH_MPS, TURN_ACCEL_MPS2)
    return script.straight(max(70.0 - abs(_along(script, heading_deg, movement)), 0.0) / APPROACH_MPS)


def _along(script: Script, heading_deg: float, movement: str) -> float:
    """How far the vehicle now is from the junction's centre along the road it turned into."""
    h = math.radians(heading_deg + (90.0 if movement == "left" else -90.0))
    return script.x * math.cos(h) + script.y * math.sin(h)


SCENARIOS = {
    **SINGLE,
    "intersection": intersection,
    "traffic": traffic,
    "signal_queue": signal_queue,
    "lane_changes": lane_changes,
    "turning_traffic": turning_traffic,
}
