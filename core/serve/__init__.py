"""The operator's page: `traffic3d serve`, the web app over a run, its alerts; and the labelling
page of `traffic3d calibrate --label`."""
