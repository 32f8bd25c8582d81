"""The vehicle activity names of MEVA/ActEV, and the older aliases that map onto them."""

TURNS_LEFT = "vehicle_turns_left"
TURNS_RIGHT = "vehicle_turns_right"
U_TURN = "vehicle_makes_u_turn"
STARTS = "vehicle_starts"
STOPS = "vehicle_stops"
REVERSES = "vehicle_reverses"
COLLISION = "vehicle_collision"  # ours: MEVA has no collision activity
NEAR_MISS = "vehicle_near_miss"  # ours: a predicted conflict, warned before contact
STATIONARY = "vehicle_stationary"  # ours: a vehicle at rest on the carriageway
STATIONARY_VEHICLE = "vehicle_track_id"
"""A stationary event's attribute naming the stopped vehicle: the track under which it was first
seen at rest, kept across the tracks it is broken into."""

TARGET_ACTIVITIES = (TURNS_LEFT, TURNS_RIGHT, U_TURN, STARTS, STOPS)
"""The five vehicle activities the kinematic rules decide and the MEVA benchmark scores."""

MOTION_ACTIVITIES = (*TARGET_ACTIVITIES, REVERSES)
"""Activities during which a vehicle moves on purpose."""

ALIASES = {
    "vehicle_turning_left": TURNS_LEFT,
    "vehicle_turning_right": TURNS_RIGHT,
    "vehicle_u_turn": U_TURN,
    "vehicle_starting": STARTS,
    "vehicle_stopping": STOPS,
    "vehicle_reversing": REVERSES,
}


def canonical(name: str) -> str:
    """The current ActEV name of an activity (older aliases mapped, others unchanged)."""
    return ALIASES.get(name, name)
