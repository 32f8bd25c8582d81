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


def times_to_contact(
    a: np.ndarray,
    va: np.ndarray,
    b: np.ndarray,
    vb: np.ndarray,
    horizon_s: float,
    step_s: float,
    margin_m: float,
) -> np.ndarray:
    """For P pairs at once (footprints (P, 4, 2), velocities (P, 2)): the first time (s) in
    0..horizon_s, on a `step_s` grid, at which footprint a moving at va and b moving at vb come
    within `margin_m`; NaN where a pair does not come into contact within the horizon."""
    out = np.full(len(a), np.nan)
    if not len(a):
        return out
    reach = np.linalg.norm(a.mean(1) - b.mean(1), axis=1) - _radii(a) - _radii(b)
    can = np.flatnonzero(reach <= np.linalg.norm(va - vb, axis=1) * horizon_s + margin_m)
    if not len(can):
        return out
    taus = np.arange(0.0, horizon_s + 1e-9, step_s)
    relative = (vb - va)[can]  # b as seen from a
    # the footprints can touch only where their circumcircles do: test polygons only there
    centres = (b.mean(1) - a.mean(1))[can][:, None] + relative[:, None] * taus[None, :, None]
    circles = np.linalg.norm(centres, axis=2) <= (_radii(a) + _radii(b))[can][:, None] + margin_m
    pairs, steps = np.nonzero(circles)
    if not len(pairs):
        return out
    moved = b[can][pairs] + (relative[pairs] * taus[steps][:, None])[:, None, :]
    touching = polygon_distances(a[can][pairs], moved) <= margin_m
    first = np.full(len(can), np.inf)
    np.minimum.at(first, pairs[touching], taus[steps[touching]])
    hit = np.isfinite(first)
    out[can[hit]] = first[hit]
    return out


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


def _radii(footprints: np.ndarray) -> np.ndarray:
    """The circumradius about the centroid of each footprint (P, 4, 2)."""
    return np.linalg.norm(footprints - footprints.mean(1)[:, None], axis=2).max(axis=1)
