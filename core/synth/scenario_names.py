"""The names of the synthetic world's scenarios (`scenarios.py`'s SCENARIOS), for the help of
`traffic3d synth` and `traffic3d demo` without importing the world itself."""

SCENARIO_NAMES = (
    "straight",
    "left_turn",
    "right_turn",
    "u_turn",
    "stop",
    "start",
    "rear_end",
    "t_bone",
    "near_miss",
    "intersection",
    "traffic",
    "signal_queue",
    "lane_changes",
    "turning_traffic",
)
SCENARIO_HELP = (
    ", ".join(SCENARIO_NAMES[:-4]) + ", traffic (two minutes of busy straight traffic, no event), "
    "signal_queue (queues stopping at a red light and starting at green), "
    "lane_changes (overtaking, and traffic passing a broken-down car), "
    "turning_traffic (each approach's lefts, rights and through traffic in turn)"
)
