image_to_road:
- - 0.044438655381593244
  - -0.00011616270472879013
  - -14.212697283366674
- - 2.648161876341564e-18
  - -0.06039647365685303
  - 17.829291780320695
- - 6.925415019868276e-19
  - 0.0013387435295238732
  - 1.0
units_per_m: 1.0
image:
  width_px: 640
  height_px: 360
ignore_regions_px: []
obtained:
  method: four_points
  source: street-overhead-points.yaml (traffic3d calibrate)
