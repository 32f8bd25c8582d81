# The full chain on the synthetic world's intersection (made by `traffic3d synth` or `traffic3d demo`):
# background subtraction, Deep SORT, the ground projector with 3D boxes, kinematic events, collisions.
source: {kind: video, path: ../runs/synth-intersection/video.mp4}
detector:
  plugin: bgsub
  bgsub: {scale: 0.5, min_area_px: 400, warmup_frames: 30, history: 300}
tracker:
  plugin: deepsort
  deepsort: {n_init: 3, max_age: 15}
projector:
  plugin: ground
  ground: {camera: ../runs/synth-intersection/camera.yaml, velocity: tracker}
events:
  plugins: [kinematic, collision]
  kinematic:
    full_windows: false
    turn_angle: settled
    end_speeds: settled
    border_gap_s: 0.5
    turn_radius_min_m: 3.0
    lateral_accel_max_mps2: 8.0
    split_on_artefacts: true      # a jump or an acceleration no vehicle has cuts the track (an identity handed over)
    speed_sigma_max_mps: 0.5      # a track's first and last speeds known worse than this are no motion
    track_ends: evidence
    velocity_span_min_s: 0.5
    velocity_span_max_s: 3.0
output: {dir: ../runs/intersection, batch_frames: 30}
