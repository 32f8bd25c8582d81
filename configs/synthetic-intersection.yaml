# The full chain on the synthetic world's intersection (made by `traffic3d synth` or `traffic3d demo`):
# background subtraction, Deep SORT, the ground projector with 3D boxes, kinematic events, collisions.
source: {kind: video, path: ../runs/synth-intersection/video.mp4}
detector:
  plugin: bgsub
  # a history of 100 s: a stopped vehicle stays foreground for a tenth to a quarter of it
  bgsub: {scale: 0.5, min_area_px: 400, warmup_frames: 30, history: 3000}
tracker:
  plugin: deepsort
  deepsort: {n_init: 3, max_age: 15}
projector:
  plugin: ground
  ground: {camera: ../runs/synth-intersection/camera.yaml, velocity: tracker}
events:
  plugins: [kinematic, collision]
  kinematic: {preset: video}   # see core/kinematics/presets.py
output: {dir: ../runs/intersection, batch_frames: 30}
