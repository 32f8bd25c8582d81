"""A known road distance given on a command line or in a setting: `X1,Y1,X2,Y2=METRES`."""

import numpy as np

from traffic3d.core.calibration.known_distances import Distance
from traffic3d.core.errors import ConfigError


def parse_known(text: str) -> Distance:
    """`X1,Y1,X2,Y2=METRES`: two road points of the frame and their distance."""
    try:
        points, metres = text.split("=")
        x1, y1, x2, y2 = (float(v) for v in points.split(","))
        distance = float(metres)
    except ValueError:
        raise ConfigError(f"known distance {text!r}: expected X1,Y1,X2,Y2=METRES") from None
    if not (np.isfinite([x1, y1, x2, y2, distance]).all() and distance > 0):
        raise ConfigError(f"known distance {text!r}: the points must be finite and the distance positive")
    return Distance(f"known {distance:g} m", (x1, y1), (x2, y2), distance)
