"""A constant-velocity Kalman filter on (cx, cy, aspect, height) and their rates (filterpy).

Noise scales with the box height, as in SORT and Deep SORT: position noise is a fraction of the
height, so a near and a far vehicle are filtered alike.
"""

import numpy as np
from filterpy.kalman import KalmanFilter

STD_POSITION = 1.0 / 20
STD_VELOCITY = 1.0 / 160
CHI2_95_4DOF = 9.4877  # gate on the squared Mahalanobis distance of a 4-d measurement


def new_box_filter(xyah: np.ndarray, dt: float) -> KalmanFilter:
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
    _set_noise(kf, h)
    return kf


# noise variances per unit of squared box height, and the aspect's, which does not scale
_Q_SCALED = np.diag(
    np.array([STD_POSITION, STD_POSITION, 0, STD_POSITION, STD_VELOCITY, STD_VELOCITY, 0, STD_VELOCITY]) ** 2
)
_Q_FIXED = np.diag(np.array([0, 0, 1e-2, 0, 0, 0, 1e-5, 0]) ** 2)
_R_SCALED = np.diag(np.array([STD_POSITION, STD_POSITION, 0, STD_POSITION]) ** 2)
_R_FIXED = np.diag(np.array([0, 0, 1e-1, 0]) ** 2)


def _set_noise(kf: KalmanFilter, h: float) -> None:
    kf.Q = _Q_SCALED * (h * h) + _Q_FIXED
    kf.R = _R_SCALED * (h * h) + _R_FIXED


def predict(kf: KalmanFilter) -> None:
    _set_noise(kf, float(max(kf.x[3, 0], 1.0)))
    kf.predict()


def update(kf: KalmanFilter, xyah: np.ndarray) -> None:
    _set_noise(kf, float(max(kf.x[3, 0], 1.0)))
    kf.update(xyah.reshape(4, 1))


def mahalanobis_sq(kf: KalmanFilter, measurements: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance of measurements (N, 4) from the filter's predicted box, with
    the measurement noise of the predicted box's height."""
    h = float(max(kf.x[3, 0], 1.0))
    S = kf.H @ kf.P @ kf.H.T + _R_SCALED * (h * h) + _R_FIXED
    d = measurements - (kf.H @ kf.x).ravel()
    return np.einsum("ij,jk,ik->i", d, np.linalg.inv(S), d)


def _stack(kfs: list[KalmanFilter]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = np.stack([kf.x[:, 0] for kf in kfs])
    P = np.stack([kf.P for kf in kfs])
    h = np.maximum(x[:, 3], 1.0)[:, None, None]
    return x, P, h * h


def predict_many(kfs: list[KalmanFilter]) -> None:
    """filterpy's predict for many filters at once: x = F x, P = F P F' + Q (Q from each box's height)."""
    if not kfs:
        return
    x, P, h2 = _stack(kfs)
    F = kfs[0].F
    Q = _Q_SCALED * h2 + _Q_FIXED
    x = x @ F.T
    P = F @ P @ F.T + Q
    for i, kf in enumerate(kfs):
        kf.x = x[i][:, None]
        kf.P = P[i]
        kf.Q = Q[i]


def update_many(kfs: list[KalmanFilter], measurements: np.ndarray) -> None:
    """filterpy's update (Joseph form) for many filters at once, one measurement (cx, cy, a, h) each."""
    if not kfs:
        return
    x, P, h2 = _stack(kfs)
    H = kfs[0].H
    R = _R_SCALED * h2 + _R_FIXED
    y = measurements - x @ H.T
    PHt = P @ H.T
    S = H @ PHt + R
    K = PHt @ np.linalg.inv(S)
    x = x + np.einsum("nij,nj->ni", K, y)
    I_KH = np.eye(8) - K @ H
    P = I_KH @ P @ np.transpose(I_KH, (0, 2, 1)) + K @ R @ np.transpose(K, (0, 2, 1))
    for i, kf in enumerate(kfs):
        kf.x = x[i][:, None]
        kf.P = P[i]
        kf.R = R[i]


def mahalanobis_sq_many(kfs: list[KalmanFilter], measurements: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance of each measurement (M, 4) from each filter's box: (N, M)."""
    if not kfs or len(measurements) == 0:
        return np.zeros((len(kfs), len(measurements)))
    x, P, h2 = _stack(kfs)
    H = kfs[0].H
    S = H @ P @ H.T + (_R_SCALED * h2 + _R_FIXED)
    d = measurements[None, :, :] - (x @ H.T)[:, None, :]
    return np.einsum("nmi,nij,nmj->nm", d, np.linalg.inv(S), d)
