# The RoadTrack benchmark (`traffic3d bench roadtrack`): how each sequence is run.
# The bench fills in per sequence: a timeline source (10 fps), the `replay` detector on the
# sequence's det.txt and the camera's homography file; everything else comes from `run` below.
# Nothing here is fitted to the DEV cameras: every value is a physical quantity chosen by reasoning,
# and the same settings run on cameras known only by their homography.

run:
  detector:
    plugin: replay
    replay:
      score_min: 0.25        # the usual operating point of YOLO detectors: below it a box is as likely clutter
  tracker:
    plugin: iou
    iou:
      iou_min: 0.3           # SORT's default overlap
      n_init: 3              # three detections in a row make a vehicle
      max_age: 30            # a stopped vehicle missed by the detector is kept for 3 s
  projector:
    plugin: homography
    homography:
      velocity: positions    # the road positions, fitted over a window, not the image velocity
      velocity_window_s: 1.0
      pixel_sigma_px: 1.0    # boxes of 8-15 px jitter by about a pixel at each edge
  events:
    plugins: [stationary]
    stationary:
      min_duration_s: 3.0    # stop-and-go traffic halts for a second or two; at rest 3 s on a highway lane is not traffic
      window_max_s: 6.0      # a far vehicle's speed is averaged over up to 6 s before it is judged
      window_coverage_min: 0.5  # a speed from a window the vehicle was detected in half of (YOLO11m misses 4 % of frames)
      speed_max_mps: 2.8     # stopped, as the benchmark defines it: under 10 km/h on a highway lane
      speed_move_mps: 4.2    # under way again: above 15 km/h (half as fast again: noise does not toggle it)
      confidence_sigmas: 2.0 # a speed must clear a threshold by two standard errors (97.7 %, one-sided)
      require_motion_before: true   # a box that never moved may be a sign detected as a truck
      robust_rest: true      # the median slope must show the rest too: a far box swapped along a column is no stop
      handover_m: 3.0        # a new track this close to where a moving one ended is that vehicle again
      handover_s: 30.0
      track_gap_s: 3.0       # the tracker's max_age: a vehicle unseen longer has gone
