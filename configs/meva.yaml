# The MEVA benchmark (`traffic3d bench meva`): how each clip's annotated vehicle tracks are run.
# The bench fills in per clip: the timeline source, the `none` detector, the `kpf_tracks`
# tracker and the camera file; everything else comes from `run` below. Nothing here is fitted
# to the DEV clips: every value is a physical quantity chosen by reasoning.

cameras:
  # Per-camera settings, by the camera name at the end of a clip's name.
  G639: {quarter_turns: 1}   # its annotations are on the video turned upright; its KRTD is for the sideways image

run:
  projector:
    plugin: ground
    ground:
      velocity: positions      # annotation tracks carry no image velocity
      velocity_window_s: 0.5
      max_range_m: 250         # beyond this a pixel of box noise is metres on the road
      pixel_sigma_px: 0.5      # boxes are drawn by hand in whole pixels: about half a pixel of noise per edge
      side_cuts: keep          # MEVA's activities run to the image border, and so do its boxes
  events:
    plugins: [kinematic]
    kinematic:
      # -- the paper's eleven parameters, in SI units --------------------------------------
      turn_rate_trigger_degps: 15   # a 90-degree urban turn takes 3-6 s: 15-30 deg/s at its peak
      turn_rate_border_degps: 5     # lane keeping and drift stay below 5 deg/s
      turn_speed_min_mps: 1.0       # below walking pace a heading change is manoeuvring, not turning
      turn_duration_min_s: 1.0      # no real turn is over in under a second
      turn_angle_min_deg: 30        # lane changes and road bends turn less than 30 degrees
      turn_angle_max_deg: 135       # past 135 degrees the vehicle is going back the way it came
      accel_trigger_mps2: 0.8       # gentle urban braking or pulling away is about 1 m/s^2
      accel_border_mps2: 0.3        # cruising speed wanders by less than 0.3 m/s^2
      linear_duration_min_s: 1.0    # a start or stop takes more than a second
      stop_speed_max_mps: 0.5       # a vehicle slower than 0.5 m/s (1.8 km/h) is at rest
      move_speed_min_mps: 2.0       # faster than 2 m/s (7 km/h) it is under way
      # -- the method: the extensions annotated tracks need, named once ---------------------
      preset: meva-annotations      # core/kinematics/presets.py: each switch there with its reason
      window_s: 0.5                 # w: half a second each side, as the paper
      speed_sigma_mps: 0.25         # the speed error the adaptive span aims for
      settle_s: 1.0
      track_end_reach_s: 5.0        # MEVA: a stop begins "up to 5 s" before rest; no final approach is slower
      track_gap_s: 1.0
