"""A constant-velocity Kalman filter on (cx, cy, aspect, height) and their rates (filterpy).

Noise scales with the box height, as in SORT and Deep SORT: position noise is a fraction of the
height, so a near and a far vehicle are filtered alike.

`new_box_filter` builds one track's filter as a filterpy `KalmanFilter`, whose noise
`set_box_noise` sets for a box of a given height. A tracker keeps all its tracks in a `BoxFilterBank`: the
same model, with every track's state in arrays and the model's block structure used, so a
frame's predict, update and gating are a few element-wise array operations instead of one
filterpy call per track. The bank is tested step for step against filterpy.
"""

import numpy as np
from filterpy.kalman import KalmanFilter

STD_POSITION = 1.0 / 20
STD_VELOCITY = 1.0 / 160
CHI2_95_4DOF = 9.4877  # gate on the squared Mahalanobis distance of a 4-d measurement


def new_box_filter(xyah: np.ndarray, dt: float) -> KalmanFilter:
    """A constant-velocity Kalman filter of a box as (centre x, centre y, aspect, height) and their rates,
    started at `xyah`, its noise scaled by the box's height (Deep SORT's model)."""
    kf = KalmanFilter(dim_x=8, dim_z=4)
    kf.F = np.eye(8)
    for i in range(4):
        kf.F[i, i + 4] = dt
    kf.H = np.eye(4, 8)
    h = xyah[3]
    kf.x = np.concatenate([xyah, np.zeros(4)]).reshape(8, 1)
    std = np.array(
        [
            2 * STD_POSITION * h,
            2 * STD_POSITION * h,
            1e-2,
            2 * STD_POSITION * h,
            10 * STD_VELOCITY * h,
            10 * STD_VELOCITY * h,
            1e-5,
            10 * STD_VELOCITY * h,
        ]
    )
    kf.P = np.diag(std**2)
    set_box_noise(kf, h)
    return kf


# noise variances per unit of squared box height, and the aspect's, which does not scale
_Q_SCALED = np.diag(
    np.array([STD_POSITION, STD_POSITION, 0, STD_POSITION, STD_VELOCITY, STD_VELOCITY, 0, STD_VELOCITY]) ** 2
)
_Q_FIXED = np.diag(np.array([0, 0, 1e-2, 0, 0, 0, 1e-5, 0]) ** 2)
_R_SCALED = np.diag(np.array([STD_POSITION, STD_POSITION, 0, STD_POSITION]) ** 2)
_R_FIXED = np.diag(np.array([0, 0, 1e-1, 0]) ** 2)
_Q_SCALED_DIAG, _Q_FIXED_DIAG = np.diag(_Q_SCALED), np.diag(_Q_FIXED)
_R_SCALED_DIAG, _R_FIXED_DIAG = np.diag(_R_SCALED), np.diag(_R_FIXED)


def set_box_noise(kf: KalmanFilter, h: float) -> None:
    """The process and measurement noise (Q, R) of a box `h` pixels high."""
    kf.Q = _Q_SCALED * (h * h) + _Q_FIXED
    kf.R = _R_SCALED * (h * h) + _R_FIXED


class BoxFilterBank:
    """The filters of all of a tracker's tracks, row i being track i.

    F moves each box entry (cx, cy, a, h) by its own rate, H picks the four entries, and Q, R
    and the starting P are diagonal, so filterpy's eight-state filter is exactly four independent
    (value, rate) filters, and P stays made of four 2x2 blocks. The bank keeps the state as
    `value`, `rate` (N, 4) and the blocks as `p_vv`, `p_vr`, `p_rr` (N, 4), and runs filterpy's
    predict and Joseph-form update as element-wise array arithmetic.

    Rows are added with `add` (started from `new_box_filter`) and dropped with `keep`; the
    tracker keeps its per-track records in the same order. Each frame is one `predict` of every
    row, then gating (`mahalanobis_sq`) and at most one `update` of each row.
    """

    def __init__(self, dt: float = 1.0):
        template = new_box_filter(np.array([0.0, 0.0, 1.0, 1.0]), dt)
        expected_F = np.eye(8) + dt * np.eye(8, k=4)
        if not (np.array_equal(template.F, expected_F) and np.array_equal(template.H, np.eye(4, 8))):
            raise ValueError("the box filter must be constant velocity per box entry, measuring the box")
        self.dt = dt
        self.value = np.zeros((0, 4))
        self.rate = np.zeros((0, 4))
        self.p_vv = np.zeros((0, 4))
        self.p_vr = np.zeros((0, 4))
        self.p_rr = np.zeros((0, 4))
        self.innovation_var = np.zeros((0, 4))  # H P H' + R of the last prediction
        self.r = np.zeros((0, 4))  # R of the last prediction
        self._updated = np.zeros(0, bool)

    _ROWS = ("value", "rate", "p_vv", "p_vr", "p_rr", "innovation_var", "r", "_updated")

    def __len__(self) -> int:
        return len(self.value)

    def add(self, xyah: np.ndarray) -> None:
        """One new track's filter, started exactly as `new_box_filter` starts it."""
        kf = new_box_filter(np.asarray(xyah, np.float64), self.dt)
        x, P, R = kf.x[:, 0], kf.P, np.diag(kf.R)
        if np.count_nonzero(P - np.diag(np.diag(P))) or np.count_nonzero(kf.R - np.diag(R)):
            raise ValueError("the box filter must start with diagonal P and R")
        d = np.diag(P)
        new = (x[:4], x[4:], d[:4], np.zeros(4), d[4:], d[:4] + R, R)
        for name, row in zip(self._ROWS, new, strict=False):
            setattr(self, name, np.concatenate([getattr(self, name), row[None]]))
        self._updated = np.append(self._updated, False)

    def keep(self, rows: np.ndarray) -> None:
        """Keep only these rows (a boolean mask or indices), in order."""
        for name in self._ROWS:
            setattr(self, name, getattr(self, name)[rows])

    @property
    def x(self) -> np.ndarray:
        """The state (N, 8): (cx, cy, a, h) and their rates per frame."""
        return np.hstack([self.value, self.rate])

    def filter(self, row: int) -> KalmanFilter:
        """Row `row` as a filterpy filter (a copy), for inspection and tests."""
        kf = new_box_filter(self.value[row], self.dt)
        kf.x = self.x[row][:, None].copy()
        P = np.diag(np.concatenate([self.p_vv[row], self.p_rr[row]]))
        P[range(4), range(4, 8)] = P[range(4, 8), range(4)] = self.p_vr[row]
        kf.P = P
        return kf

    @staticmethod
    def _variances(height: np.ndarray, scaled: np.ndarray, fixed: np.ndarray) -> np.ndarray:
        """Each row's noise variances: the diagonals `scaled` times its squared height, plus `fixed`."""
        h = np.maximum(height, 1.0)[:, None]
        return scaled * (h * h) + fixed

    def predict(self) -> None:
        """filterpy's predict for every row, x = F x and P = F P F' + Q (Q from each box's
        height), and the innovation variance H P H' + R of the predicted box."""
        if not len(self):
            return
        dt = self.dt
        q = self._variances(self.value[:, 3], _Q_SCALED_DIAG, _Q_FIXED_DIAG)
        self.value = self.value + dt * self.rate
        self.p_vv = self.p_vv + 2 * dt * self.p_vr + dt * dt * self.p_rr + q[:, :4]
        self.p_vr = self.p_vr + dt * self.p_rr
        self.p_rr = self.p_rr + q[:, 4:]
        self.r = self._variances(self.value[:, 3], _R_SCALED_DIAG, _R_FIXED_DIAG)
        self.innovation_var = self.p_vv + self.r
        self._updated[:] = False

    def update(self, rows: np.ndarray, measurements: np.ndarray) -> None:
        """filterpy's update (Joseph form) of these rows, one measurement (cx, cy, a, h) each."""
        rows = np.asarray(rows, np.intp)
        if not len(rows):
            return
        if self._updated[rows].any():
            raise RuntimeError("a box filter was updated twice without a prediction between")
        self._updated[rows] = True
        p_vv, p_vr, p_rr, r = self.p_vv[rows], self.p_vr[rows], self.p_rr[rows], self.r[rows]
        k_v = p_vv / self.innovation_var[rows]
        k_r = p_vr / self.innovation_var[rows]
        y = measurements - self.value[rows]
        self.value[rows] += k_v * y
        self.rate[rows] += k_r * y
        # P = (I - K H) P (I - K H)' + K R K', per (value, rate) block
        self.p_vv[rows] = (1 - k_v) ** 2 * p_vv + r * k_v * k_v
        self.p_vr[rows] = (1 - k_v) * (p_vr - k_r * p_vv) + r * k_v * k_r
        self.p_rr[rows] = p_rr - 2 * k_r * p_vr + k_r * k_r * p_vv + r * k_r * k_r

    def mahalanobis_sq(self, rows: np.ndarray, measurements: np.ndarray) -> np.ndarray:
        """Squared Mahalanobis distance of each measurement (M, 4) from each row's predicted box:
        (rows, M)."""
        rows = np.asarray(rows, np.intp)
        if not len(rows) or not len(measurements):
            return np.zeros((len(rows), len(measurements)))
        # sum_k w_k (z_k - v_k)^2 with w = 1 / innovation variance, expanded into matrix
        # products (coordinates centred first, to keep the terms small)
        origin = measurements.mean(axis=0)
        z = measurements - origin
        v = self.value[rows] - origin
        w = 1.0 / self.innovation_var[rows]
        return w @ (z * z).T - 2 * (w * v) @ z.T + (w * v * v).sum(axis=1)[:, None]

    def boxes(self, rows=slice(None)) -> np.ndarray:
        """The rows' boxes (x1, y1, x2, y2)."""
        s = self.value[rows]
        half = s[:, 2:4].copy()  # (a, h) to half the (width, height)
        half[:, 0] *= s[:, 3]
        half /= 2
        return np.hstack((s[:, :2] - half, s[:, :2] + half))
