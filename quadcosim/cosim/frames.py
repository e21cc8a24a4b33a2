"""Euler-angle kinematics over whole records (numpy, row by row): x2 = R(Theta) v, as the metrics and the study use it."""

from __future__ import annotations

import numpy as np


def rate_matrix_apply(roll: np.ndarray, pitch: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(Theta) v for every row, with R the Euler-rate matrix of eq. (2) at that row's (roll, pitch) (the vectorised
    fmu_src/control/linalg3.euler_rate_matrix, tan(pitch) from numpy) and v rows x 3 in body axes."""
    sph, cph, tth, sec = np.sin(roll), np.cos(roll), np.tan(pitch), 1.0 / np.cos(pitch)
    return np.stack(
        [
            v[:, 0] + sph * tth * v[:, 1] + cph * tth * v[:, 2],
            cph * v[:, 1] - sph * v[:, 2],
            sph * sec * v[:, 1] + cph * sec * v[:, 2],
        ],
        axis=1,
    )
