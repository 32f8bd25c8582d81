"""Ground-plane kinematics of a track: velocity from positions, speed and unwrapped heading,
and least-squares slopes over sliding windows (acceleration and angular rate), computed
incrementally so a stream needs memory bounded by the windows."""
