"""Named sets of the kinematic plugin's method switches (`events.kinematic.preset`), written
once here: a run's own keys override its preset's. The paper's eleven physical parameters are
not in any preset; they keep their defaults unless a config sets them.

* `paper`: the paper's literal measures, every extension off (the defaults).
* `extended`: the measures that hold on any tracks (see `core/kinematics/rules/`).
* `meva-annotations`: `extended` plus what hand-annotated tracks need, which begin and end with
  the activity and come from boxes interpolated between key frames.
* `video`: `extended` plus what a real detector and tracker need: tracks cut where their motion
  is no vehicle's, badly known first and last speeds kept from counting as motion, and no turn
  measured from a track's first heading.
"""

from typing import Any

EXTENDED: dict[str, Any] = {
    "velocity_span_min_s": 0.5,  # near the camera positions are good to centimetres
    "velocity_span_max_s": 3.0,  # far away a pixel is over a metre: average up to 3 s
    "full_windows": False,  # a track's first and last moments are evidence too
    "turn_angle": "settled",  # measure a turn between the headings before and after it
    "end_speeds": "settled",  # rest and motion read over a second around the run
    "border_gap_s": 0.5,  # a turn or a braking does not pause for less than half a second
    "turn_radius_min_m": 3.0,  # no road vehicle turns on a circle tighter than 3 m at its centre
    "lateral_accel_max_mps2": 8.0,  # 0.8 g is beyond the grip of road tyres
    "track_ends": "evidence",  # vehicles do not appear or vanish at speed
}

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "extended": EXTENDED,
    "meva-annotations": {
        **EXTENDED,
        "cut_turns": True,  # annotated tracks begin and end with the activity, not with the turn
        "cut_u_turn_min_deg": 90,  # a junction turn is over by 90 degrees: past it, it may be going round
        "gentle_starts_stops": True,  # car parks: pulling away at 0.3 m/s^2 is still a start
        "slow_ends": True,  # MEVA: starts "from stopped or a slow velocity", stops "even if the car never completely stops"
    },
    "video": {
        **EXTENDED,
        "split_on_artefacts": True,  # an identity handed to another object is no vehicle's motion
        "speed_sigma_max_mps": 0.5,  # a speed known worse than rest's bound tells nothing of rest
        "turn_start_seen": True,  # a track's first heading is no heading to measure a turn from
    },
}
