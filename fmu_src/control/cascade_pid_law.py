"""Cascaded attitude P and rate PID controller: the structure of PX4's mc_att_control and mc_rate_control.

Attitude (PX4 AttitudeControl::update, after Brescianini, Hehn and D'Andrea, "Nonlinear quadrocopter attitude
control", ETH Zurich technical report, 2013), with q, q_d the quaternions of Theta and Theta_d (attitude.py):

    e_z, e_z_d = third columns of R(q), R(q_d)             (thrust axes)
    q_red = q_tilt(e_z -> e_z_d) q                          (the desired attitude reached by tilting alone)
    q_mix = canonical(q_red^-1 q_d) = (cos a, 0, 0, sin a)  (the yaw left over), a = atan2(q_mix_z, q_mix_w)
    q_w = q_red (cos(w a), 0, 0, sin(w a))                  (w = yaw_weight: yaw de-prioritised)
    e_q = 2 vec(canonical(q^-1 q_w))
    Omega_sp = K_att e_q + ff_rate R^T R_d Omega_d, K_att = att_p_scale (P_roll, P_pitch, P_yaw / w), each axis
               limited to +-rate_max

PX4 writes the yaw angle as acos(q_mix_w) and asin(q_mix_z); for the canonical q_mix (w >= 0) both equal atan2's
a, which needs no clamp. PX4 feeds forward a yaw-rate set-point; here the reference's whole body rate (the
project's notes on the controllers that fly say why). Rate (PX4 RateControl::update, normalised torque u, PX4's sign
of the D term):

    e = Omega_sp - Omega
    alpha = LPF_2(d_cutoff)((Omega_k - Omega_k-1) / h)      (PX4 VehicleAngularVelocity: the D-term filter)
    u = K_p e + I - K_d alpha + K_ff Omega_sp,  K_p = rate_p_scale (P_roll, P_pitch, P_yaw)
    tau = tau_max u                                        (per axis: the torque authority of the vehicle)

then the integrator (RateControl::updateIntegral): a positively saturated axis (u >= 1) integrates no positive
error, a negatively saturated one (u <= -1) no negative error (PX4 takes these flags from the control allocator; on
this loop saturation is the normalised torque beyond the authority), i_factor = max(0, 1 - (e / 400 deg/s)^2),
I <- clamp(I + i_factor K_i e h, +-int_lim), kept only when finite. Order in a step t_k -> t_k + h: tau_k from
the state at t_k, then the integrator and the rate history advance (no direct feedthrough).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from . import portable_math as pmath
from .attitude import Quat, body_motion, dcm, euler_error, quat_conj, quat_from_euler, quat_mul, relative
from .butterworth import LowPass3, coefficients, nyquist_error, vec3
from .estimator import ControllerError, check_nonnegative, check_positive, check_torque
from .laws import ControlLaw
from .linalg3 import Mat3, Vec3
from .paramspec import par
from .varspec import out

FLT_EPSILON = 1.1920928955078125e-07  # PX4's canonical(): the first component beyond it fixes the sign
I_RATE = 6.981317007977318  # 400 deg/s in rad/s, PX4's integrator-factor scale
TILT_EPS = 1e-5  # PX4's thresholds for the 180-degree tilt corner case


@dataclass(frozen=True)
class CascadeAttitudeGains:
    """The attitude loop (PX4 mc_att_control parameters, v1.13.3 defaults; rates in rad/s)."""

    att_p_roll: float = par(6.5, "1/s", "roll attitude P gain (PX4 MC_ROLL_P = 6.5); >= 0", 0.0, tunable=True)
    att_p_pitch: float = par(6.5, "1/s", "pitch attitude P gain (PX4 MC_PITCH_P = 6.5); >= 0", 0.0, tunable=True)
    att_p_yaw: float = par(2.8, "1/s", "yaw attitude P gain (PX4 MC_YAW_P = 2.8); >= 0", 0.0, tunable=True)
    yaw_weight: float = par(0.4, "1", "yaw weight of the attitude error (PX4 MC_YAW_WEIGHT = 0.4)", 0.0, 1.0, tunable=True)
    rate_max_roll: float = par(3.839724354387525, "rad/s", "roll rate limit (MC_ROLLRATE_MAX 220 deg/s); > 0", 0.0, tunable=True)
    rate_max_pitch: float = par(
        3.839724354387525, "rad/s", "pitch rate limit (MC_PITCHRATE_MAX 220 deg/s); > 0", 0.0, tunable=True
    )
    rate_max_yaw: float = par(3.490658503988659, "rad/s", "yaw rate limit (MC_YAWRATE_MAX 200 deg/s); > 0", 0.0, tunable=True)
    ff_rate: float = par(1.0, "1", "weight of the reference body rate fed forward", 0.0, 1.0, tunable=True)
    att_p_scale: float = par(1.0, "1", "common factor of the three attitude P gains (the free gain); > 0", 0.0, tunable=True)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its range."""
        for name in ("att_p_roll", "att_p_pitch", "att_p_yaw"):
            check_nonnegative(name, getattr(self, name), "1/s")
        if not (math.isfinite(self.yaw_weight) and 0.0 <= self.yaw_weight <= 1.0):
            raise ValueError(f"yaw_weight = {self.yaw_weight!r}: must be in [0, 1]")
        for name in ("rate_max_roll", "rate_max_pitch", "rate_max_yaw"):
            check_positive(name, getattr(self, name), "rad/s")
        if not (math.isfinite(self.ff_rate) and 0.0 <= self.ff_rate <= 1.0):
            raise ValueError(f"ff_rate = {self.ff_rate!r}: must be in [0, 1]")
        check_positive("att_p_scale", self.att_p_scale, "1")


@dataclass(frozen=True)
class CascadeRateGains:
    """The rate loop on the normalised torque (PX4 mc_rate_control parameters, v1.13.3 defaults)."""

    rate_p_roll: float = par(0.15, "s/rad", "roll rate P gain (PX4 MC_ROLLRATE_P = 0.15); >= 0", 0.0, tunable=True)
    rate_i_roll: float = par(0.2, "1/rad", "roll rate I gain (PX4 MC_ROLLRATE_I = 0.2); >= 0", 0.0, tunable=True)
    rate_d_roll: float = par(0.003, "s2/rad", "roll rate D gain (PX4 MC_ROLLRATE_D = 0.003); >= 0", 0.0, tunable=True)
    rate_ff_roll: float = par(0.0, "s/rad", "roll rate feed-forward (PX4 MC_ROLLRATE_FF = 0); >= 0", 0.0, tunable=True)
    int_lim_roll: float = par(0.3, "1", "roll rate integrator limit (PX4 MC_RR_INT_LIM = 0.3); >= 0", 0.0, tunable=True)
    rate_p_pitch: float = par(0.15, "s/rad", "pitch rate P gain (PX4 MC_PITCHRATE_P = 0.15); >= 0", 0.0, tunable=True)
    rate_i_pitch: float = par(0.2, "1/rad", "pitch rate I gain (PX4 MC_PITCHRATE_I = 0.2); >= 0", 0.0, tunable=True)
    rate_d_pitch: float = par(0.003, "s2/rad", "pitch rate D gain (PX4 MC_PITCHRATE_D = 0.003); >= 0", 0.0, tunable=True)
    rate_ff_pitch: float = par(0.0, "s/rad", "pitch rate feed-forward (PX4 MC_PITCHRATE_FF = 0); >= 0", 0.0, tunable=True)
    int_lim_pitch: float = par(0.3, "1", "pitch rate integrator limit (PX4 MC_PR_INT_LIM = 0.3); >= 0", 0.0, tunable=True)
    rate_p_yaw: float = par(0.2, "s/rad", "yaw rate P gain (PX4 MC_YAWRATE_P = 0.2); >= 0", 0.0, tunable=True)
    rate_i_yaw: float = par(0.1, "1/rad", "yaw rate I gain (PX4 MC_YAWRATE_I = 0.1); >= 0", 0.0, tunable=True)
    rate_d_yaw: float = par(0.0, "s2/rad", "yaw rate D gain (PX4 MC_YAWRATE_D = 0); >= 0", 0.0, tunable=True)
    rate_ff_yaw: float = par(0.0, "s/rad", "yaw rate feed-forward (PX4 MC_YAWRATE_FF = 0); >= 0", 0.0, tunable=True)
    int_lim_yaw: float = par(0.3, "1", "yaw rate integrator limit (PX4 MC_YR_INT_LIM = 0.3); >= 0", 0.0, tunable=True)
    d_cutoff: float = par(30.0, "Hz", "D-term low-pass cutoff (PX4 IMU_DGYRO_CUTOFF = 30 Hz); 0: off", 0.0, tunable=True)
    rate_p_scale: float = par(1.0, "1", "common factor of the three rate P gains (the free gain); > 0", 0.0, tunable=True)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its range."""
        units = (("rate_p", "s/rad"), ("rate_i", "1/rad"), ("rate_d", "s2/rad"), ("rate_ff", "s/rad"), ("int_lim", "1"))
        for axis in ("roll", "pitch", "yaw"):
            for name, unit in units:
                check_nonnegative(f"{name}_{axis}", getattr(self, f"{name}_{axis}"), unit)
        check_nonnegative("d_cutoff", self.d_cutoff, "Hz")
        check_positive("rate_p_scale", self.rate_p_scale, "1")


@dataclass(frozen=True)
class TorqueAuthority:
    """The torque of a normalised torque of 1 per axis: PX4's rate loop outputs u in [-1, 1], tau = tau_max u. The
    defaults are the torque authority of the realistic loop's paper vehicle (X, arm 0.25 m, hover at half of the
    maximum thrust, k_m / k_f = 0.025 m): m g arm / sqrt(2) about x and y, m g k_m / k_f about z (docs/flying.md)."""

    tau_max_x: float = par(3.4671743578615275, "N.m", "roll torque of u = 1: the vehicle's authority; > 0", 0.0, tunable=True)
    tau_max_y: float = par(3.4671743578615275, "N.m", "pitch torque of u = 1: the vehicle's authority; > 0", 0.0, tunable=True)
    tau_max_z: float = par(0.4903325, "N.m", "yaw torque of u = 1: the vehicle's authority; > 0", 0.0, tunable=True)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its range."""
        for name in ("tau_max_x", "tau_max_y", "tau_max_z"):
            check_positive(name, getattr(self, name), "N.m")


def canonical(q: Quat) -> Quat:
    """PX4's Quaternion::canonical(): the sign that makes the first component beyond FLT_EPSILON positive."""
    for c in q:
        if c > FLT_EPSILON:
            return q
        if c < -FLT_EPSILON:
            return (-q[0], -q[1], -q[2], -q[3])
    return q


def reduced_attitude(q: Quat, qd: Quat, ez: Vec3, ezd: Vec3) -> Quat:
    """q_red: the desired attitude reached from q by tilting its thrust axis ez onto ezd (PX4's Quaternion(src, dst)
    times q); q_d itself in the 180-degree corner case, as PX4."""
    c0, c1, c2 = ez[1] * ezd[2] - ez[2] * ezd[1], ez[2] * ezd[0] - ez[0] * ezd[2], ez[0] * ezd[1] - ez[1] * ezd[0]
    dot = ez[0] * ezd[0] + ez[1] * ezd[1] + ez[2] * ezd[2]
    if math.sqrt(c0 * c0 + c1 * c1 + c2 * c2) < TILT_EPS and dot < 0.0:
        return qd
    w = dot + math.sqrt((ez[0] * ez[0] + ez[1] * ez[1] + ez[2] * ez[2]) * (ezd[0] * ezd[0] + ezd[1] * ezd[1] + ezd[2] * ezd[2]))
    n = math.sqrt(w * w + c0 * c0 + c1 * c1 + c2 * c2)
    t = (w / n, c0 / n, c1 / n, c2 / n)
    if abs(t[1]) > 1.0 - TILT_EPS or abs(t[2]) > 1.0 - TILT_EPS:
        return qd
    return quat_mul(t, q)


def attitude_error(q: Quat, qd: Quat, r: Mat3, rd: Mat3, yaw_weight: float) -> Vec3:
    """e_q = 2 vec(canonical(q^-1 q_w)), q_w the desired attitude with its yaw error weighted (module docstring);
    r, rd = R(q), R(q_d)."""
    ez = (r[0][2], r[1][2], r[2][2])
    ezd = (rd[0][2], rd[1][2], rd[2][2])
    q_red = reduced_attitude(q, qd, ez, ezd)
    mix = canonical(quat_mul(quat_conj(q_red), qd))
    a = yaw_weight * pmath.atan2(mix[3], mix[0])
    qw = quat_mul(q_red, (pmath.cos(a), 0.0, 0.0, pmath.sin(a)))
    e = canonical(quat_mul(quat_conj(q), qw))
    return (2.0 * e[1], 2.0 * e[2], 2.0 * e[3])


def clamp(x: float, lo: float, hi: float) -> float:
    """PX4's math::constrain."""
    return lo if x < lo else (hi if x > hi else x)


class CascadePIDController:
    """PX4's attitude P and rate PID on the Euler-angle measurements and reference of this project's loop."""

    estimator = None  # a law of its own: it estimates neither theta nor a lumped term
    theta_used: Vec3 = (0.0, 0.0, 0.0)
    lumped_hat: Vec3 = (0.0, 0.0, 0.0)

    def __init__(self, att: CascadeAttitudeGains, rate: CascadeRateGains, authority: TorqueAuthority) -> None:
        self.retune(att, rate, authority)
        self.rate_lpf = LowPass3()  # the D-term filter on the rate's difference quotient
        self.omega_prev: Vec3 | None = None  # Omega_k-1 (None before the first step)
        self.integral: Vec3 = (0.0, 0.0, 0.0)  # I, normalised torque
        self.tau: Vec3 = (0.0, 0.0, 0.0)
        self.e_theta: Vec3 = (0.0, 0.0, 0.0)
        self.rate_sp: Vec3 = (0.0, 0.0, 0.0)

    def retune(self, att: CascadeAttitudeGains, rate: CascadeRateGains, authority: TorqueAuthority) -> None:
        """New gains (validated); the filter's coefficients follow at the next step."""
        for group in (att, rate, authority):
            group.validate()
        self.att, self.rate, self.authority = att, rate, authority
        self._h = -1.0
        self._c = coefficients(0.0, 1.0)

    def _rate_setpoint(self, theta: Vec3, ref: Vec3, dref: Vec3, ddref: Vec3) -> Vec3:
        """Omega_sp of the attitude loop (module docstring)."""
        a = self.att
        q, qd = quat_from_euler(theta[0], theta[1], theta[2]), quat_from_euler(ref[0], ref[1], ref[2])
        r, rd = dcm(q), dcm(qd)
        e = attitude_error(q, qd, r, rd, a.yaw_weight)
        s = a.att_p_scale
        kyaw = a.att_p_yaw / a.yaw_weight if a.yaw_weight > 1e-4 else a.att_p_yaw  # PX4 undoes the weight's scaling
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = relative(r, rd)
        (w0, w1, w2), _ = body_motion(ref, dref, ddref)
        f = a.ff_rate
        return (
            clamp(s * a.att_p_roll * e[0] + f * (m00 * w0 + m01 * w1 + m02 * w2), -a.rate_max_roll, a.rate_max_roll),
            clamp(s * a.att_p_pitch * e[1] + f * (m10 * w0 + m11 * w1 + m12 * w2), -a.rate_max_pitch, a.rate_max_pitch),
            clamp(s * kyaw * e[2] + f * (m20 * w0 + m21 * w1 + m22 * w2), -a.rate_max_yaw, a.rate_max_yaw),
        )

    def _difference(self, t: float, h: float, omega: Vec3) -> Vec3:
        """The D-term's input: the rate's difference quotient (the filter's coefficients for h, refused above Nyquist)."""
        g = self.rate
        if h != self._h:
            why = nyquist_error("d_cutoff", g.d_cutoff, h)
            if why is not None:
                raise ControllerError(f"t = {t:.6g} s: {why}")
            self._h, self._c = h, coefficients(g.d_cutoff, h)
        p = self.omega_prev if self.omega_prev is not None else omega
        return ((omega[0] - p[0]) / h, (omega[1] - p[1]) / h, (omega[2] - p[2]) / h)

    def step(
        self,
        t: float,
        h: float,
        theta: Vec3,
        omega: Vec3,
        ref: Vec3,
        dref: Vec3,
        ddref: Vec3,
        extra: Sequence[float] | None = None,
    ) -> Vec3:
        """tau_k from the measurements at t_k, then the integrator and the rate history advance to t_k + h (module
        docstring); on a ControllerError the core is as it was."""
        sp = self._rate_setpoint(theta, ref, dref, ddref)
        dq = self._difference(t, h, omega)
        acc = self.rate_lpf.output(self._c, dq)
        g, v = self.rate, self.authority
        ps = g.rate_p_scale
        kp = (ps * g.rate_p_roll, ps * g.rate_p_pitch, ps * g.rate_p_yaw)
        ki = (g.rate_i_roll, g.rate_i_pitch, g.rate_i_yaw)
        kd = (g.rate_d_roll, g.rate_d_pitch, g.rate_d_yaw)
        kff = (g.rate_ff_roll, g.rate_ff_pitch, g.rate_ff_yaw)
        lim = (g.int_lim_roll, g.int_lim_pitch, g.int_lim_yaw)
        tmax = (v.tau_max_x, v.tau_max_y, v.tau_max_z)
        err = (sp[0] - omega[0], sp[1] - omega[1], sp[2] - omega[2])
        u = tuple(kp[i] * err[i] + self.integral[i] - kd[i] * acc[i] + kff[i] * sp[i] for i in range(3))
        tau = (tmax[0] * u[0], tmax[1] * u[1], tmax[2] * u[2])
        check_torque(t, tau)
        self.rate_lpf.push(dq, acc)
        self.omega_prev = omega
        self.integral = tuple(integrate(self.integral[i], err[i], u[i], ki[i], lim[i], h) for i in range(3))
        self.tau, self.rate_sp = tau, sp
        self.e_theta = euler_error(theta, ref)
        return tau

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """The law's own outputs: the rate set-point and the integrator (normalised torque)."""
        return (*self.rate_sp, *self.integral)

    def catch_up(self, extra: Sequence[float]) -> None:
        """Nothing waits for the next step's inputs (the law has none of its own)."""

    def get_state(self) -> dict:
        """The complete internal state as plain data."""
        return {
            "rate_lpf": self.rate_lpf.get_state(),
            "omega_prev": None if self.omega_prev is None else list(self.omega_prev),
            "integral": list(self.integral),
            "tau": list(self.tau),
            "e_theta": list(self.e_theta),
            "rate_sp": list(self.rate_sp),
        }

    def set_state(self, state: dict) -> None:
        """Restore get_state()'s data (the filter's coefficients are recomputed at the next step)."""
        self.rate_lpf.set_state(state["rate_lpf"])
        self.omega_prev = None if state["omega_prev"] is None else vec3(state["omega_prev"])
        self.integral, self.tau = vec3(state["integral"]), vec3(state["tau"])
        self.e_theta, self.rate_sp = vec3(state["e_theta"]), vec3(state["rate_sp"])
        self._h = -1.0


def integrate(integral: float, err: float, u: float, ki: float, lim: float, h: float) -> float:
    """One axis of PX4's RateControl::updateIntegral (module docstring)."""
    if u >= 1.0 and err > 0.0:  # positively saturated: no further positive integration
        err = 0.0
    if u <= -1.0 and err < 0.0:
        err = 0.0
    f = err / I_RATE
    f = 1.0 - f * f
    if f < 0.0:
        f = 0.0
    rate_i = integral + f * ki * err * h
    return clamp(rate_i, -lim, lim) if math.isfinite(rate_i) else integral


# The law of PX4's cascade: no estimator; its own outputs are the rate set-point and the integrator.
CASCADE_PID = ControlLaw(
    "cascaded attitude P and rate PID",
    CascadePIDController,
    (CascadeAttitudeGains, CascadeRateGains, TorqueAuthority),
    outputs=(
        *(out(f"rate_sp_{a}", "rad/s", f"rate set-point about body {a} of the attitude loop (limited)") for a in "xyz"),
        *(out(f"rate_int_{a}", "1", f"rate-loop integrator about body {a} (normalised torque)") for a in "xyz"),
    ),
)
