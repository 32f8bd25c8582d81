# The CDnet 2014 highway clip end to end, with its hand calibration (configs/cameras/).
# A straight two-lane road: speeds should be freeway speeds, and there should be no turns.
#   traffic3d run configs/cdnet-highway.yaml
source: {kind: video, path: ../../shared/data/videos/cdnet2014_highway.avi}
detector:
  plugin: bgsub
  # a history of 3000 frames keeps a stopped vehicle in sight for seconds, not one (plugins/bgsub.py)
  bgsub: {scale: 1.0, min_area_px: 120, warmup_frames: 60, history: 3000}
tracker:
  plugin: deepsort
projector:
  plugin: ground
  # far up the road a pixel is metres: leave out points known no better than to 1 m, and
  # measure speed over a 1 s baseline of positions (a jittering box edge is metres a frame there)
  ground: {camera: cameras/cdnet-highway.yaml, velocity: positions, velocity_window_s: 1.0, max_range_m: 150, max_position_sigma_m: 1.0}
events:
  plugins: [kinematic, collision, stationary]
  kinematic: {preset: video}   # see core/kinematics/presets.py
  stationary: {min_duration_s: 3.0}   # at rest 3 s on a motorway lane is not traffic (as configs/roadtrack.yaml)
output: {dir: ../runs/cdnet-highway}
