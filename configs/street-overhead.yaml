# The overhead city-street clip end to end, with its four-point calibration (configs/cameras/:
# lane width and dash period taken as US standards, so speeds are as good as those).
# A straight street seen from the side, cars side by side in four lanes: there should be no
# turns and no collisions.
#   traffic3d run configs/street-overhead.yaml
source: {kind: video, path: ../../shared/data/videos/street_overhead_traffic.mp4}
detector:
  plugin: bgsub
  bgsub: {scale: 1.0, min_area_px: 400, warmup_frames: 50}   # a car is 3,000-10,000 px here
tracker:
  plugin: deepsort
projector:
  plugin: homography
  homography: {homography: cameras/street-overhead.yaml, velocity: positions, velocity_window_s: 1.0}
events:
  plugins: [kinematic, collision]
  kinematic: {preset: video}   # see core/kinematics/presets.py
output: {dir: ../runs/street-overhead}
