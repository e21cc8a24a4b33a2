"""The three controllers that fly against independent re-statements of their published equations (numpy, scipy),
on hand-checked steps, and the Euler-reference conversion against finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import butter
from scipy.spatial.transform import Rotation

from fmu_src.control import attitude as att
from fmu_src.control.butterworth import LowPass3, coefficients
from fmu_src.control.cascade_pid_law import (
    CascadeAttitudeGains,
    CascadePIDController,
    CascadeRateGains,
    TorqueAuthority,
    attitude_error,
)
from fmu_src.control.estimator import ControllerError
from fmu_src.control.geometric_law import GeometricController, GeometricGains
from fmu_src.control.indi_law import ActuatorFeedback, INDIController, INDIGains, NominalInertia

ZERO = (0.0, 0.0, 0.0)


def rot(euler) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) by scipy (intrinsic ZYX), independent of attitude.py."""
    return Rotation.from_euler("ZYX", [euler[2], euler[1], euler[0]]).as_matrix()


def vee(m: np.ndarray) -> np.ndarray:
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def hat(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def trajectory(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth Euler-angle motion and its exact first and second derivatives."""
    a, w, p = np.array([0.4, -0.3, 1.1]), np.array([1.3, 0.7, 2.1]), np.array([0.2, 1.0, -0.5])
    return a * np.sin(w * t + p), a * w * np.cos(w * t + p), -a * w * w * np.sin(w * t + p)


# -- the reference on SO(3) ----------------------------------------------------------------------------------


@pytest.mark.parametrize("euler", [(0.5, 0.5, 0.005), (-1.2, 0.3, 2.9), (0.0, 1.4, -3.0), (2.5, -0.9, 0.7)])
def test_quaternion_and_rotation_are_the_zyx_euler_angles(euler) -> None:
    """quat_from_euler and dcm give scipy's ZYX rotation (body to world), the plant's convention."""
    q = att.quat_from_euler(*euler)
    assert np.allclose(att.dcm(q), rot(euler), atol=1e-14)
    sx, sy, sz, sw = Rotation.from_euler("ZYX", [euler[2], euler[1], euler[0]]).as_quat()
    assert np.allclose(q, [sw, sx, sy, sz], atol=1e-15) or np.allclose(q, [-sw, -sx, -sy, -sz], atol=1e-15)


def test_euler_rates_map_through_the_plants_matrix() -> None:
    """Omega_d = T(Theta) dTheta inverts the plant's E(Theta) of eq. (2): E Omega_d gives dTheta back."""
    from fmu_src.control.linalg3 import euler_rate_matrix, matvec

    for t in np.linspace(0.0, 5.0, 11):
        th, dth, ddth = trajectory(t)
        omega, _ = att.body_motion(tuple(th), tuple(dth), tuple(ddth))
        assert np.allclose(matvec(euler_rate_matrix(th[0], th[1]), omega), dth, atol=1e-13)


def test_body_rate_and_acceleration_match_finite_differences() -> None:
    """Omega_d equals vee(R^T dR/dt) and dOmega_d the derivative of Omega_d, both by central differences of scipy's R."""
    d = 1e-5
    for t in np.linspace(0.1, 4.0, 8):
        th, dth, ddth = trajectory(t)
        omega, domega = att.body_motion(tuple(th), tuple(dth), tuple(ddth))
        r = rot(trajectory(t)[0])
        dr = (rot(trajectory(t + d)[0]) - rot(trajectory(t - d)[0])) / (2 * d)
        assert np.allclose(omega, vee(r.T @ dr), atol=1e-8)
        wp, _ = att.body_motion(*(tuple(x) for x in trajectory(t + d)))
        wm, _ = att.body_motion(*(tuple(x) for x in trajectory(t - d)))
        assert np.allclose(domega, (np.array(wp) - np.array(wm)) / (2 * d), atol=1e-7)


def test_reference_rate_in_the_body_frame_and_its_derivative() -> None:
    """R^T R_d Omega_d and its stated derivative R^T R_d dOmega_d - Omega x (R^T R_d Omega_d) match finite differences
    along a body motion R(t) and a reference motion R_d(t)."""
    d = 1e-5

    def body(t):  # a second motion for the body
        th, dth, ddth = trajectory(0.7 * t + 0.3)
        return th[::-1] * 0.8, dth[::-1] * 0.8 * 0.7, ddth[::-1] * 0.8 * 0.49

    def wr_at(t):
        b, db, ddb = body(t)
        ref = trajectory(t)
        rel = att.relative(att.dcm(att.quat_from_euler(*b)), att.dcm(att.quat_from_euler(*ref[0])))
        omega, _ = att.body_motion(tuple(b), tuple(db), tuple(ddb))
        od, dod = att.body_motion(*(tuple(x) for x in ref))
        return att.reference_in_body(rel, omega, od, dod)

    for t in (0.4, 1.7, 3.3):
        wr, ar = wr_at(t)
        assert np.allclose(ar, (np.array(wr_at(t + d)[0]) - np.array(wr_at(t - d)[0])) / (2 * d), atol=1e-7)


# -- the Butterworth filter ------------------------------------------------------------------------------------


@pytest.mark.parametrize(("fc", "h"), [(30.0, 0.001), (8.0, 0.001), (8.0, 1 / 512), (100.0, 0.004)])
def test_butterworth_coefficients_are_scipys(fc: float, h: float) -> None:
    """The filter's coefficients are scipy's second-order Butterworth design at the same cutoff and rate (bilinear,
    prewarped), and its output equals scipy's lfilter from rest."""
    b, a = butter(2, fc, fs=1.0 / h)
    b0, b1, b2, a1, a2 = coefficients(fc, h)
    assert np.allclose([b0, b1, b2], b, rtol=1e-12) and np.allclose([1.0, a1, a2], a, rtol=1e-12, atol=1e-15)
    f = LowPass3()
    u = np.sin(np.arange(200) * 0.37)
    f.update(coefficients(fc, h), ZERO)  # starts at rest at 0
    y = [f.update(coefficients(fc, h), (x, 0.0, 0.0))[0] for x in u]
    from scipy.signal import lfilter

    assert np.allclose(y, lfilter(b, a, u), atol=1e-13)


# -- the cascade: PX4's attitude error (Brescianini et al.) and rate PID ----------------------------------------


def px4_error(q, qd, w: float):
    r, rd = att.dcm(q), att.dcm(qd)
    return np.array(attitude_error(q, qd, r, rd, w))


def test_reduced_attitude_error_of_a_pure_yaw_error_is_weighted() -> None:
    """A pure yaw error psi gives e_q = (0, 0, 2 sin(w psi / 2)): the yaw weight w scales the rotation angle."""
    psi = 0.3
    q, qd = att.quat_from_euler(0.0, 0.0, 0.0), att.quat_from_euler(0.0, 0.0, psi)
    for w in (0.4, 1.0, 0.0):
        assert np.allclose(px4_error(q, qd, w), [0.0, 0.0, 2.0 * math.sin(w * psi / 2.0)], atol=1e-15)


def test_reduced_attitude_error_of_a_pure_tilt_error_ignores_the_weight() -> None:
    """A pure roll error a (same yaw) gives e_q = (2 sin(a / 2), 0, 0) whatever the yaw weight."""
    a = 0.2
    q, qd = att.quat_from_euler(0.0, 0.0, 0.7), att.quat_from_euler(a, 0.0, 0.7)
    for w in (0.4, 1.0, 0.0):
        assert np.allclose(px4_error(q, qd, w), [2.0 * math.sin(a / 2.0), 0.0, 0.0], atol=1e-15)


def test_full_weight_is_the_plain_quaternion_error() -> None:
    """With yaw weight 1, e_q is 2 vec(q^-1 q_d) (scipy's relative rotation, shortest), for constructed rotations."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 3)
        rel = (Rotation.from_euler("ZYX", a[::-1]).inv() * Rotation.from_euler("ZYX", b[::-1])).as_quat()  # x, y, z, w
        rel = rel if rel[3] >= 0 else -rel
        e = px4_error(att.quat_from_euler(*a), att.quat_from_euler(*b), 1.0)
        assert np.allclose(e, 2.0 * rel[:3], atol=1e-12)


def test_zero_yaw_weight_corrects_the_tilt_only() -> None:
    """With yaw weight 0, the rotation of the error carries the body's thrust axis exactly onto the desired one and
    is itself perpendicular to the thrust axis (no yaw component): tilt before yaw (Brescianini et al.)."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        a, b = rng.uniform(-0.8, 0.8, 3), rng.uniform(-0.8, 0.8, 3)
        e = px4_error(att.quat_from_euler(*a), att.quat_from_euler(*b), 0.0)
        s = np.linalg.norm(e) / 2.0
        axis = e / (2.0 * s)
        err = Rotation.from_rotvec(axis * 2.0 * math.asin(s))
        moved = rot(a) @ err.apply([0.0, 0.0, 1.0])
        assert np.allclose(moved, rot(b)[:, 2], atol=1e-12)
        assert abs(axis @ [0.0, 0.0, 1.0]) < 1e-12


def cascade(**kw) -> CascadePIDController:
    groups = (CascadeAttitudeGains, CascadeRateGains, TorqueAuthority)
    return CascadePIDController(*(g(**{k: v for k, v in kw.items() if k in g.__dataclass_fields__}) for g in groups))


def test_cascade_first_step_by_hand() -> None:
    """First step, at rest: Omega_sp = K_att e_q (+ the rate feed-forward), limited; u = K_p e + K_ff Omega_sp (no I
    yet, no D: the first difference is 0); tau = tau_max u; then I = i_factor K_i e h, by hand."""
    c = cascade(rate_ff_roll=0.05)
    h = 0.001
    roll = 0.3
    tau = c.step(0.0, h, (roll, 0.0, 0.0), ZERO, ZERO, (0.1, 0.0, 0.0), ZERO)
    e_q = 2.0 * math.sin(-roll / 2.0)  # rotation from the body to the reference: -0.3 rad about x
    sp = 6.5 * e_q + 0.1  # MC_ROLL_P e_q + the reference roll rate fed forward
    u = 0.15 * sp + 0.05 * sp
    assert c.rate_sp[0] == pytest.approx(sp, rel=1e-14)
    assert tau[0] == pytest.approx(3.4671743578615275 * u, rel=1e-14)
    f = 1.0 - (sp / math.radians(400.0)) ** 2
    assert c.integral[0] == pytest.approx(f * 0.2 * sp * h, rel=1e-14)


def test_cascade_limits_the_rate_set_point() -> None:
    """A large yaw error saturates the yaw rate set-point at MC_YAWRATE_MAX (200 deg/s)."""
    c = cascade()
    c.step(0.0, 0.001, (0.0, 0.0, 0.0), ZERO, (0.0, 0.0, 2.5), ZERO, ZERO)
    assert c.rate_sp[2] == pytest.approx(math.radians(200.0))


def test_cascade_derivative_on_the_measurement_through_the_filter() -> None:
    """The D term acts on the filtered difference quotient of the measured rate (not of the error): a rate step of
    0.01 rad/s gives -K_d tau_max b0 (0.01 / h) at that step."""
    c = cascade()
    h = 0.001
    c.step(0.0, h, ZERO, ZERO, ZERO, ZERO, ZERO)
    i0 = c.integral[0]
    tau = c.step(h, h, ZERO, (0.01, 0.0, 0.0), ZERO, ZERO, ZERO)
    b0 = butter(2, 30.0, fs=1.0 / h)[0][0]
    assert tau[0] == pytest.approx(3.4671743578615275 * (0.15 * -0.01 + i0 - 0.003 * b0 * 0.01 / h), rel=1e-12)


def test_cascade_integrator_anti_windup_and_limit() -> None:
    """A positively saturated axis (u >= 1) stops integrating positive errors; the integrator stays within its limit;
    at an error of 400 deg/s the integrator factor is 0."""
    c = cascade(rate_p_roll=1.0, rate_max_roll=20.0)
    c.step(0.0, 0.001, (-1.0, 0.0, 0.0), ZERO, ZERO, ZERO, ZERO)  # u = 1.0 * 6.5 * 2 sin(0.5) >> 1
    assert c.integral[0] == 0.0
    c = cascade(rate_i_roll=1e6, int_lim_roll=0.3)
    c.step(0.0, 0.001, (-0.01, 0.0, 0.0), ZERO, ZERO, ZERO, ZERO)
    assert c.integral[0] == 0.3
    c = cascade(rate_max_roll=math.radians(400.0), att_p_roll=100.0)
    c.step(0.0, 0.001, (-1.0, 0.0, 0.0), ZERO, ZERO, ZERO, ZERO)
    assert c.rate_sp[0] == pytest.approx(math.radians(400.0)) and c.integral[0] == 0.0


def test_cascade_refuses_a_cutoff_above_nyquist() -> None:
    """A D-term cutoff at or above 1/(2h) is refused at the step with a message naming it."""
    c = cascade(d_cutoff=600.0)
    with pytest.raises(ControllerError, match=r"d_cutoff = 600 Hz is not below the Nyquist frequency 1/\(2h\) = 500 Hz"):
        c.step(0.0, 0.001, ZERO, ZERO, ZERO, ZERO, ZERO)


# -- INDI ---------------------------------------------------------------------------------------------------------


def test_indi_increment_on_a_known_acceleration() -> None:
    """With the attitude on the reference, the rate ramping at a constant acceleration alpha and a constant applied
    torque tau0, the filtered acceleration converges to alpha and tau = tau0 + J_hat (-k_rate Omega - alpha), the INDI
    increment u = u_f + G^-1 (nu - Omega'_f) with G = J_hat^-1."""
    c = INDIController(INDIGains(), NominalInertia(), ActuatorFeedback(tau_source=1))
    h, alpha, tau0 = 0.001, np.array([2.0, -1.0, 0.5]), (0.3, -0.2, 0.1)
    for k in range(3000):
        w = tuple(alpha * k * h)
        tau = c.step(k * h, h, ZERO, w, ZERO, ZERO, ZERO, tau0)
    j = np.array([0.16, 0.16, 0.32])
    assert np.allclose(c.alpha_f, alpha, atol=1e-9)
    assert np.allclose(tau, np.array(tau0) + j * (-28.0 * np.array(w) - alpha), atol=1e-9)


def test_indi_step_is_the_increment_of_the_filtered_torque() -> None:
    """Each step's torque minus the filtered actuator feedback is J_hat (nu - alpha_f), with nu = k_att vec(q^-1 q_d)
    + k_rate (Omega_r - Omega) + alpha_r restated with scipy's rotations."""
    c = INDIController(INDIGains(), NominalInertia(), ActuatorFeedback())
    rng = np.random.default_rng(11)
    f = LowPass3()
    cf = coefficients(8.0, 0.001)
    last = ZERO
    for k in range(50):
        th, w, ref = rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3)
        dref, ddref = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        tf = np.array(f.update(cf, last))
        tau = np.array(c.step(k * 0.001, 0.001, tuple(th), tuple(w), tuple(ref), tuple(dref), tuple(ddref)))
        r, rd = rot(th), rot(ref)
        qe = (Rotation.from_matrix(r).inv() * Rotation.from_matrix(rd)).as_quat()
        qe = qe if qe[3] >= 0 else -qe
        od, dod = att.body_motion(tuple(ref), tuple(dref), tuple(ddref))
        wr = r.T @ rd @ np.array(od)
        ar = r.T @ rd @ np.array(dod) - np.cross(w, wr)
        nu = 600.0 * qe[:3] + 28.0 * (wr - w) + ar
        assert np.allclose(tau - tf, np.array([0.16, 0.16, 0.32]) * (nu - np.array(c.alpha_f)), atol=1e-10)
        last = tuple(tau)


# -- the geometric law ------------------------------------------------------------------------------------------


def test_lee_attitude_error_on_known_rotations() -> None:
    """e_R = 1/2 vee(R_d^T R - R^T R_d): (sin a, 0, 0) for a roll a against the identity, and numpy's restatement on
    random rotations; e_Omega = Omega - R^T R_d Omega_d."""
    c = GeometricController(GeometricGains(), NominalInertia())
    c.step(0.0, 0.001, (0.4, 0.0, 0.0), ZERO, ZERO, ZERO, ZERO)
    assert np.allclose(c.e_R, [math.sin(0.4), 0.0, 0.0], atol=1e-15)
    rng = np.random.default_rng(2)
    for _ in range(20):
        th, ref, w, dref = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        c.step(0.0, 0.001, tuple(th), tuple(w), tuple(ref), tuple(dref), ZERO)
        r, rd = rot(th), rot(ref)
        assert np.allclose(c.e_R, 0.5 * vee(rd.T @ r - r.T @ rd), atol=1e-14)
        od, _ = att.body_motion(tuple(ref), tuple(dref), ZERO)
        assert np.allclose(c.e_Omega, w - r.T @ rd @ np.array(od), atol=1e-14)


def test_lee_moment_is_the_published_law() -> None:
    """M = -k_R e_R - k_Omega e_Omega + Omega x J Omega - J (hat(Omega) R^T R_d Omega_d - R^T R_d dOmega_d), restated
    with numpy on random states and references."""
    g, jn = GeometricGains(k_R=3.0, k_W=1.5), NominalInertia(J_hat_x=0.2, J_hat_y=0.3, J_hat_z=0.4)
    c = GeometricController(g, jn)
    j = np.diag([0.2, 0.3, 0.4])
    rng = np.random.default_rng(9)
    for _ in range(20):
        th, ref, w = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3)
        dref, ddref = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        m = np.array(c.step(0.0, 0.001, tuple(th), tuple(w), tuple(ref), tuple(dref), tuple(ddref)))
        r, rd = rot(th), rot(ref)
        od, dod = (np.array(v) for v in att.body_motion(tuple(ref), tuple(dref), tuple(ddref)))
        e_r = 0.5 * vee(rd.T @ r - r.T @ rd)
        e_w = w - r.T @ rd @ od
        want = -3.0 * e_r - 1.5 * e_w + np.cross(w, j @ w) - j @ (hat(w) @ r.T @ rd @ od - r.T @ rd @ dod)
        assert np.allclose(m, want, atol=1e-13)


def test_lee_on_the_reference_gives_the_inverse_dynamics() -> None:
    """On the reference (R = R_d, Omega = Omega_d) the moment is the nominal rigid body's torque for the reference
    motion, J dOmega_d/dt + Omega_d x J Omega_d, with dOmega_d/dt by finite differences."""
    c = GeometricController(GeometricGains(), NominalInertia())
    j = np.diag([0.16, 0.16, 0.32])
    d = 1e-5
    for t in (0.3, 1.1, 2.6):
        th, dth, ddth = trajectory(t)
        od, _ = att.body_motion(tuple(th), tuple(dth), tuple(ddth))
        m = c.step(t, 0.001, tuple(th), od, tuple(th), tuple(dth), tuple(ddth))
        wp, _ = att.body_motion(*(tuple(x) for x in trajectory(t + d)))
        wm, _ = att.body_motion(*(tuple(x) for x in trajectory(t - d)))
        dw = (np.array(wp) - np.array(wm)) / (2 * d)
        assert np.allclose(m, j @ dw + np.cross(od, j @ np.array(od)), atol=1e-7)


# -- state and validation ------------------------------------------------------------------------------------------

MAKERS = {
    "cascade": cascade,
    "indi": lambda: INDIController(INDIGains(), NominalInertia(), ActuatorFeedback()),
    "geometric": lambda: GeometricController(GeometricGains(), NominalInertia()),
}


@pytest.mark.parametrize("law", sorted(MAKERS))
def test_a_restored_state_replays_the_same_steps(law: str) -> None:
    """get_state after some steps, set_state into a fresh controller: both continue with the same bits."""
    a, b = MAKERS[law](), MAKERS[law]()
    rng = np.random.default_rng(4)
    inputs = [tuple(tuple(rng.uniform(-0.5, 0.5, 3)) for _ in range(5)) for _ in range(40)]
    for k, x in enumerate(inputs[:20]):
        a.step(k * 0.001, 0.001, *x)
    b.set_state(a.get_state())
    for k, x in enumerate(inputs[20:], start=20):
        assert a.step(k * 0.001, 0.001, *x) == b.step(k * 0.001, 0.001, *x)


@pytest.mark.parametrize(
    ("group", "kw", "text"),
    [
        (CascadeAttitudeGains, {"yaw_weight": 1.5}, "yaw_weight = 1.5: must be in [0, 1]"),
        (CascadeRateGains, {"rate_i_pitch": -0.1}, "rate_i_pitch = -0.1 1/rad: must be finite and >= 0"),
        (TorqueAuthority, {"tau_max_z": 0.0}, "tau_max_z = 0.0 N.m: must be finite and > 0"),
        (INDIGains, {"filt_cutoff": math.nan}, "filt_cutoff = nan Hz: must be finite and > 0"),
        (NominalInertia, {"J_hat_y": -1.0}, "J_hat_y = -1.0 kg.m2: must be finite and > 0"),
        (ActuatorFeedback, {"tau_source": 2}, "tau_source = 2: must be 0 (commanded torque) or 1 (applied torque)"),
        (GeometricGains, {"k_W": math.inf}, "k_W = inf N.m.s: must be finite and > 0"),
    ],
)
def test_a_parameter_out_of_range_is_named(group, kw, text) -> None:
    """Each group's validate() refuses a value out of range with one line naming the parameter, value and range."""
    with pytest.raises(ValueError) as exc:
        group(**kw).validate()
    assert str(exc.value) == text


@pytest.mark.parametrize("law", sorted(MAKERS))
def test_a_refused_step_leaves_the_core_as_it_was(law: str) -> None:
    """A step whose torque is not finite raises ControllerError naming the time, and the core is unchanged."""
    c = MAKERS[law]()
    for k in range(5):
        c.step(k * 0.001, 0.001, (0.1, 0.2, 0.3), (0.1, 0.0, -0.1), ZERO, ZERO, ZERO)
    before = c.get_state()
    with pytest.raises(ControllerError, match=r"^t = 0.005 s: torque became non-finite"):
        c.step(0.005, 0.001, (0.1, 0.2, 0.3), (1e308, 0.0, 0.0), ZERO, ZERO, ZERO)
    assert c.get_state() == before
