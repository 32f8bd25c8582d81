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


def _set_noise(kf: KalmanFilter, h: float) -> None:
    q = np.array(
        [
            STD_POSITION * h,
            STD_POSITION * h,
            1e-2,
            STD_POSITION * h,
            STD_VELOCITY * h,
            STD_VELOCITY * h,
            1e-5,
            STD_VELOCITY * h,
        ]
    )
    kf.Q = np.diag(q**2)
    r = np.array([STD_POSITION * h, STD_POSITION * h, 1e-1, STD_POSITION * h])
    kf.R = np.diag(r**2)


def predict(kf: KalmanFilter) -> None:
    _set_noise(kf, float(max(kf.x[3, 0], 1.0)))
    kf.predict()


def update(kf: KalmanFilter, xyah: np.ndarray) -> None:
    _set_noise(kf, float(max(kf.x[3, 0], 1.0)))
    kf.update(xyah.reshape(4, 1))


def mahalanobis_sq(kf: KalmanFilter, measurements: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance of measurements (N, 4) from the filter's predicted box."""
    S = kf.H @ kf.P @ kf.H.T + kf.R
    d = measurements - (kf.H @ kf.x).ravel()
    return np.einsum("ij,jk,ik->i", d, np.linalg.inv(S), d)
