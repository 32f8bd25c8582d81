"""Surrogate safety measures between two vehicles on the road plane: time to contact and
post-encroachment time, on footprint quadrangles.

* Time to contact (TTC, Hayward 1972): how soon the two footprints, each moved along its
  velocity at constant speed, come within a margin of each other. A vehicle braking to rest
  may be given its stopping distance: it moves on at its speed until it has covered that, and
  stays there (a vehicle stopping at a queue's tail is no conflict with the one at rest ahead).
* Post-encroachment time (PET, Allen et al. 1978): how long ago the other vehicle occupied the
  road area one vehicle occupies now. It measures crossing conflicts, where the paths meet but
  the vehicles pass one after the other and no constant-velocity prediction ever overlaps.
* Side by side: two vehicles on parallel paths (following, passing, oncoming) that are apart
  across their paths meet only if one drifts on into the other. A drift toward the other that
  an ordinary steer cancels short of it is a lane change and no conflict, though at constant
  velocity it reaches the other (a lane change toward the centre line, against the oncoming
  traffic a lane beyond it).
* In one lane: two vehicles moving the same way, one behind the other across the way they share.
  A vehicle turning off ahead of the one following it points its velocity across the lane the
  follower will turn out of after it; the pair follows, it does not cross.
* Gap time (Allen et al. 1978): the post-encroachment time predicted before either vehicle
  arrives, both moving on at constant velocity: from the first vehicle clearing the area where
  the paths cross to the second entering it. It warns of the crossing conflict while both
  vehicles are still seen apart (on video their boxes often merge as they pass).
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
    stop_a: np.ndarray | None = None,
    stop_b: np.ndarray | None = None,
) -> np.ndarray:
    """For P pairs at once (footprints (P, 4, 2), velocities (P, 2)): the first time (s) in
    0..horizon_s, on a `step_s` grid, at which footprint a moving at va and b moving at vb come
    within `margin_m`; NaN where a pair does not come into contact within the horizon. `stop_a`,
    `stop_b` (P,): how far each goes before it stops (inf: it does not)."""
    out = np.full(len(a), np.nan)
    if not len(a):
        return out
    speed_a, speed_b = np.linalg.norm(va, axis=1), np.linalg.norm(vb, axis=1)
    until_a = _moving_for(speed_a, stop_a)
    until_b = _moving_for(speed_b, stop_b)
    # how far b can come as seen from a: at their relative speed, or (where one stops within the
    # horizon, and the other runs on) at most both their speeds
    stops = np.minimum(until_a, until_b) < horizon_s
    closing = np.where(stops, speed_a + speed_b, np.linalg.norm(va - vb, axis=1))
    reach = np.linalg.norm(a.mean(1) - b.mean(1), axis=1) - _radii(a) - _radii(b)
    can = np.flatnonzero(reach <= closing * horizon_s + margin_m)
    if not len(can):
        return out
    taus = np.arange(0.0, horizon_s + 1e-9, step_s)
    # b as seen from a, each moving until it stops
    relative = (
        vb[can][:, None] * np.minimum(taus[None], until_b[can][:, None])[..., None]
        - va[can][:, None] * np.minimum(taus[None], until_a[can][:, None])[..., None]
    )  # (C, T, 2)
    # the footprints can touch only where their circumcircles do: test polygons only there
    centres = (b.mean(1) - a.mean(1))[can][:, None] + relative
    circles = np.linalg.norm(centres, axis=2) <= (_radii(a) + _radii(b))[can][:, None] + margin_m
    pairs, steps = np.nonzero(circles)
    if not len(pairs):
        return out
    moved = b[can][pairs] + relative[pairs, steps][:, None, :]
    touching = polygon_distances(a[can][pairs], moved) <= margin_m
    first = np.full(len(can), np.inf)
    np.minimum.at(first, pairs[touching], taus[steps[touching]])
    hit = np.isfinite(first)
    out[can[hit]] = first[hit]
    return out


def steered_clear(
    a: np.ndarray,
    va: np.ndarray,
    b: np.ndarray,
    vb: np.ndarray,
    lane: np.ndarray,
    lateral_mps2: float,
    max_angle_rad: float,
    min_speed_mps: float,
) -> np.ndarray:
    """For P pairs (footprints (P, 4, 2), velocities (P, 2)), one of which holds the lane along
    the unit direction `lane` (P, 2): whether the two run side by side, each within
    `max_angle_rad` of the lane's direction or of its opposite (or slower than `min_speed_mps`),
    and are apart across the lane by more than their drift toward each other covers while
    steering at `lateral_mps2` stops it (the drift squared over twice that). Such a pair meets
    only if the other keeps drifting into the one; a drift an ordinary steer stops short is a
    lane change, or a box's wobble, and no conflict."""
    limit = np.sin(max_angle_rad)
    side_by_side = np.ones(len(a), dtype=bool)
    for v in (va, vb):
        speed = np.linalg.norm(v, axis=1)
        sine = np.abs(v[:, 0] * lane[:, 1] - v[:, 1] * lane[:, 0]) / np.maximum(speed, 1e-12)
        side_by_side &= (speed < min_speed_mps) | (sine <= limit)
    return side_by_side & _clear_across(a, b, vb - va, lane @ _PERP, lateral_mps2)


def in_one_lane(
    a: np.ndarray, va: np.ndarray, b: np.ndarray, vb: np.ndarray, max_angle_rad: float, min_speed_mps: float
) -> np.ndarray:
    """For P pairs (footprints (P, 4, 2), velocities (P, 2)): whether both move, at `min_speed_mps`
    or more, the same way within `max_angle_rad`, their footprints overlapping across the way
    they share: one vehicle behind the other in its lane."""
    speed_a, speed_b = np.linalg.norm(va, axis=1), np.linalg.norm(vb, axis=1)
    moving = np.minimum(speed_a, speed_b) >= max(min_speed_mps, 1e-9)
    ua = va / np.maximum(speed_a, 1e-12)[:, None]
    ub = vb / np.maximum(speed_b, 1e-12)[:, None]
    same_way = np.einsum("pd,pd->p", ua, ub) >= np.cos(max_angle_rad)
    axis = ua + ub
    across = (axis / np.maximum(np.linalg.norm(axis, axis=1), 1e-12)[:, None]) @ _PERP
    across_a = np.einsum("pkd,pd->pk", a, across)
    across_b = np.einsum("pkd,pd->pk", b, across)
    overlap = (across_a.max(1) >= across_b.min(1)) & (across_b.max(1) >= across_a.min(1))
    return moving & same_way & overlap


def _clear_across(
    a: np.ndarray, b: np.ndarray, relative: np.ndarray, across: np.ndarray, lateral_mps2: float
) -> np.ndarray:
    """Whether footprints a and b (P, 4, 2) are apart along the unit vectors `across` (P, 2) by
    more than b's drift toward a there (`relative`: b's velocity less a's) covers while steering
    at `lateral_mps2` stops it."""
    across_a = np.einsum("pkd,pd->pk", a, across)
    across_b = np.einsum("pkd,pd->pk", b, across)
    b_beyond = across_b.min(1) >= across_a.max(1)  # b on the side `across` points to
    gap = np.where(b_beyond, across_b.min(1) - across_a.max(1), across_a.min(1) - across_b.max(1))
    drift = np.einsum("pd,pd->p", relative, across) * np.where(b_beyond, -1.0, 1.0)  # toward a
    return (gap > 0) & (np.maximum(drift, 0.0) ** 2 / (2.0 * lateral_mps2) < gap)


def _moving_for(speed: np.ndarray, stop_m: np.ndarray | None) -> np.ndarray:
    """How long (s) each vehicle moves on at its speed before covering its stopping distance
    (inf: it does not stop)."""
    if stop_m is None:
        return np.full(len(speed), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isfinite(stop_m) & (speed > 0), stop_m / np.maximum(speed, 1e-12), np.inf)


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


def gap_times(
    a: np.ndarray,
    va: np.ndarray,
    b: np.ndarray,
    vb: np.ndarray,
    horizon_s: float,
    stop_a: np.ndarray | None = None,
    stop_b: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """For P crossing pairs at once (footprints (P, 4, 2), velocities (P, 2), neither zero nor
    parallel): the gap time (s) and the time (s from now) the second vehicle enters the area
    where the two swept paths cross; NaN where there is none: the predicted occupations
    overlap (a contact, the time to contact's case), the first vehicle has cleared the area
    already (the post-encroachment time's), or the second enters later than `horizon_s`, or
    stops before it (`stop_a`, `stop_b`, (P,): how far each goes before it stops; inf: it does
    not; a vehicle that stops inside the area never clears it).

    Each path is the strip its footprint sweeps along its velocity; the area both strips cover is
    a parallelogram. A vehicle occupies it while its footprint's extent along its own direction
    overlaps the parallelogram's, an interval of time at constant speed."""
    speed_a = np.linalg.norm(va, axis=1)
    speed_b = np.linalg.norm(vb, axis=1)
    ua, ub = va / speed_a[:, None], vb / speed_b[:, None]
    na, nb = ua @ _PERP, ub @ _PERP
    # the strips' edges: each footprint's extent across its own direction
    across_a = np.einsum("pkd,pd->pk", a, na)
    across_b = np.einsum("pkd,pd->pk", b, nb)
    edges_a = np.stack([across_a.min(1), across_a.max(1)], axis=1)
    edges_b = np.stack([across_b.min(1), across_b.max(1)], axis=1)
    # the parallelogram's four corners: n_a . p = edge of a, n_b . p = edge of b
    normals = np.stack([na, nb], axis=1)  # (P, 2, 2)
    rhs = np.stack(np.broadcast_arrays(edges_a[:, :, None], edges_b[:, None, :]), axis=-1).reshape(-1, 4, 2)
    corners = np.linalg.solve(normals[:, None], rhs[..., None])[..., 0]  # (P, 4, 2)
    entry_a, exit_a = _occupation(a, ua, speed_a, corners, stop_a)
    entry_b, exit_b = _occupation(b, ub, speed_b, corners, stop_b)
    a_first = exit_a <= entry_b
    first_exit = np.where(a_first, exit_a, exit_b)
    second_entry = np.where(a_first, entry_b, entry_a)
    gap = second_entry - first_exit
    valid = (gap > 0) & (first_exit >= 0) & (second_entry <= horizon_s)
    return np.where(valid, gap, np.nan), np.where(valid, second_entry, np.nan)


_PERP = np.array([[0.0, 1.0], [-1.0, 0.0]])  # row vector @ _PERP turns it a quarter to the left


def _occupation(
    footprint: np.ndarray,
    direction: np.ndarray,
    speed: np.ndarray,
    corners: np.ndarray,
    stop_m: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """When (s from now) footprints (P, 4, 2) moving along unit `direction` at `speed` enter and
    leave the areas with `corners` (P, 4, 2); inf for what a vehicle stopping after `stop_m`
    (P,) never reaches."""
    own = np.einsum("pkd,pd->pk", footprint, direction)
    area = np.einsum("pkd,pd->pk", corners, direction)
    enter_m, leave_m = area.min(1) - own.max(1), area.max(1) - own.min(1)
    if stop_m is not None:
        enter_m = np.where(enter_m > stop_m, np.inf, enter_m)
        leave_m = np.where(leave_m > stop_m, np.inf, leave_m)
    return enter_m / speed, leave_m / speed


def crossing_angle_rad(heading_a: float, heading_b: float) -> float:
    """The angle between two paths, as lines (0 for the same or opposite directions, pi/2 for
    perpendicular ones)."""
    d = abs((heading_a - heading_b + np.pi / 2) % np.pi - np.pi / 2)
    return float(d)


def _radii(footprints: np.ndarray) -> np.ndarray:
    """The circumradius about the centroid of each footprint (P, 4, 2)."""
    return np.linalg.norm(footprints - footprints.mean(1)[:, None], axis=2).max(axis=1)
