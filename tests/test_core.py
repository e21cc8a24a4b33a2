"""Core mathematics without FMI: plant integration, USDE lag, algebraic loop, ESO, reference, estimator laws."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmu_src.control.adaptive import AdaptiveLaw, AdaptiveParams
from fmu_src.control.controllers import CONTROLLERS
from fmu_src.control.eso import ESOEstimator, ESOParams, discretize
from fmu_src.control.estimator import ControllerError
from fmu_src.control.linalg3 import SingularMatrixError, euler_rate_matrix, euler_rate_matrix_dot, solve_i_plus_r_diag
from fmu_src.control.usde import USDEFilters, USDEParams
from plant_models.quadrotor import PlantError, PlantParams, QuadrotorCore, derivative, lumped_g1
from plant_models.reference import ReferenceParams, evaluate


def test_solve_i_plus_r_diag_matches_numpy():
    """The exact 3x3 solve of (I + R diag(theta_hat)) tau = b agrees with numpy.linalg.solve."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        roll, pitch = rng.uniform(-1.2, 1.2, 2)
        d = rng.uniform(-0.5, 10, 3)
        b = rng.normal(size=3)
        r = euler_rate_matrix(roll, pitch)
        x = solve_i_plus_r_diag(r, tuple(d), tuple(b))
        expected = np.linalg.solve(np.eye(3) + np.array(r) @ np.diag(d), b)
        assert np.allclose(x, expected, rtol=1e-10, atol=1e-12)


def test_singular_algebraic_loop_raises():
    """theta_hat = -1 at level attitude makes I + R diag(theta_hat) singular: an error, not Inf."""
    r = euler_rate_matrix(0.0, 0.0)
    with pytest.raises(SingularMatrixError):
        solve_i_plus_r_diag(r, (-1.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def test_rate_matrix_derivative_matches_finite_difference():
    """dR/dt from euler_rate_matrix_dot equals a central finite difference of R along a path."""

    def path(t):
        return 0.3 * math.sin(t), 0.4 * math.cos(0.7 * t)

    t, eps = 0.9, 1e-6
    (r0, p0), (r1, p1) = path(t - eps), path(t + eps)
    fd = (np.array(euler_rate_matrix(r1, p1)) - np.array(euler_rate_matrix(r0, p0))) / (2 * eps)
    roll, pitch = path(t)
    droll, dpitch = 0.3 * math.cos(t), -0.28 * math.sin(0.7 * t)
    assert np.allclose(euler_rate_matrix_dot(roll, pitch, droll, dpitch), fd, atol=1e-8)


def test_g1_decomposition_is_exact():
    """x2' = G1 + R diag(theta) tau + tau holds exactly with G1 as defined (docs/design.md section 3)."""
    p = PlantParams()
    rng = np.random.default_rng(3)
    for t in (1.0, 45.0):
        x = [0.3, -0.4, 0.2, *rng.normal(size=3)]
        tau = tuple(rng.normal(size=3))
        dx = derivative(p, t, x, tau, (p.J_x0, p.J_y0, p.J_z0) if t < p.t_switch else (p.J_x1, p.J_y1, p.J_z1))
        r = np.array(euler_rate_matrix(x[0], x[1]))
        rdot = np.array(euler_rate_matrix_dot(x[0], x[1], dx[0], dx[1]))
        x2dot = rdot @ np.array(x[3:]) + r @ np.array(dx[3:])
        jj = np.array((p.J_x0, p.J_y0, p.J_z0) if t < p.t_switch else (p.J_x1, p.J_y1, p.J_z1))
        theta = 1 / jj - 1
        rhs = np.array(lumped_g1(p, t, x, tau)) + r @ (theta * np.array(tau)) + np.array(tau)
        assert np.allclose(x2dot, rhs, atol=1e-12)


def _ivp_reference(p: PlantParams, torque, h: float, n: int) -> np.ndarray:
    """solve_ivp (rtol 1e-10) with the torque held per step and the step split at the switch."""
    x = np.array([p.roll0, p.pitch0, p.yaw0, p.p0, p.q0, p.r0])
    out = [x.copy()]
    for k in range(n):
        t0, t1 = k * h, (k + 1) * h
        tau = torque(t0)
        cuts = [t0, p.t_switch, t1] if t0 < p.t_switch < t1 else [t0, t1]
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            jj = (p.J_x0, p.J_y0, p.J_z0) if a < p.t_switch else (p.J_x1, p.J_y1, p.J_z1)
            sol = solve_ivp(
                lambda t, y, tau=tau, jj=jj: derivative(p, t, list(y), tau, jj),
                (a, b),
                x,
                method="DOP853",
                rtol=1e-10,
                atol=1e-13,
            )
            x = sol.y[:, -1]
        out.append(x.copy())
    return np.array(out)


def test_plant_core_matches_solve_ivp_across_switch():
    """The RK4 plant core at default substeps stays within 1e-8 rad of solve_ivp across the inertia switch."""
    p = PlantParams(t_switch=0.5, dist_amp=0.02)
    h, n = 1e-3, 1000

    def torque(t):
        return (0.05 * math.sin(3 * t), 0.04 * math.cos(2 * t), 0.03 * math.sin(t))

    core = QuadrotorCore(p)
    ours = [list(core.x)]
    for k in range(n):
        core.step(k * h, h, torque(k * h))
        ours.append(list(core.x))
    ref = _ivp_reference(p, torque, h, n)
    assert np.max(np.abs(np.array(ours)[:, :3] - ref[:, :3])) < 1e-8


def test_plant_stops_at_the_euler_singularity():
    """Driving pitch past pitch_limit raises PlantError naming time and angle, never a non-finite state."""
    core = QuadrotorCore(PlantParams(dist_amp=0.0, roll0=0.0, pitch0=0.0, yaw0=0.0))
    with pytest.raises(PlantError, match=r"t = .* s: pitch = .* deg"):
        for k in range(5000):
            core.step(k * 1e-3, 1e-3, (0.0, 0.5, 0.0))
    assert all(math.isfinite(v) for v in core.x)


def test_usde_estimate_is_a_first_order_lag_of_g1():
    """With G2 known exactly (here zero), G1_hat follows G1/(k s + 1) to discretization error, second order in h."""
    k = 0.01

    def g1(t):
        return (math.sin(2 * t) + 0.3 * math.cos(7 * t), 0.5 * math.cos(3 * t), 0.2 * math.sin(11 * t))

    def g1_integral(t):  # antiderivative of g1, for exact samples of x2
        return (-math.cos(2 * t) / 2 + 0.3 * math.sin(7 * t) / 7, 0.5 * math.sin(3 * t) / 3, -0.2 * math.cos(11 * t) / 11)

    def tau(t):
        return (0.3 * math.sin(5 * t), -0.2 * math.cos(4 * t), 0.1)

    t_end = 2.0
    lag = solve_ivp(
        lambda t, z: [(g1(t)[i] - z[i]) / k for i in range(3)],
        (0, t_end),
        [0, 0, 0],
        method="DOP853",
        rtol=1e-11,
        atol=1e-13,
        dense_output=True,
    ).sol
    errors = []
    for h in (1e-3, 5e-4):
        f = USDEFilters(USDEParams(k=k))
        x20 = np.array([0.1, -0.2, 0.05])
        held = np.zeros(3)  # integral of the held torque
        n = int(round(t_end / h))
        worst = 0.0
        for j in range(n):
            t = j * h
            # x2' = G1 + tau with tau held over each step (as in the loop): exact samples.
            x2 = tuple(x20 + np.array(g1_integral(t)) - np.array(g1_integral(0.0)) + held)
            est = f.estimate(x2)
            if t >= 5 * k:  # past the start-up of the lag
                worst = max(worst, float(np.max(np.abs(np.array(est) - lag(t)))))
            u = tau(t)
            f.advance(h, x2, u, None)
            held += h * np.array(u)
        errors.append(worst)
    # On a signal of amplitude ~1: the zero-order-hold update of x2_f would be off by about h/(2k) = 5 %.
    assert errors[0] < 1e-4
    assert 3.2 < errors[0] / errors[1] < 4.8  # second order in h: it is discretization error


def test_usde_zero_order_hold_matches_its_closed_form():
    """x2_hold = 0 filters x2 by x2_f <- a x2_f + (1 - a) x2_prev (c = 0): its closed form, the estimate off by h/(2k)."""
    k, h, n = 0.01, 1e-3, 400
    a = math.exp(-h / k)

    def x2_of(t):
        return (math.sin(2 * t) + 0.3 * math.cos(7 * t), 0.5 * math.cos(3 * t) - 0.1, 0.2 * math.sin(11 * t) + t)

    zoh, foh = USDEFilters(USDEParams(k=k, x2_hold=0)), USDEFilters(USDEParams(k=k))
    samples = [np.array(x2_of(j * h)) for j in range(n)]
    zero = (0.0, 0.0, 0.0)
    ratios = []
    for j, x2 in enumerate(samples):
        est0, est1 = np.array(zoh.estimate(tuple(x2))), np.array(foh.estimate(tuple(x2)))
        # closed form: x2_f(t_j) = a^j x2_0 + sum_{i<j} a^(j-1-i) (1 - a) x2_i
        closed = a**j * samples[0] + sum(a ** (j - 1 - i) * (1 - a) * samples[i] for i in range(j))
        assert np.allclose(zoh.x2_f, closed, rtol=0, atol=1e-12)
        if j * h >= 10 * k:  # zero-order hold ~ a delay h/2: (x2 - x2_f)/k grows by the factor 1 + h/(2k)
            ratios.append((est0 - est1) / est1)
        zoh.advance(h, tuple(x2), zero, None)
        foh.advance(h, tuple(x2), zero, None)
    r = np.concatenate(ratios)
    assert abs(float(np.median(r)) - h / (2 * k)) < 0.1 * h / (2 * k)


def test_usde_x2_hold_is_refused_outside_0_and_1():
    """x2_hold = 2 is refused with a message naming x2_hold."""
    with pytest.raises(ValueError, match="x2_hold = 2"):
        USDEFilters(USDEParams(x2_hold=2))


def test_adaptive_law_uses_phi_transpose_and_projects():
    """theta_hat' = Gamma diag(tau) R^T e_Omega (phi^T e), then clamped into [theta_min, theta_max]."""
    p = AdaptiveParams(Gamma=2.0, theta_hat0_x=1.0, theta_hat0_y=1.0, theta_hat0_z=1.0)
    law = AdaptiveLaw(p)
    r = euler_rate_matrix(0.2, 0.3)
    tau, e = (0.5, -0.4, 0.3), (0.1, 0.2, -0.3)
    law.advance(0.01, r, tau, e)
    expected = np.array([1.0] * 3) + 0.01 * 2.0 * np.diag(tau) @ np.array(r).T @ np.array(e)
    assert np.allclose(law.theta_hat, expected, atol=1e-15)
    law.advance(1e6, r, tau, e)  # a huge step saturates at the bounds
    assert all(p.lower[i] <= law.theta_hat[i] <= p.upper[i] for i in range(3))
    assert law.theta_hat[0] in (p.lower[0], p.upper[0])


def test_eso_discretisation_is_exact():
    """The ESO transition matrices equal expm of the continuous system (scipy)."""
    from scipy.linalg import expm

    w0, h = 100.0, 1e-3
    a = np.array([[-2 * w0, 1.0], [-w0 * w0, 0.0]])
    b = np.array([[2 * w0, 1.0], [w0 * w0, 0.0]])
    m = expm(np.block([[a, b], [np.zeros((2, 4))]]) * h)
    phi, gam = discretize(w0, h)
    assert np.allclose(np.array(phi).reshape(2, 2), m[:2, :2], rtol=1e-12, atol=1e-12)
    assert np.allclose(np.array(gam).reshape(2, 2), m[:2, 2:], rtol=1e-10, atol=1e-12)


def test_eso_converges_to_a_constant_disturbance():
    """With x2' = Dw + tau and constant Dw, the ESO estimate converges to Dw."""
    est = ESOEstimator(ESOParams(omega0=100.0))
    h, dw, x2 = 1e-3, (0.7, -0.3, 0.2), [0.0, 0.0, 0.0]
    for _ in range(2000):
        est.lumped(tuple(x2))
        tau = (0.1, 0.0, -0.1)
        est.advance(h, None, tuple(x2), tau, (0.0, 0.0, 0.0))
        x2 = [x2[i] + h * (dw[i] + tau[i]) for i in range(3)]
    # Within the discretisation error of sampling a ramping x2 (about h w0 / 10 relative).
    assert np.allclose(est.dw_hat, dw, rtol=2e-3, atol=0)


def test_reference_derivatives_are_consistent():
    """For every mode, the reference rate and acceleration are the time derivatives of the angle."""
    for mode in (0, 1, 2):
        p = ReferenceParams(mode=mode, t_step=0.5, t_rise=1.0)
        for t in (0.2, 0.8, 1.3, 3.0):
            eps = 1e-6
            a0, _, _ = evaluate(p, t - eps)
            a1, _, _ = evaluate(p, t + eps)
            _, v, acc = evaluate(p, t)
            _, v0, _ = evaluate(p, t - eps)
            _, v1, _ = evaluate(p, t + eps)
            assert np.allclose((np.array(a1) - a0) / (2 * eps), v, atol=1e-6)
            assert np.allclose((np.array(v1) - v0) / (2 * eps), acc, atol=1e-5)


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_controller_parameter_validation(name):
    """Every controller refuses a non-positive gain (backstepping's k_Omega, else its law's free gain) with a message
    naming the parameter."""
    kind = CONTROLLERS[name]
    gain = "k_Omega" if any(p.name == "k_Omega" for p in kind.parameters()) else kind.free_gain.name
    with pytest.raises(ValueError, match=gain):
        kind.build({gain: 0.0})


def test_theta_bounds_validation():
    """theta_min >= theta_max is refused, naming both parameters."""
    with pytest.raises(ValueError, match="theta_min_y .* theta_max_y"):
        CONTROLLERS["AdaptiveUSDEController"].build({"theta_min_y": 10.0, "theta_max_y": 10.0, "theta_hat0_y": 10.0})


def test_singular_loop_is_a_controller_error():
    """A controller whose theta_hat reaches -1 reports a ControllerError naming theta_hat, not a NaN torque."""
    ctrl = CONTROLLERS["AdaptiveUSDEController"].build(
        {"theta_min_x": -5.0, "theta_hat0_x": -1.0, "theta_min_y": -5.0, "theta_min_z": -5.0}
    )
    with pytest.raises(ControllerError, match="theta_hat"):
        ctrl.step(0.0, 1e-3, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
