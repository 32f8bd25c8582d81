"""Cameras from what a user can label or a run can see: lines, known distances, traffic."""
