"""The four rotors of the realistic loop: where they sit, which way they spin, the torque they apply and its inverse
(native/src/core/qc_rotors.c, operation for operation). MultirotorPlant and RotorMixer share it.

Body axes x forward, y right, z down. Rotor i sits at arm length L in the direction psi_i (from x towards y) and
spins with sense c_i = +1 (counter-clockwise seen from above) or -1; rotors 1 and 3 spin counter-clockwise:

    X configuration (config = 0): psi = 45, 135, 225, 315 deg   (1 front right, 2 rear right, 3 rear left, 4 front left)
    + configuration (config = 1): psi = 0, 90, 180, 270 deg     (1 front, 2 right, 3 rear, 4 left)
    c = (+1, -1, +1, -1)

A rotor at speed w (rad/s) gives the thrust f = k_f w |w| along -z and the reaction torque c k_m w |w| about z (a
counter-clockwise rotor yaws the body clockwise seen from above, which is positive yaw); w |w| is w^2 for the
non-negative speeds of a real rotor and keeps the sign of a reversible one (the exact limit's negative thrust). With
per-rotor effectiveness eta_i (1: intact) the rotors apply

    T = sum eta_i f_i                       tau_x = sum ax_i eta_i f_i      ax_i = -L sin(psi_i)
    tau_z = sum c_i eta_i k_m w_i |w_i|     tau_y = sum ay_i eta_i f_i      ay_i =  L cos(psi_i)

and the rotors' angular momentum gives the gyroscopic torque J_r W (q, -p, 0), W = sum c_i w_i (J_r the inertia of
one rotor and its motor about the spin axis; zero leaves it out). The rows (1), ax, ay, c of the allocation are
orthogonal, so its inverse is the transpose scaled by each row's squared norm: the thrusts that give (T, tau) are

    f_i = T / 4 + bx_i tau_x + by_i tau_y + bz_i tau_z,   bx_i = ax_i / sum ax^2,  by_i = ay_i / sum ay^2,
                                                           bz_i = c_i k_f / (4 k_m)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

S45 = 0.7071067811865476  # sin(45 deg) = cos(45 deg), the double nearest sqrt(1/2)
SPIN = (1.0, -1.0, 1.0, -1.0)
# (sin psi_i, cos psi_i) of each configuration, exact for +
_DIRECTIONS = {
    0: ((S45, S45), (S45, -S45), (-S45, -S45), (-S45, S45)),
    1: ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)),
}
CONFIGS = {0: "X", 1: "+"}


@dataclass(frozen=True)
class Geometry:
    """The allocation of one vehicle: moment arms, spins, coefficients and the inverse rows."""

    ax: tuple[float, float, float, float]
    ay: tuple[float, float, float, float]
    bx: tuple[float, float, float, float]
    by: tuple[float, float, float, float]
    bz: tuple[float, float, float, float]
    k_f: float
    k_m: float


def geometry(config: int, arm: float, k_f: float, k_m: float) -> Geometry:
    """The allocation of a vehicle of this configuration (0: X, 1: +), arm length L (m) and rotor constants."""
    dirs = _DIRECTIONS[int(config)]
    ax = tuple(-arm * s for s, _ in dirs)
    ay = tuple(arm * c for _, c in dirs)
    sx = ((ax[0] * ax[0] + ax[1] * ax[1]) + ax[2] * ax[2]) + ax[3] * ax[3]
    sy = ((ay[0] * ay[0] + ay[1] * ay[1]) + ay[2] * ay[2]) + ay[3] * ay[3]
    kz = k_f / (4.0 * k_m)
    return Geometry(
        ax,  # type: ignore[arg-type]
        ay,  # type: ignore[arg-type]
        tuple(a / sx for a in ax),  # type: ignore[arg-type]
        tuple(a / sy for a in ay),  # type: ignore[arg-type]
        tuple(c * kz for c in SPIN),  # type: ignore[arg-type]
        k_f,
        k_m,
    )


def signed_square(w: float) -> float:
    """w |w|."""
    return w * abs(w)


def thrust_of(w: float, k_f: float) -> float:
    """The thrust k_f w |w| of a rotor at speed w."""
    return k_f * (w * abs(w))


def speed_for(f: float, k_f: float) -> float:
    """The speed whose thrust is f: sign(f) sqrt(|f| / k_f)."""
    s = math.sqrt(abs(f) / k_f)
    return -s if f < 0.0 else s


def applied(g: Geometry, w: list[float], eta: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """(T, tau_x, tau_y, tau_z) of the rotors at speeds w with effectiveness eta (N, N.m)."""
    t = tx = ty = tz = 0.0
    for i in range(4):
        u = eta[i] * (w[i] * abs(w[i]))
        f = g.k_f * u
        t = t + f
        tx = tx + g.ax[i] * f
        ty = ty + g.ay[i] * f
        tz = tz + SPIN[i] * (g.k_m * u)
    return t, tx, ty, tz


def hover_speed(mass: float, gravity: float, k_f: float) -> float:
    """The speed at which four rotors carry the weight m g."""
    return math.sqrt(mass * gravity / (4.0 * k_f))
