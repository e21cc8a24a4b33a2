"""Second-order Butterworth low-pass filter, per axis: PX4's D-term filter (LowPassFilter2p on the rate's derivative,
IMU_DGYRO_CUTOFF) and INDI's filter on the rate and the actuator feedback (Paparazzi's Butterworth2LowPass).

Both sources discretise the same analogue filter w^2 / (s^2 + sqrt(2) w s + w^2), w = 2 pi f_c, by the bilinear
transform prewarped at f_c. With K = tan(pi f_c h) and n = K^2 + sqrt(2) K + 1:

    b0 = K^2 / n,  b1 = 2 b0,  b2 = b0,  a1 = 2 (K^2 - 1) / n,  a2 = (K^2 - sqrt(2) K + 1) / n
    y_k = b0 u_k + b1 u_k-1 + b2 u_k-2 - a1 y_k-1 - a2 y_k-2

(Paparazzi's direct form I, filters/low_pass_filter.h; PX4 computes the same coefficients and runs them in direct
form II). A filter starts at rest at its first input (every history equal to it, as Paparazzi's
init_butterworth_2_low_pass with that value). f_c = 0 turns the filter off (PX4's "0 disables"): b0 = 1, the rest 0.
tan is sin / cos of the portable math; f_c must lie below the Nyquist frequency 1 / (2 h).
"""

from __future__ import annotations

import math

from . import portable_math as pmath
from .linalg3 import Vec3

SQRT2 = 1.4142135623730951  # 1 / Q of the Butterworth filter
PI = 3.141592653589793

Coefficients = tuple[float, float, float, float, float]  # b0, b1, b2, a1, a2


def coefficients(cutoff: float, h: float) -> Coefficients:
    """(b0, b1, b2, a1, a2) of the filter at cutoff [Hz] for the step h [s] (module docstring); cutoff = 0: off."""
    if not cutoff > 0.0:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    x = PI * cutoff * h
    k = pmath.sin(x) / pmath.cos(x)
    kk = k * k
    n = kk + SQRT2 * k + 1.0
    b0 = kk / n
    return (b0, 2.0 * b0, b0, 2.0 * (kk - 1.0) / n, (kk - SQRT2 * k + 1.0) / n)


def nyquist_error(name: str, cutoff: float, h: float) -> str | None:
    """The refusal of a cutoff at or above the Nyquist frequency of the step h (None if it lies below)."""
    if cutoff > 0.0 and not cutoff * h < 0.5:
        return (
            f"{name} = {cutoff:.6g} Hz is not below the Nyquist frequency 1/(2h) = {0.5 / h:.6g} Hz of the step "
            f"h = {h:.6g} s: lower it (0 turns the filter off)"
        )
    return None


class LowPass3:
    """Three independent filters (one per axis) with their inputs' and outputs' histories."""

    def __init__(self) -> None:
        self.started = False
        self.u1: Vec3 = (0.0, 0.0, 0.0)  # u_k-1
        self.u2: Vec3 = (0.0, 0.0, 0.0)  # u_k-2
        self.y1: Vec3 = (0.0, 0.0, 0.0)  # y_k-1
        self.y2: Vec3 = (0.0, 0.0, 0.0)  # y_k-2

    def output(self, c: Coefficients, u: Vec3) -> Vec3:
        """y_k from the input u_k, the histories unchanged (before the first input they are all u: at rest)."""
        b0, b1, b2, a1, a2 = c
        p1, p2, q1, q2 = (self.u1, self.u2, self.y1, self.y2) if self.started else (u, u, u, u)
        return (
            b0 * u[0] + b1 * p1[0] + b2 * p2[0] - a1 * q1[0] - a2 * q2[0],
            b0 * u[1] + b1 * p1[1] + b2 * p2[1] - a1 * q1[1] - a2 * q2[1],
            b0 * u[2] + b1 * p1[2] + b2 * p2[2] - a1 * q1[2] - a2 * q2[2],
        )

    def push(self, u: Vec3, y: Vec3) -> None:
        """Take u_k and its output y_k into the histories."""
        p1, q1 = (self.u1, self.y1) if self.started else (u, u)
        self.started = True
        self.u2, self.u1, self.y2, self.y1 = p1, u, q1, y

    def update(self, c: Coefficients, u: Vec3) -> Vec3:
        """output, then push: y_k, with the histories advanced."""
        y = self.output(c, u)
        self.push(u, y)
        return y

    def get_state(self) -> dict:
        """The histories as plain data (started as 0 or 1: a state holds numbers, fmu_src/fmu_state.py)."""
        return {"started": int(self.started), "u1": list(self.u1), "u2": list(self.u2), "y1": list(self.y1), "y2": list(self.y2)}

    def set_state(self, state: dict) -> None:
        """Restore get_state()'s data."""
        self.started = bool(state["started"])
        self.u1, self.u2, self.y1, self.y2 = (vec3(state[k]) for k in ("u1", "u2", "y1", "y2"))

    def finite(self) -> bool:
        """Whether every history is finite."""
        return all(math.isfinite(x) for v in (self.u1, self.u2, self.y1, self.y2) for x in v)


def vec3(values) -> Vec3:
    """Three floats from a sequence of three numbers (a restored state)."""
    a, b, c = values
    return (float(a), float(b), float(c))
