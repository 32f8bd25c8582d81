"""Camera geometry: the camera model, calibration from vanishing points, and 3D boxes.

World frame: right-handed, metres, z up, road plane z = 0. "Ideal" pixels are pixels with the
lens distortion removed (same K); vanishing points and tangent lines live there.
"""
