"""Unit quaternions and ZYX Euler angles of the realistic loop: the attitude the plant integrates, the IMU senses and
the estimator estimates (native/src/core/qc_rotation.c, operation for operation).

q = (w, x, y, z) rotates body vectors into the world frame (north, east, down; body x forward, y right, z down), with
R(q) = Rz(yaw) Ry(pitch) Rx(roll), the rotation of QuadrotorPlant's Euler angles:

    q(roll, pitch, yaw) = (cy cp cr + sy sp sr, cy cp sr - sy sp cr, cy sp cr + sy cp sr, sy cp cr - cy sp sr)
                          (c* = cos(*/2), s* = sin(*/2))
    R11 = 1 - 2 (y^2 + z^2)   R21 = 2 (x y + w z)   R31 = 2 (x z - w y)   R32 = 2 (y z + w x)   R33 = 1 - 2 (x^2 + y^2)
    roll = atan2(R32, R33)    pitch = atan2(-R31, sqrt(R11^2 + R21^2))    yaw = atan2(R21, R11)
    dq/dt = q * (0, omega) / 2                     (omega the body rates p, q, r; * the Hamilton product)
    exp(omega h / 2) = (cos(|omega| h / 2), sin(|omega| h / 2) omega / |omega|)    (the rotation of a held rate)

Euler angles from a quaternion are defined everywhere (at pitch = +-90 deg the split of roll and yaw is atan2's); the
yaw an output carries is unwrapped: the raw yaw plus the multiple of 2 pi that brings it nearest the last one, so
that it is continuous through +-180 deg. The world z axis in body coordinates is R^T e3 = (R31, R32, R33).
"""

from __future__ import annotations

import math

from fmu_src.control import portable_math as pmath

Quat = tuple[float, float, float, float]
TWO_PI = 6.283185307179586  # the double nearest 2 pi


def from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """The unit quaternion of ZYX Euler angles (rad)."""
    cr, sr = pmath.cos(0.5 * roll), pmath.sin(0.5 * roll)
    cp, sp = pmath.cos(0.5 * pitch), pmath.sin(0.5 * pitch)
    cy, sy = pmath.cos(0.5 * yaw), pmath.sin(0.5 * yaw)
    return (
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    )


def to_euler(q: Quat) -> tuple[float, float, float]:
    """Roll, pitch and the raw yaw in (-pi, pi] of a unit quaternion."""
    w, x, y, z = q
    r11 = 1.0 - 2.0 * (y * y + z * z)
    r21 = 2.0 * (x * y + w * z)
    r31 = 2.0 * (x * z - w * y)
    r32 = 2.0 * (y * z + w * x)
    r33 = 1.0 - 2.0 * (x * x + y * y)
    return pmath.atan2(r32, r33), pmath.atan2(-r31, math.sqrt(r11 * r11 + r21 * r21)), pmath.atan2(r21, r11)


def yaw_of(q: Quat) -> float:
    """The raw yaw in (-pi, pi] of a unit quaternion (the third angle of to_euler)."""
    w, x, y, z = q
    return pmath.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))


def down_in_body(q: Quat) -> tuple[float, float, float]:
    """The world z axis (down) in body coordinates, R^T e3 = (R31, R32, R33)."""
    w, x, y, z = q
    return 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)


def unwrap(raw: float, near: float) -> float:
    """raw + 2 pi n with n the integer that brings it nearest `near` (raw itself, every bit, when n = 0)."""
    n = math.floor((near - raw) / TWO_PI + 0.5)
    return raw if n == 0 else raw + n * TWO_PI


def wrap(angle: float) -> float:
    """An angle brought into [-pi, pi) by a multiple of 2 pi (itself, every bit, when it is already there)."""
    if -3.141592653589793 <= angle < 3.141592653589793:
        return angle
    return angle - TWO_PI * math.floor((angle + 3.141592653589793) / TWO_PI)


def normalized(q: Quat) -> Quat:
    """q / |q| (NaN for q = 0, as C's 0 / 0: a diverged state stays a non-finite state, refused after the step)."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n == 0.0:
        return (math.nan, math.nan, math.nan, math.nan)
    return (w / n, x / n, y / n, z / n)


def rate_product(q: Quat, p: float, r_q: float, r: float) -> Quat:
    """dq/dt = q * (0, p, q, r) / 2 for the body rates (p, r_q, r)."""
    w, x, y, z = q
    return (
        -0.5 * (x * p + y * r_q + z * r),
        0.5 * (w * p + y * r - z * r_q),
        0.5 * (w * r_q + z * p - x * r),
        0.5 * (w * r + x * r_q - y * p),
    )


def rotated(q: Quat, p: float, r_q: float, r: float, h: float) -> Quat:
    """q * exp(omega h / 2) for the body rates omega = (p, r_q, r) held over h: the exact attitude after h, normalised."""
    n = math.sqrt(p * p + r_q * r_q + r * r)
    if n == 0.0:
        return q
    half = 0.5 * n * h
    c = pmath.cos(half)
    s = pmath.sin(half) / n
    a, b, d = s * p, s * r_q, s * r
    w, x, y, z = q
    return normalized(
        (
            w * c - x * a - y * b - z * d,
            w * a + x * c + y * d - z * b,
            w * b - x * d + y * c + z * a,
            w * d + x * b - y * a + z * c,
        )
    )
