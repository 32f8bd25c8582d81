# Hand-labelled lines of the roadside motorway CCTV clip (shared/data/videos/motorway_cctv_320x240.avi,
# 320x240, 25 fps), for `traffic3d calibrate`. Labelled on the median of 50 frames (no vehicles).
#
# along: the near, straight part of the right carriageway's three lines (its left edge line, the
#   dashed lane line, its right edge line), each fitted to the line's centre pixels (0.3-0.6 px rms).
# across: this view has no marking across the road and the vehicles are too small for their edges,
#   so the camera is taken to be level (no roll): the horizon runs horizontally in the image. The
#   two segments below say only that; the focal length comes from a lane width.
# scale: a UK motorway lane line with marks twice as long as its gaps is the 6 m mark / 3 m gap
#   pattern, 9 m from one mark's start to the next; two cycles are used (mark starts at rows 220 and 182).
source: {video: motorway_cctv_320x240.avi, frames: "median of every 15th frame"}
image: {width_px: 320, height_px: 240}
along:
  - [21.98, 236.0, 186.59, 100.0]    # left edge line of the carriageway
  - [125.47, 236.0, 237.04, 100.0]   # dashed lane line
  - [227.16, 236.0, 286.02, 100.0]   # right edge line
across:
  - [0.0, 120.0, 100.0, 120.0]       # level camera: horizontal
  - [0.0, 200.0, 100.0, 200.0]
scale:
  distance_m: 18.0
  points_px: [[138.59, 220.0], [169.77, 182.0]]
  note: "two 9 m cycles (6 m mark, 3 m gap) of a UK motorway lane line, mark start to mark start"
across_distance:
  distance_m: 3.65
  points_px: [[155.0, 200.0], [242.73, 200.0]]
  note: "a 3.65 m UK motorway lane (dashed line to right edge line) at image row 200"
checks:
  - {name: "left lane width at row 200 (3.65 m)", distance_m: 3.65, points_px: [[65.55, 200.0], [155.0, 200.0]]}
  - {name: "one cycle (9 m)", distance_m: 9.0, points_px: [[138.59, 220.0], [155.82, 199.0]]}
  - {name: "one cycle further out (9 m)", distance_m: 9.0, points_px: [[169.77, 182.0], [182.89, 166.0]]}
