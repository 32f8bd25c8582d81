"""The operator's page: `traffic3d serve`, the web app over a run, its alerts."""
