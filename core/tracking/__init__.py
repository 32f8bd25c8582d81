"""What the trackers share: a constant-velocity Kalman filter on boxes, IoU, assignment, and
the track lifecycle."""
