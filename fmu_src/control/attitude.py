"""Attitude kinematics of the controllers that fly: the plant's Euler angles as a unit quaternion and a rotation
matrix, the Euler-angle reference and its two derivatives as a body angular velocity and acceleration, and the
quaternion algebra their attitude errors use (docs/flying.md, "The reference on SO(3)").

Convention (the plant's, plant_models/quadrotor.py): Theta = (roll phi, pitch th, yaw psi) are ZYX Euler angles,
the body-to-world rotation is R = Rz(psi) Ry(th) Rx(phi), and dTheta/dt = E(Theta) Omega with E the paper's
matrix (2). Its inverse T = E^-1 gives the body rates of an Euler-angle motion, and its time derivative the body
angular acceleration:

    Omega  = T(Theta) dTheta,   T = [[1, 0, -s_th], [0, c_ph, s_ph c_th], [0, -s_ph, c_ph c_th]]
    dOmega = T(Theta) ddTheta + (dT/dt) dTheta:
      dp = ddphi - s_th ddpsi - c_th dth dpsi
      dq = c_ph ddth + s_ph c_th ddpsi - s_ph dphi dth + (c_ph c_th dphi - s_ph s_th dth) dpsi
      dr = -s_ph ddth + c_ph c_th ddpsi - c_ph dphi dth - (s_ph c_th dphi + c_ph s_th dth) dpsi

T is finite everywhere (E is singular at pitch = +-90 deg, T only loses rank there). Quaternions are Hamilton's
(w, x, y, z), body to world, q = qz(psi) qy(th) qx(phi):

    w = c_ph2 c_th2 c_ps2 + s_ph2 s_th2 s_ps2      x = s_ph2 c_th2 c_ps2 - c_ph2 s_th2 s_ps2
    y = c_ph2 s_th2 c_ps2 + s_ph2 c_th2 s_ps2      z = c_ph2 c_th2 s_ps2 - s_ph2 s_th2 c_ps2

(c_ph2 = cos(phi / 2) and so on), and R(q) is PX4's Dcm(Quaternion) (matrix/Dcm.hpp). A reference angular velocity
Omega_d of the reference frame R_d, seen in the body frame R, is R^T R_d Omega_d, and its time derivative along the
motion is R^T R_d dOmega_d - Omega x (R^T R_d Omega_d) (Lee, Leok and McClamroch 2010, the feed-forward of (11)).

Every function is written over scalars in the order the C twin (native/src/core/qc_attitude.c) repeats.
"""

from __future__ import annotations

from . import portable_math as pmath
from .linalg3 import Mat3, Vec3

Quat = tuple[float, float, float, float]


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """The unit quaternion of the ZYX Euler angles (module docstring)."""
    hr, hp, hy = 0.5 * roll, 0.5 * pitch, 0.5 * yaw
    sr, cr = pmath.sin(hr), pmath.cos(hr)
    sp, cp = pmath.sin(hp), pmath.cos(hp)
    sy, cy = pmath.sin(hy), pmath.cos(hy)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quat_mul(a: Quat, b: Quat) -> Quat:
    """The Hamilton product a b (PX4's Quaternion::operator*)."""
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


def quat_conj(q: Quat) -> Quat:
    """The conjugate, the inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def dcm(q: Quat) -> Mat3:
    """The rotation matrix (body to world) of a unit quaternion, PX4's Dcm(Quaternion)."""
    a, b, c, d = q
    aa, ab, ac, ad = a * a, a * b, a * c, a * d
    bb, bc, bd = b * b, b * c, b * d
    cc, cd, dd = c * c, c * d, d * d
    return (
        (aa + bb - cc - dd, 2.0 * (bc - ad), 2.0 * (ac + bd)),
        (2.0 * (bc + ad), aa - bb + cc - dd, 2.0 * (cd - ab)),
        (2.0 * (bd - ac), 2.0 * (ab + cd), aa - bb - cc + dd),
    )


def body_motion(ref: Vec3, dref: Vec3, ddref: Vec3) -> tuple[Vec3, Vec3]:
    """(Omega_d, dOmega_d): the body angular velocity and acceleration of the Euler-angle motion ref(t) with the
    rates dref and accelerations ddref (module docstring)."""
    sph, cph = pmath.sin(ref[0]), pmath.cos(ref[0])
    sth, cth = pmath.sin(ref[1]), pmath.cos(ref[1])
    dph, dth, dps = dref
    ddph, ddth, ddps = ddref
    cc, sc = cph * cth, sph * cth
    omega = (dph - sth * dps, cph * dth + sc * dps, -sph * dth + cc * dps)
    domega = (
        ddph - sth * ddps - cth * dth * dps,
        cph * ddth + sc * ddps - sph * dph * dth + (cc * dph - sph * sth * dth) * dps,
        -sph * ddth + cc * ddps - cph * dph * dth - (sc * dph + cph * sth * dth) * dps,
    )
    return omega, domega


def euler_error(theta: Vec3, ref: Vec3) -> Vec3:
    """Theta - Theta_d per axis: the e_roll/pitch/yaw outputs every law reports beside its own attitude error."""
    return (theta[0] - ref[0], theta[1] - ref[1], theta[2] - ref[2])


def relative(r: Mat3, r_d: Mat3) -> Mat3:
    """R^T R_d: the reference frame seen from the body frame."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = r
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = r_d
    return (
        (a00 * b00 + a10 * b10 + a20 * b20, a00 * b01 + a10 * b11 + a20 * b21, a00 * b02 + a10 * b12 + a20 * b22),
        (a01 * b00 + a11 * b10 + a21 * b20, a01 * b01 + a11 * b11 + a21 * b21, a01 * b02 + a11 * b12 + a21 * b22),
        (a02 * b00 + a12 * b10 + a22 * b20, a02 * b01 + a12 * b11 + a22 * b21, a02 * b02 + a12 * b12 + a22 * b22),
    )


def reference_in_body(rel: Mat3, omega: Vec3, omega_d: Vec3, domega_d: Vec3) -> tuple[Vec3, Vec3]:
    """(R^T R_d Omega_d, R^T R_d dOmega_d - Omega x R^T R_d Omega_d) with rel = R^T R_d: the reference's angular
    velocity in the body frame and its time derivative along the motion."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = rel
    w0, w1, w2 = omega_d
    a0, a1, a2 = domega_d
    v0 = m00 * w0 + m01 * w1 + m02 * w2
    v1 = m10 * w0 + m11 * w1 + m12 * w2
    v2 = m20 * w0 + m21 * w1 + m22 * w2
    o0, o1, o2 = omega
    return (v0, v1, v2), (
        m00 * a0 + m01 * a1 + m02 * a2 - (o1 * v2 - o2 * v1),
        m10 * a0 + m11 * a1 + m12 * a2 - (o2 * v0 - o0 * v2),
        m20 * a0 + m21 * a1 + m22 * a2 - (o0 * v1 - o1 * v0),
    )
