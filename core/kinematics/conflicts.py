"""Surrogate safety measures between two vehicles on the road plane: time to contact and
post-encroachment time, on footprint quadrangles.

* Time to contact (TTC, Hayward 1972): how soon the two footprints, each moved along its
  velocity at constant speed, come within a margin of each other.
* Post-encroachment time (PET, Allen et al. 1978): how long ago the other vehicle occupied the
  road area one vehicle occupies now. It measures crossing conflicts, where the paths meet but
  the vehicles pass one after the other and no constant-velocity prediction ever overlaps.
"""

import numpy as np

from traffic3d.core.geometry.polygons import polygon_distances


def time_to_contact(
    a: np.ndarray,
    va: np.ndarray,
    b: np.ndarray,
    vb: np.ndarray,
    horizon_s: float,
    step_s: float,
    margin_m: float,
) -> float | None:
    """The first time (s) in 0..horizon_s, on a `step_s` grid, at which footprint `a` (4, 2)
    moving at `va` and `b` moving at `vb` come within `margin_m`; None when they do not."""
    reach = np.linalg.norm(a.mean(0) - b.mean(0)) - (_radius(a) + _radius(b))
    if reach > np.linalg.norm(va - vb) * horizon_s + margin_m:
        return None  # they cannot meet within the horizon
    taus = np.arange(0.0, horizon_s + 1e-9, step_s)
    shift = (vb - va)[None, None, :] * taus[:, None, None]  # b as seen from a, at every step
    near = polygon_distances(np.broadcast_to(a, (len(taus), *a.shape)), b[None] + shift)
    hits = np.flatnonzero(near <= margin_m)
    return float(taus[hits[0]]) if len(hits) else None


def post_encroachment_time(
    now: np.ndarray, past: np.ndarray, past_ages_s: np.ndarray, margin_m: float
) -> float | None:
    """The smallest age (s) of the other vehicle's past footprints `past` (T, 4, 2) that the
    footprint `now` (4, 2) comes within `margin_m` of, excluding the present (age 0: that is
    contact, not encroachment); None when it touches none."""
    older = past_ages_s > 0
    if not older.any():
        return None
    near = polygon_distances(np.broadcast_to(now, (int(older.sum()), *now.shape)), past[older])
    ages = past_ages_s[older][near <= margin_m]
    return float(ages.min()) if len(ages) else None


def crossing_angle_rad(heading_a: float, heading_b: float) -> float:
    """The angle between two paths, as lines (0 for the same or opposite directions, pi/2 for
    perpendicular ones)."""
    d = abs((heading_a - heading_b + np.pi / 2) % np.pi - np.pi / 2)
    return float(d)


def _radius(footprint: np.ndarray) -> float:
    return float(np.linalg.norm(footprint - footprint.mean(0), axis=1).max())
