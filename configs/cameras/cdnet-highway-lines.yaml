# Hand-labelled lines of the CDnet 2014 "highway" clip (shared/data/videos/cdnet2014_highway.avi,
# 320x240), for `traffic3d calibrate`. Labelled on frames 540 (road) and 60-420 (vehicles).
#
# along: the dashed lane line (its dash centres fitted, 0.4 px rms), the yellow edge line
#   (fitted on its near, clearly visible half), and the kerb of the left lane (by eye).
# across: horizontal edges of vehicles driving straight down the road (windscreen, roof,
#   bumper and box edges, located by a vertical-gradient fit to 0.05-0.3 px rms), which run at
#   right angles to the road; a horizontal line keeps its direction on the road whatever its height.
# scale: the lane line is a North American freeway line, 10 ft dashes every 40 ft (12.19 m from
#   one dash start to the next); two cycles are used, from the near ends of dashes 1 and 3.
source: {video: cdnet2014_highway.avi, frames: [540, 60, 120, 240, 300, 420]}
image: {width_px: 320, height_px: 240}
along:
  - [127.26, 217.0, 202.34, 80.0]     # dashed lane line
  - [249.02, 232.0, 267.54, 120.0]    # yellow edge line, near half
  - [35.0, 173.0, 187.0, 25.0]        # left kerb
across:
  - [123, 74.28, 171, 73.55]          # frame 120, van: windscreen top
  - [123, 87.51, 171, 86.98]          # frame 120, van: windscreen bottom
  - [198, 98.3, 241, 98.56]           # frame 240, box truck: bonnet
  - [198, 92.4, 241, 90.85]           # frame 240, box truck: windscreen bottom
  - [198, 59.05, 241, 58.14]          # frame 240, box truck: box front top
  - [138, 78.78, 171, 77.92]          # frame 240, car: windscreen bottom
  - [104, 118.02, 155, 117.8]         # frame 420, SUV: bonnet edge
  - [104, 111.25, 155, 111.0]         # frame 420, SUV: windscreen bottom
  - [178, 36.02, 206, 35.24]          # frame 60, car: bonnet
  - [178, 27.8, 206, 26.71]           # frame 60, car: windscreen
  - [163, 65.33, 191, 65.75]          # frame 300, car: bonnet
  - [163, 60.54, 191, 59.44]          # frame 300, car: windscreen bottom
  - [163, 52.51, 191, 51.88]          # frame 300, car: roof front
scale:
  distance_m: 24.38
  points_px: [[127.26, 217.0], [178.23, 124.0]]
  note: "two 40 ft (12.19 m) cycles of a North American freeway lane line, dash start to dash start"
checks:
  - {name: "one dash cycle (12.19 m)", distance_m: 12.19, points_px: [[127.26, 217.0], [158.50, 160.0]]}
  - {name: "one dash (10 ft, 3.05 m)", distance_m: 3.05, points_px: [[127.26, 217.0], [140.96, 192.0]]}
  - {name: "right lane width at row 200 (12 ft, 3.66 m)", distance_m: 3.66, points_px: [[136.58, 200.0], [254.32, 200.0]]}
# The vehicle edges are within a degree of parallel in this long-lens view, which leaves their
# vanishing point anywhere from 3,000 px to infinity; the lane width fixes the focal length.
across_distance:
  distance_m: 3.66
  points_px: [[136.58, 200.0], [254.32, 200.0]]
  note: "a 12 ft (3.66 m) freeway lane, dashed line to yellow edge line, at image row 200"
