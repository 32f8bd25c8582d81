# intel_car-detection.mp4 (768x432): one lane of a wet parking lot seen almost straight down.
# Too few markings are in view to calibrate from them, so the scale comes from a car of known
# size: the 2016 Toyota Prius passing at frame 188 is 112 px wide across its body, and its body
# is 1.76 m wide (the maker's figure), so 63.6 px a metre. The camera is taken as looking
# straight down (a similarity: no perspective), the road's y axis up the image, x = 0 at the
# image's centre column and y = 0 at its bottom row. A steep camera is not quite straight down,
# so distances far up the image are off by a few per cent; speeds are as good as that.
image: {width_px: 768, height_px: 432}
road_points:
  - {image_px: [0, 432], road_m: [-6.04, 0.0]}
  - {image_px: [768, 432], road_m: [6.04, 0.0]}
  - {image_px: [768, 0], road_m: [6.04, 6.79]}
  - {image_px: [0, 0], road_m: [-6.04, 6.79]}
write: homography
