"""How well the traffic fixes the focal length: the bootstrap spread of f = sqrt(-(u - p).(w - p))
over the segments that placed the road's vanishing point u and the one that fixed f with it (w:
a second direction of motion, or the vertical).

Each draw resamples both sets of segments with replacement and solves both points again by
least squares (`core/geometry/vanishing.py`); a draw whose points give no real focal length
counts as infinitely far off. The spread is the draws' standard deviation over the focal length
found, the relative uncertainty a calibration reports beside its focal length. Where the two
crossing lanes of a junction run nearly along one image line, their point is fixed poorly along
it, and so is f: the spread says so.

The spread is the random part of the error only. Edges that are not what they are taken for
(a post that leans, a rail seen obliquely) move f without widening it: on BrnoCompSpeed's stills,
calibrated from their vertical edges, it is 1.0-3.6 % where the error is 3.6-10 %.
"""

import numpy as np

from traffic3d.core.errors import CalibrationError
from traffic3d.core.geometry.vanishing import vanishing_point

DRAWS = 60


def focal_rel_spread(
    road: np.ndarray, other: np.ndarray, p: np.ndarray, focal_px: float, seed: int = 5
) -> float:
    """The relative bootstrap spread of the focal length (inf when a third of the draws or more
    give none)."""
    rng = np.random.default_rng(seed)
    draws, failed = [], 0
    for _ in range(DRAWS):
        try:
            u = vanishing_point(road[rng.integers(0, len(road), len(road))])
            w = vanishing_point(other[rng.integers(0, len(other), len(other))])
            if not (u.finite and w.finite):
                raise CalibrationError("a point at infinity")
            square = -float((u.pixel - p) @ (w.pixel - p))
        except CalibrationError:
            failed += 1
            continue
        if square <= 0:
            failed += 1
            continue
        draws.append(np.sqrt(square))
    if failed * 3 >= DRAWS or len(draws) < 2:
        return float("inf")
    return float(np.std(draws) / focal_px)
