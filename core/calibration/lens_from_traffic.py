"""Radial lens distortion from the traffic itself: vehicles on a straight road drive straight,
and a wide lens bends their paths (a barrel lens bows them away from the image centre).

It is the plumb-line method of `lens_distortion.py` with trajectories for the straight lines.
The trajectories that reach across LENS_MIN_EXTENT of the image diagonal are the evidence (a
short one bends too little to show the lens). Each one's bend is the rms distance of its
undistorted points from their own line, as a share of its extent as seen. The fitted k1 is the
one that makes them straightest, but each bend counts only up to TURN_BEND: a trajectory bent
more is a turn or a lane change, not the lens, and it weighs the same whatever k1 is.

Many straight trajectories near the image centre show no lens at all, and noise alone moves the
fit a little. So the fit is kept only when it stands out from its own uncertainty:
LENS_SIGNIFICANCE standard errors from zero, the error from the fits to LENS_BOOTSTRAP draws of
the trajectories again (with replacement), and from at least LENS_MIN_TRAJECTORIES of them.
And it must explain the bend: undistorted, the straight trajectories must be as straight as
their own jitter allows (within LENS_EXPLAINS times what the jitter alone leaves). Tracked
points that slide over the vehicles bend every trajectory alike, which a fit can mistake for a
lens, but no lens straightens them. Otherwise the lens is taken as free of distortion, and the
report says why.

k1 is fitted in the reference normalisation of `lens_distortion.py` (radius over the image
diagonal, about the principal point) and is given for the camera's focal length once that is
known (`RadialDistortion.k1_for_focal`).
"""

from collections.abc import Sequence

import numpy as np

from traffic3d.core.calibration.lens_distortion import K1_RANGE, RadialDistortion, undistort_radial

LENS_MIN_EXTENT = 0.15  # of the image diagonal
LENS_MIN_POINTS = 8
LENS_MAX_POINTS = 40  # points a trajectory keeps (evenly spaced): its bend needs no more
SMOOTHING_DEGREE = 3  # a lens bends a line into a curve a cubic follows (an S across the centre)
LENS_MIN_TRAJECTORIES = 20
TURN_BEND = 0.02  # rms off the line, as a share of the extent: beyond it a turn, not the lens
LENS_SIGNIFICANCE = 3.0
LENS_BOOTSTRAP = 40
LENS_EXPLAINS = 2.0  # undistorted, the straight trajectories bend by at most this times their jitter
COARSE_STEPS = 81  # k1 over K1_RANGE
FINE_STEPS = 41  # k1 over two coarse steps either side of the coarse best


def lens_from_trajectories(
    trajectories: Sequence[np.ndarray], width_px: int, height_px: int, principal_point_px: np.ndarray
) -> tuple[RadialDistortion | None, dict]:
    """The lens's radial distortion from image trajectories (each (N, 2) pixels, in order), or
    None where the trajectories do not show one; and a report of the evidence."""
    diagonal = float(np.hypot(width_px, height_px))
    found = [e for e in (_evidence(t, diagonal) for t in trajectories) if e is not None]
    paths = [points for points, _, _ in found]
    report: dict = {"trajectories": len(paths)}
    if len(paths) < LENS_MIN_TRAJECTORIES:
        report["fitted"] = (
            f"no: {len(paths)} trajectories reach across {LENS_MIN_EXTENT:.0%} of the image "
            f"(at least {LENS_MIN_TRAJECTORIES} needed)"
        )
        return None, report
    p = np.asarray(principal_point_px, np.float64)
    bends = _Bends(paths, np.array([e[1] for e in found]), np.array([e[2] for e in found]), diagonal, p)
    coarse = np.linspace(*K1_RANGE, COARSE_STEPS)
    step = coarse[1] - coarse[0]
    best = coarse[int(np.argmin(bends.costs(coarse).sum(axis=1)))]
    fine = np.linspace(max(K1_RANGE[0], best - 2 * step), min(K1_RANGE[1], best + 2 * step), FINE_STEPS)
    table = bends.costs(fine)  # (k1, trajectory)
    k1 = float(fine[int(np.argmin(table.sum(axis=1)))])
    rng = np.random.default_rng(0)
    draws = [
        fine[
            int(np.argmin(table @ np.bincount(rng.integers(0, len(paths), len(paths)), minlength=len(paths))))
        ]
        for _ in range(LENS_BOOTSTRAP)
    ]
    error = float(np.std(draws))
    edge = any(d in (fine[0], fine[-1]) for d in draws)  # a draw whose best lies beyond the fine grid
    (before, _), (after, floor) = bends.rms_px(0.0), bends.rms_px(k1)
    report.update(
        {
            "k1_reference": round(k1, 5),
            "k1_reference_error": round(error, 5),
            "bend_rms_px": {
                "as_seen": round(before, 3),
                "undistorted": round(after, 3),
                "jitter": round(floor, 3),
            },
        }
    )
    if edge or abs(k1) < LENS_SIGNIFICANCE * max(error, 1e-12):
        report["fitted"] = (
            f"no: k1 {k1:+.3f} is within {LENS_SIGNIFICANCE:g} standard errors ({error:.3f}) of no distortion"
            if not edge
            else "no: the trajectories' bend places k1 too loosely"
        )
        return None, report
    if not after <= LENS_EXPLAINS * floor:
        report["fitted"] = (
            f"no: undistorted, the straight trajectories still bend by {after:.2f} px rms, more than "
            f"{LENS_EXPLAINS:g} times their jitter ({floor:.2f} px): what bends them is not the lens "
            "(a tracked point sliding over the vehicle, say)"
        )
        return None, report
    report["fitted"] = f"yes: from the bend of {len(paths)} trajectories"
    return RadialDistortion(k1, diagonal, p, before, after), report


def _evidence(points: np.ndarray, diagonal_px: float) -> tuple[np.ndarray, float, float] | None:
    """The trajectory, smoothed, if it is long enough: at most LENS_MAX_POINTS of its points,
    evenly spaced, each moved onto a cubic in the along-track coordinate fitted to their
    offsets across it. A lens bends a line into a smooth curve that the cubic follows; the
    smoothing takes out the points' own jitter, which undistortion would otherwise scale up or
    down with k1 (shrinking the points towards the centre shrinks their jitter too, and that
    would pass for straightening). With it comes the mean squared distance the smoothed points
    keep from their best line through jitter alone, the cubic's two terms beyond a line fitted
    to the jitter: sigma^2 2 / N, sigma^2 from the points' scatter about the cubic."""
    points = np.asarray(points, np.float64).reshape(-1, 2)
    if len(points) < LENS_MIN_POINTS:
        return None
    points = points[np.linspace(0, len(points) - 1, min(LENS_MAX_POINTS, len(points))).astype(int)]
    centre = points.mean(axis=0)
    direction = np.linalg.svd(points - centre, full_matrices=False)[2][0]
    normal = np.array([-direction[1], direction[0]])
    along, across = (points - centre) @ direction, (points - centre) @ normal
    extent = float(along.max() - along.min())
    if extent < LENS_MIN_EXTENT * diagonal_px:
        return None
    smooth = np.polynomial.Polynomial.fit(along, across, SMOOTHING_DEGREE)(along)
    jitter = float(np.sum((across - smooth) ** 2)) / max(len(points) - SMOOTHING_DEGREE - 1, 1)
    floor = jitter * (SMOOTHING_DEGREE - 1) / len(points)
    return centre + along[:, None] * direction + smooth[:, None] * normal, floor, extent


class _Bends:
    """Every trajectory's truncated squared bend for candidate k1s, computed on all of their
    points at once."""

    def __init__(
        self,
        paths: list[np.ndarray],
        floors: np.ndarray,
        extents: np.ndarray,
        diagonal_px: float,
        p: np.ndarray,
    ):
        self.p, self.floors = p, floors
        self.K = np.array([[diagonal_px, 0, p[0]], [0, diagonal_px, p[1]], [0, 0, 1.0]])
        self.points = np.vstack(paths)
        self.starts = np.cumsum([0] + [len(x) for x in paths[:-1]])
        self.counts = np.array([len(x) for x in paths], np.float64)
        self.extents = extents  # as seen, along each trajectory

    def _squared(self, k1: float) -> np.ndarray:
        """Each trajectory's mean squared distance (px^2) from its own line, undistorted by k1."""
        ideal = undistort_radial(self.points, k1, self.K)
        x, y = ideal[:, 0] - self.p[0], ideal[:, 1] - self.p[1]  # about p: the sums stay small
        sums = [np.add.reduceat(v, self.starts) for v in (x, y, x * x, y * y, x * y)]
        n = self.counts
        mx, my = sums[0] / n, sums[1] / n
        sxx, syy, sxy = sums[2] / n - mx * mx, sums[3] / n - my * my, sums[4] / n - mx * my
        # the smaller eigenvalue of the 2x2 covariance: the mean squared distance off the line
        return np.maximum((sxx + syy) / 2 - np.sqrt(((sxx - syy) / 2) ** 2 + sxy * sxy), 0.0)

    def costs(self, k1s: np.ndarray) -> np.ndarray:
        """(len(k1s), trajectories): each bend squared, as a share of the extent, capped at TURN_BEND^2."""
        return np.array(
            # fmin: a point the lens model cannot invert (NaN) leaves its trajectory at the cap
            [np.fmin(self._squared(float(k)) / self.extents**2, TURN_BEND * TURN_BEND) for k in k1s]
        )

    def rms_px(self, k1: float) -> tuple[float, float]:
        """The rms distance (px) of the straight trajectories' points from their lines, undistorted
        by k1, and what their jitter alone would leave (NaN where none is straight)."""
        squared = self._squared(k1)
        straight = squared < (TURN_BEND * self.extents) ** 2
        if not straight.any():
            return float("nan"), float("nan")
        return float(np.sqrt(np.mean(squared[straight]))), float(np.sqrt(np.mean(self.floors[straight])))
