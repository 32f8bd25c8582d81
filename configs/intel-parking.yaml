# The wet parking-lot clip end to end (a negative case): one lane seen almost straight down,
# about four cars passing in 30 s, most frames empty, reflections on the wet surface. Its
# calibration's scale comes from one car of known width (configs/cameras/). There should be no
# turns and no collisions.
#   traffic3d run configs/intel-parking.yaml
source: {kind: video, path: ../../shared/data/videos/intel_car-detection.mp4}
detector:
  plugin: bgsub
  bgsub: {scale: 0.5, min_area_px: 2000, warmup_frames: 25}   # a car is 15,000-30,000 px here
tracker:
  plugin: deepsort
projector:
  plugin: homography
  # seen from straight above, a box is the car's outline: its centre is on the road, not its bottom edge
  homography: {homography: cameras/intel-parking.yaml, box_point: centre, velocity: positions, velocity_window_s: 1.0}
events:
  plugins: [kinematic, collision]
  kinematic: {preset: video}   # see core/kinematics/presets.py
output: {dir: ../runs/intel-parking}
