intrinsics:
  K:
  - - 1848.037213836173
    - 0.0
    - 159.5
  - - 0.0
    - 1848.037213836173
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
  - - 0.07405125308666725
    - -0.9971285720915034
    - -0.015843693857622347
  - - -0.10949142364326735
    - 0.00766199331520462
    - -0.9939582093865962
  - - 0.9912255243207092
    - 0.0753385995170966
    - -0.10860964670754447
  t:
  - 0.1380707163187637
  - 8.661901902055437
  - 0.9464845669701
image:
  width_px: 320
  height_px: 240
obtained:
  method: vanishing_points
  source: configs/cameras/cdnet-highway-lines.yaml
  notes: two 40 ft (12.19 m) cycles of a North American freeway lane line, dash start
    to dash start
