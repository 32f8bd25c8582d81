# The spine's demo: a synthetic pattern through the test plugins of tests/plugins.
# Runs with no network, no weights and no data:  traffic3d run configs/spine-demo.yaml
source:
  kind: synthetic
  frames: 300
  width_px: 320
  height_px: 240
  objects: 3
detector:
  plugin: ../tests/plugins/bright_blobs.py
tracker:
  plugin: ../tests/plugins/nearest_tracker.py
  nearest: {radius_px: 30, confirm_frames: 2}
projector:
  plugin: ../tests/plugins/pixel_scale_projector.py
  pixel_scale: {metres_per_px: 0.1}
events:
  plugins: [../tests/plugins/dwell_events.py]
  dwell: {frames: 30}
output:
  dir: ../runs/spine-demo
  batch_frames: 32
