image_to_road:
- - 0.015729166567325592
  - 0.0
  - -6.039999961853028
- - 0.0
  - -0.01571759250428942
  - 6.789999961853029
- - 0.0
  - 0.0
  - 1.0
units_per_m: 1.0
image:
  width_px: 768
  height_px: 432
ignore_regions_px: []
obtained:
  method: four_points
  source: configs/cameras/intel-parking-points.yaml
