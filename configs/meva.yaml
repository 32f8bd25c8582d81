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
      # -- the extensions (see core/kinematics/) -------------------------------------------
      window_s: 0.5                 # w: half a second each side, as the paper
      velocity_span_min_s: 0.5      # near the camera positions are good to centimetres
      velocity_span_max_s: 3.0      # far away a pixel is over a metre: average up to 3 s
      speed_sigma_mps: 0.25         # the speed error the adaptive span aims for
      full_windows: false           # a track's first and last moments are evidence too
      turn_angle: settled           # measure a turn between the headings before and after it
      end_speeds: settled           # rest and motion read over a second around the run
      settle_s: 1.0
      border_gap_s: 0.5             # a turn or a braking does not pause for less than half a second
      turn_radius_min_m: 3.0        # no road vehicle turns on a circle tighter than 3 m at its centre
      lateral_accel_max_mps2: 8.0   # 0.8 g is beyond the grip of road tyres
      track_ends: evidence          # vehicles do not appear or vanish at speed (see core/kinematics/rules.py)
      track_end_reach_s: 5.0        # MEVA: a stop begins "up to 5 s" before rest; no final approach is slower
      cut_turns: true               # annotated tracks begin and end with the activity, not with the turn
      cut_u_turn_min_deg: 90        # a junction turn is over by 90 degrees: one still turning past it may be going round
      gentle_starts_stops: true     # car parks: pulling away at 0.3 m/s^2 from rest to under way is still a start
      slow_ends: true               # MEVA: starts "from stopped or a slow velocity", stops "even if the car never completely stops"
      track_gap_s: 1.0
