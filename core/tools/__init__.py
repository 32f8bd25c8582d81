"""Command-line tools that are not runs: calibration."""
