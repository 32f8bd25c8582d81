# street_overhead_traffic.mp4 (640x360): a city street seen from the side, from above. Its lanes
# run straight across the image. Four starts of the lane lines' dashes, in the median frame of
# the clip (the moving cars taken out), with road coordinates from two assumptions (US standards,
# not measured): lanes 12 ft (3.66 m) wide, and the broken lines' period (dash and gap) 40 ft
# (12.19 m). The camera is taken as square to the street (the lines are level in the image), so
# the road's x axis runs along it and x = 0 lies below the image's centre column; y is across
# the street, away from the camera (counter-clockwise from above).
# Checks: the three lane lines between these two map 3.57, 7.33 and 10.97 m from the near one
# (3.66, 7.32, 10.98 assumed), and the dash period on the nearest line maps to 12.96 m.
image: {width_px: 640, height_px: 360}
road_points:
  - {image_px: [57, 217], road_m: [-9.07, 3.66]}
  - {image_px: [411, 217], road_m: [3.12, 3.66]}
  - {image_px: [493, 40], road_m: [7.30, 14.63]}
  - {image_px: [204, 40], road_m: [-4.89, 14.63]}
write: homography
