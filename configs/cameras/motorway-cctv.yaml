intrinsics:
  K:
  - - 2588.627192323807
    - 0.0
    - 159.5
  - - 0.0
    - 2588.627192323807
    - 119.5
  - - 0.0
    - 0.0
    - 1.0
  distortion:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
extrinsics:
  R:
  - - 0.07004451380464884
    - -0.9975438667476585
    - 0.0
  - - -0.05670091559308199
    - -0.003981366832462841
    - -0.9983832705374482
  - - 0.9959311081880998
    - 0.06993127077549074
    - -0.05684052349291343
  t:
  - 0.0
  - 9.450182334872729
  - 0.5380231488940006
image:
  width_px: 320
  height_px: 240
obtained:
  method: vanishing_points
  source: configs/cameras/motorway-cctv-lines.yaml
  notes: two 9 m cycles (6 m mark, 3 m gap) of a UK motorway lane line, mark start
    to mark start
