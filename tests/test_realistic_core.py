"""The realistic loop's Python cores without FMI, against independent references: scipy's rotations and solve_ivp for
the plant, hand-worked allocations for the mixer, Allan deviations for the IMU, convergence for the estimator (core
tier)."""

from __future__ import annotations

import math
import random
import struct

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from fmu_src.control.controllers import CONTROLLERS
from plant_models import rotation, rotors
from plant_models.attitude_estimator import EstimatorCore, EstimatorParams
from plant_models.imu import ADEV_PEAK, ImuCore, ImuParams
from plant_models.mixer import MixerCore, MixerParams, allocate
from plant_models.multirotor import MultirotorCore, MultirotorError, MultirotorParams
from plant_models.quadrotor import PlantParams, QuadrotorCore, disturbance
from plant_models.reference import ReferenceParams, evaluate
from plant_models.vehicles import IMUS, VEHICLES, hover_fraction, preset_values, torque_authority

H = 1e-3
WIDE = {"tau_m": 0.0, "w_min": -1.0e5, "w_max": 1.0e5}  # the exact limit: w = command, reversible, no limits


def bits(values) -> list[int]:
    return [struct.unpack("<Q", struct.pack("<d", float(v)))[0] for v in values]


# -- rotations ---------------------------------------------------------------------------------------------------


def test_quaternions_and_euler_angles_are_scipys() -> None:
    """from_euler is scipy's ZYX rotation (scalar first), to_euler inverts it to 1e-12 rad, and the held-rate rotation
    equals composing with scipy's rotation vector omega h."""
    rng = random.Random(1)
    for _ in range(500):
        roll, pitch, yaw = rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        q = rotation.from_euler(roll, pitch, yaw)
        x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
        assert np.allclose(q, (w, x, y, z), atol=1e-15) or np.allclose(q, (-w, -x, -y, -z), atol=1e-15)
        back = rotation.to_euler(q)
        assert max(abs(back[0] - roll), abs(back[1] - pitch), abs(back[2] - yaw)) < 1e-12
        om = [rng.uniform(-20, 20) for _ in range(3)]
        r = Rotation.from_quat([q[1], q[2], q[3], q[0]]) * Rotation.from_rotvec(np.array(om) * H)
        x, y, z, w = r.as_quat()
        got = rotation.rotated(q, *om, H)
        assert min(np.abs(np.subtract(got, (w, x, y, z))).max(), np.abs(np.add(got, (w, x, y, z))).max()) < 1e-14


def test_yaw_unwraps_and_angles_wrap() -> None:
    """unwrap picks the turn nearest the last yaw (raw itself, bit for bit, on the same turn); wrap maps into [-pi, pi)."""
    assert rotation.unwrap(3.1, 9.3) == pytest.approx(3.1 + 2 * math.pi)
    assert rotation.unwrap(-3.1, 3.1) == pytest.approx(-3.1 + 2 * math.pi)
    assert bits([rotation.unwrap(-0.0, 0.2)]) == bits([-0.0])
    assert rotation.wrap(math.pi) == pytest.approx(-math.pi)
    assert rotation.wrap(7.0) == pytest.approx(7.0 - 2 * math.pi)
    assert bits([rotation.wrap(-0.0)]) == bits([-0.0])


# -- the plant -------------------------------------------------------------------------------------------------


def _reference_rhs(p: MultirotorParams, cmd: list[float]):
    """The plant's equations for solve_ivp, written here from the module docstring: state (q, omega, w)."""
    g = rotors.geometry(p.config, p.arm, p.k_f, p.k_m)
    c = [min(max(v, p.w_min), p.w_max) for v in cmd]

    def rhs(t, y):
        q, om, w = y[0:4], y[4:7], y[7:11]
        jj = np.array([p.J_x0, p.J_y0, p.J_z0] if t < p.t_switch else [p.J_x1, p.J_y1, p.J_z1])
        eta = np.ones(4) if t < p.t_fault else np.array([p.eta_1, p.eta_2, p.eta_3, p.eta_4])
        u = eta * w * np.abs(w)
        f = p.k_f * u
        tau = np.array([np.dot(g.ax, f), np.dot(g.ay, f), np.dot(rotors.SPIN, p.k_m * u)])
        big_w = np.dot(rotors.SPIN, w)
        tau += p.J_r * big_w * np.array([om[1], -om[0], 0.0])
        domega = (-np.cross(om, jj * om) + tau + np.array(disturbance(p, t))) / jj
        wq, xq, yq, zq = q
        dq = 0.5 * np.array(
            [
                -xq * om[0] - yq * om[1] - zq * om[2],
                wq * om[0] + yq * om[2] - zq * om[1],
                wq * om[1] + zq * om[0] - xq * om[2],
                wq * om[2] + xq * om[1] - yq * om[0],
            ]
        )
        dw = (np.array(c) - w) / p.tau_m
        return np.concatenate([dq, domega, dw])

    return rhs


def test_plant_matches_solve_ivp() -> None:
    """300 steps of random held speed commands, a 20 ms motor, gyroscopic torque, the disturbance, the inertia switch
    and a rotor fault inside the run: attitude, rates and rotor speeds within 1e-9 of scipy's DOP853 at rtol 1e-12."""
    p = MultirotorParams(tau_m=0.02, J_r=3e-4, t_switch=0.1005, t_fault=0.2003, eta_3=0.6, roll0=0.3, pitch0=-0.4, p0=0.5)
    core = MultirotorCore(p)
    y = np.array([*core.x, *core.w])
    rng = random.Random(5)
    for k in range(300):
        cmd = [rng.uniform(300, 1000) for _ in range(4)]
        t0, t1 = k * H, (k + 1) * H
        cuts = [t0, *[s for s in (p.t_switch, p.t_fault) if t0 < s < t1], t1]
        for a, b in zip(cuts, cuts[1:], strict=False):
            y = solve_ivp(_reference_rhs(p, cmd), (a, b), y, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
        y[0:4] /= np.linalg.norm(y[0:4])
        core.step(t0, H, cmd)
    assert np.abs(np.array(core.x) - y[0:7]).max() < 1e-9
    assert np.abs(np.array(core.w) - y[7:11]).max() < 1e-7


def test_motor_without_lag_gives_the_command_and_the_limits_clamp() -> None:
    """tau_m = 0: each rotor's speed after a step is its command, bit for bit, clamped into [w_min, w_max]."""
    core = MultirotorCore(MultirotorParams(tau_m=0.0, w_min=100.0, w_max=900.0))
    for k, cmd in enumerate(([612.25, 50.0, 950.0, 100.0], [-3.0, 899.999, 1e4, 333.0])):
        core.step(k * H, H, cmd)
        assert bits(core.w) == bits([min(max(c, 100.0), 900.0) for c in cmd])


def test_fault_removes_thrust_from_its_time() -> None:
    """From t_fault rotor 2 delivers eta_2 of its thrust and reaction torque; before it, all of it."""
    p = MultirotorParams(tau_m=0.0, t_fault=0.0105, eta_2=0.7)
    core = MultirotorCore(p)
    for k in range(10):
        core.step(k * H, H, [700.0] * 4)
    before = core.rotor_output()
    core.step(0.010, H, [700.0] * 4)
    after = core.rotor_output()
    f = p.k_f * 700.0**2
    assert before[0] == pytest.approx(4 * f) and after[0] == pytest.approx(3.7 * f)
    assert after[3] == pytest.approx(0.3 * p.k_m * 700.0**2)  # rotor 2 spins clockwise: its loss yaws the body positive


def test_plant_flies_through_pitch_ninety_and_yaw_through_pi() -> None:
    """A constant pitch rate carries the plant through pitch = 90 deg with no error (the Euler plant stops there), and a
    yaw rate carries the yaw output continuously past 180 deg."""
    w = rotors.hover_speed(2.0, 9.80665, 9.80665e-6)
    still = {"J_x0": 1e3, "J_y0": 1e3, "J_z0": 1e3, "dist_amp": 0.0, "roll0": 0.0, "tau_m": 0.0}
    core = MultirotorCore(MultirotorParams(**still, pitch0=1.4, yaw0=0.0, q0=1.0))
    pitches = []
    for k in range(400):
        core.step(k * H, H, [w] * 4)
        pitches.append(core.euler()[1])
    assert max(pitches) > 1.5703 and pitches[-1] < 1.4 and all(map(math.isfinite, pitches))
    core = MultirotorCore(MultirotorParams(**still, pitch0=0.0, yaw0=3.0, r0=1.0))
    yaws = []
    for k in range(600):
        core.step(k * H, H, [w] * 4)
        yaws.append(core.euler()[2])
    assert max(abs(b - a) for a, b in zip(yaws, yaws[1:], strict=False)) < 0.002 and yaws[-1] == pytest.approx(3.6, abs=1e-9)


def test_non_finite_command_is_refused_with_time_and_rotor() -> None:
    """A NaN speed command stops the step with the time, the rotor and the value; the state stays as it was."""
    core = MultirotorCore(MultirotorParams())
    before = core.get_state()
    with pytest.raises(MultirotorError, match=r"^t = 0\.5 s: the speed command w_cmd_3 = nan rad/s is not finite$"):
        core.step(0.5, H, [700.0, 700.0, math.nan, 700.0])
    assert core.get_state() == before


def test_exact_limit_reproduces_the_euler_angle_loop() -> None:
    """The paper's controller on the mixer and the quaternion plant at their exact limits (tau_m = 0, no rotor limits,
    reversible rotors) with a perfect IMU and the estimator bypassed to the truth flies the attitude of the Euler-angle
    loop to 1e-9 rad over 10 s (the limit's whole difference is quaternion against Euler integration)."""
    kind, rp = CONTROLLERS["AdaptiveUSDEController"], ReferenceParams()
    ideal_c, real_c = kind.build(), kind.build()
    ideal = QuadrotorCore(PlantParams())
    plant, mixer = MultirotorCore(MultirotorParams(**WIDE)), MixerCore(MixerParams(w_min=-1.0e5, w_max=1.0e5))
    imu, est = ImuCore(ImuParams()), EstimatorCore(EstimatorParams(mode=1))
    worst = 0.0
    for k in range(10000):
        t = k * H
        ref = evaluate(rp, t)
        worst = max(worst, *(abs(a - b) for a, b in zip(ideal.x[0:3], plant.euler(), strict=True)))
        ideal.step(t, H, ideal_c.step(t, H, tuple(ideal.x[0:3]), tuple(ideal.x[3:6]), *ref))
        m = imu.step(t, H, plant.x[4:7], plant.x[0:4])
        o = est.step(t, H, m[0:3], m[3:6], m[6], list(plant.euler()))
        tau = real_c.step(t, H, tuple(o[0:3]), tuple(o[3:6]), *ref)
        cmd = mixer.step(t, list(tau), 0.0, plant.w)
        assert mixer.saturated == 0.0
        plant.step(t, H, cmd)
    assert worst < 1e-9


# -- the mixer ------------------------------------------------------------------------------------------------------


def test_allocation_by_hand() -> None:
    """X configuration, L = 0.25 m: T alone gives T/4 per rotor; +1 N.m of roll takes 1/(4 L sin 45) from the right
    rotors (1, 2) and gives it to the left (3, 4); pitch and yaw likewise; the rotors then deliver exactly the demand."""
    g = rotors.geometry(0, 0.25, 1e-5, 2.5e-7)
    d = 1.0 / (4 * 0.25 * rotors.S45)
    f, changed = allocate(g, [0.0, 0.0, 0.0], 20.0, 0.0, 10.0)
    assert f == [5.0] * 4 and not changed
    f, _ = allocate(g, [1.0, 0.0, 0.0], 20.0, 0.0, 10.0)
    assert f == pytest.approx([5 - d, 5 - d, 5 + d, 5 + d])
    f, _ = allocate(g, [0.0, 1.0, 0.0], 20.0, 0.0, 10.0)
    assert f == pytest.approx([5 + d, 5 - d, 5 - d, 5 + d])
    f, _ = allocate(g, [0.0, 0.0, 0.1], 20.0, 0.0, 10.0)
    assert f == pytest.approx([5 + 1.0, 5 - 1.0, 5 + 1.0, 5 - 1.0])  # 0.1 / (4 k_m / k_f) = 1 N per rotor
    tau = [0.7, -0.4, 0.05]
    f, _ = allocate(g, tau, 18.0, 0.0, 10.0)
    w = [rotors.speed_for(x, 1e-5) for x in f]
    assert rotors.applied(g, w, (1, 1, 1, 1)) == pytest.approx((18.0, *tau), rel=1e-12)
    plus = rotors.geometry(1, 0.25, 1e-5, 2.5e-7)
    f, _ = allocate(plus, [1.0, 0.0, 0.0], 20.0, 0.0, 10.0)
    assert f == pytest.approx([5.0, 3.0, 5.0, 7.0])  # + layout: only the right (2) and left (4) rotors roll


def test_desaturation_keeps_roll_and_pitch_then_yaw_then_thrust() -> None:
    """Beyond the limits: thrust gives way first (roll, pitch and yaw exact), then yaw (roll and pitch exact), and a
    roll-pitch demand beyond every rotor's range is scaled as a whole, its direction kept, with no yaw."""
    g = rotors.geometry(0, 0.25, 1e-5, 2.5e-7)

    def delivered(tau, thrust):
        f, changed = allocate(g, tau, thrust, 0.0, 10.0)
        assert all(0.0 <= x <= 10.0 for x in f)
        return rotors.applied(g, [rotors.speed_for(x, 1e-5) for x in f], (1, 1, 1, 1)), changed

    (t, tx, ty, tz), changed = delivered([1.0, 0.5, 0.1], 38.0)  # near full thrust: thrust reduced
    assert changed and t < 38.0 and (tx, ty, tz) == pytest.approx((1.0, 0.5, 0.1), rel=1e-9)
    (t, tx, ty, tz), changed = delivered([2.0, 1.5, 0.4], 20.0)  # yaw demand too large: yaw reduced
    assert changed and (tx, ty) == pytest.approx((2.0, 1.5), rel=1e-9) and 0.0 < tz < 0.4
    (t, tx, ty, tz), changed = delivered([6.0, 3.0, 0.2], 20.0)  # roll-pitch beyond the range: scaled, no yaw
    assert changed and tx / ty == pytest.approx(2.0) and tx < 6.0 and tz == pytest.approx(0.0, abs=1e-12)
    assert max(abs(v) for v in allocate(g, [6.0, 3.0, 0.2], 20.0, 0.0, 10.0)[0]) == pytest.approx(10.0)


def test_mixer_delays_commands_and_measures_the_delivered_torque() -> None:
    """delay = 3: the commands of k - 3, hover before the run; the delivered thrust and torque are the measured speeds'
    through the mixer's own rotor constants; the hover command holds the vehicle's weight."""
    m = MixerCore(MixerParams(delay=3))
    hover = rotors.hover_speed(2.0, 9.80665, 9.80665e-6)
    outs = [m.step(k * H, [0.01 * k, 0.0, 0.0], 0.0, [hover, hover, 650.0, 700.0]) for k in range(8)]
    assert outs[:3] == [[hover] * 4] * 3
    fresh = MixerCore(MixerParams())
    assert outs[5] == fresh.step(0.0, [0.02, 0.0, 0.0], 0.0, [hover] * 4)
    g = rotors.geometry(0, 0.25, 9.80665e-6, 2.4516625e-7)
    assert m.applied == rotors.applied(g, [hover, hover, 650.0, 700.0], (1, 1, 1, 1))
    assert fresh.applied[0] == pytest.approx(2.0 * 9.80665)


# -- the IMU -----------------------------------------------------------------------------------------------------


def allan(y: np.ndarray, h: float, taus: list[float]) -> list[float]:
    """Overlapping Allan deviation of samples y (interval h) at averaging times taus."""
    c = np.concatenate([[0.0], np.cumsum(y)])
    out = []
    for tau in taus:
        m = int(round(tau / h))
        avg = (c[m:] - c[:-m]) / m
        d = avg[m:] - avg[:-m]
        out.append(float(np.sqrt(0.5 * np.mean(d * d))))
    return out


def test_polar_normals_are_standard_and_independent() -> None:
    """The polar method's pairs: 20 000 draws per component with mean 0 and variance 1 within four standard errors, the
    two components and successive draws uncorrelated, and draw k a function of (key, k) alone."""
    from plant_models.noise import polar, stream_key

    key = stream_key(3, 0)
    z = np.array([polar(key, k) for k in range(20000)])
    n = len(z)
    for col in (z[:, 0], z[:, 1]):
        assert abs(col.mean()) < 4 / math.sqrt(n) and abs(col.var() - 1.0) < 4 * math.sqrt(2 / n)
        assert abs(np.mean(col[1:] * col[:-1])) < 4 / math.sqrt(n)
    assert abs(np.mean(z[:, 0] * z[:, 1])) < 4 / math.sqrt(n)
    assert [polar(key, k) for k in (7, 3)] == [tuple(z[7]), tuple(z[3])]


def test_perfect_imu_passes_the_rates_and_measures_gravity() -> None:
    """With every parameter at its default the gyro is the rate, bit for bit, the accelerometer -g R^T e3 (-g on z when
    level) and the heading the attitude's yaw."""
    imu = ImuCore(ImuParams())
    rng = random.Random(3)
    for k in range(200):
        om = [rng.uniform(-5, 5), -0.0, 5e-324]
        roll, pitch, yaw = rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3)
        out = imu.step(k * H, H, om, list(rotation.from_euler(roll, pitch, yaw)))
        assert bits(out[0:3]) == bits(om)
        want = 9.80665 * np.array([math.sin(pitch), -math.sin(roll) * math.cos(pitch), -math.cos(roll) * math.cos(pitch)])
        assert np.allclose(out[3:6], want, atol=1e-13) and out[6] == pytest.approx(yaw, abs=1e-12)
    assert ImuCore(ImuParams()).step(0.0, H, [0.0] * 3, [1.0, 0.0, 0.0, 0.0])[3:6] == [-0.0, -0.0, -9.80665]


def test_white_noise_has_its_density() -> None:
    """The gyro's white noise of density N has the Allan deviation N / sqrt(tau) (0.1 s and 1 s, 500 s of samples)."""
    n, h = 1e-3, 0.01
    imu = ImuCore(ImuParams(gyro_noise=n, seed=2))
    y = np.array([imu.step(k * h, h, [0.0] * 3, [1.0, 0.0, 0.0, 0.0])[0:3] for k in range(50000)])
    for axis in range(3):
        for tau, got in zip((0.1, 1.0), allan(y[:, axis], h, [0.1, 1.0]), strict=True):
            assert got == pytest.approx(n / math.sqrt(tau), rel=0.1)


def test_bias_instability_and_random_walk_by_allan_deviation() -> None:
    """Over 2000 s at 50 Hz: the gyro's Gauss-Markov bias peaks in the Allan deviation at its bias instability B near
    1.89 bias_tau; the accelerometer's random walk K has the Allan deviation K sqrt(tau / 3)."""
    b, tc, k_rw, h = 1e-3, 1.0, 2e-3, 0.02
    imu = ImuCore(ImuParams(gyro_bias_instability=b, gyro_bias_tau=tc, acc_random_walk=k_rw, seed=9))
    rows = [imu.step(k * h, h, [0.0] * 3, [1.0, 0.0, 0.0, 0.0]) for k in range(100000)]
    y = np.array(rows)
    taus = [0.5, 1.0, 1.5, 1.9, 2.5, 3.5, 5.0]  # multiples of h
    for axis in range(3):
        dev = allan(y[:, axis], h, taus)
        assert max(dev) == pytest.approx(b, rel=0.12)
        assert 1.0 <= taus[int(np.argmax(dev))] <= 3.5
        acc = allan(y[:, 3 + axis] + 9.80665 * (axis == 2), h, [2.0, 10.0])
        assert acc == pytest.approx([k_rw * math.sqrt(2.0 / 3), k_rw * math.sqrt(10.0 / 3)], rel=0.2)
    assert ADEV_PEAK == pytest.approx(
        math.sqrt(max((2 * x - 3 + 4 * math.exp(-x) - math.exp(-2 * x)) / x**2 for x in np.linspace(1.8, 2.0, 2001))), rel=1e-8
    )


def test_scale_misalignment_low_pass_and_sample_rate() -> None:
    """Scale and misalignment act as S (x - m x x); the low-pass follows 1 - a^k; a 250 Hz rate holds each sample for
    four 1 ms steps."""
    imu = ImuCore(ImuParams(gyro_scale_x=0.01, gyro_misalign_z=0.002))
    out = imu.step(0.0, H, [1.0, 0.5, 0.0], [1.0, 0.0, 0.0, 0.0])
    assert out[0:3] == pytest.approx([1.01 * (1.0 + 0.002 * 0.5), 0.5 - 0.002 * 1.0, 0.0])
    bw = 50.0
    lp = ImuCore(ImuParams(gyro_bandwidth=bw))
    a = math.exp(-2 * math.pi * bw * H)
    for k in range(100):
        y = lp.step(k * H, H, [0.0 if k < 1 else 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])[0]
        assert y == pytest.approx(0.0 if k < 1 else 1.0 - a**k, abs=1e-12)
    held = ImuCore(ImuParams(rate=250.0))
    seen = [held.step(k * H, H, [float(k), 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])[0] for k in range(12)]
    assert seen == [0.0, 0.0, 0.0, 0.0, 4.0, 4.0, 4.0, 4.0, 8.0, 8.0, 8.0, 8.0]


def test_imu_state_replays() -> None:
    """A core restored from get_state() continues with the same noise, biases, filter and held samples."""
    p = ImuParams(
        **preset_values("imu", "adis16470"), gyro_bandwidth=80.0, acc_random_walk=1e-3, rate=500.0, heading_noise=0.01, seed=4
    )
    a = ImuCore(p)
    q = [1.0, 0.0, 0.0, 0.0]
    for k in range(300):
        a.step(k * H, H, [0.1, 0.2, 0.3], q)
    b = ImuCore(p)
    b.set_state(a.get_state())
    assert [a.step(k * H, H, [0.1, 0.2, 0.3], q) for k in range(300, 400)] == [
        b.step(k * H, H, [0.1, 0.2, 0.3], q) for k in range(300, 400)
    ]


# -- the estimator ------------------------------------------------------------------------------------------------


def run_still(est: EstimatorCore, imu: ImuCore, q, seconds: float, h: float = H) -> None:
    """IMU and estimator on a still stand at attitude q for `seconds` at the step h."""
    for k in range(int(round(seconds / h))):
        m = imu.step(k * h, h, [0.0] * 3, list(q))
        est.step(k * h, h, m[0:3], m[3:6], m[6], [0.0] * 3)


def test_estimator_starting_five_degrees_off_converges() -> None:
    """Started 5 deg off in roll, the attitude error decays about as exp(-k_acc t): below 5 deg e^-1 after 5 s and
    below 0.01 deg after 60 s on a still stand with a perfect IMU."""
    q = rotation.from_euler(0.4, -0.3, 1.2)
    est = EstimatorCore(EstimatorParams(init=0, roll0=0.4 + math.radians(5), pitch0=-0.3, yaw0=1.2, k_bias=0.0))
    imu = ImuCore(ImuParams())
    run_still(est, imu, q, 5.0)
    assert abs(est.att[0] - 0.4) < math.radians(5) * math.exp(-1) * 1.05
    run_still(est, imu, q, 55.0)
    assert max(abs(est.att[0] - 0.4), abs(est.att[1] + 0.3), abs(est.att[2] - 1.2)) < math.radians(0.01)


def test_estimator_learns_the_gyro_bias_and_the_heading_corrects_yaw() -> None:
    """A constant gyro bias (within bias_max) is estimated to 1 % in 60 s with the ICM-42688-P's noise (gains five times
    PX4's, a 200 Hz estimator), the attitude held; a yaw 0.3 rad off is pulled back by the heading aid."""
    q = rotation.from_euler(0.1, 0.2, -2.0)
    bias = [0.01, -0.02, 0.015]
    imu = ImuCore(
        ImuParams(**preset_values("imu", "icm42688p"), gyro_bias_x=bias[0], gyro_bias_y=bias[1], gyro_bias_z=bias[2], seed=1)
    )
    est = EstimatorCore(EstimatorParams(init=0, roll0=0.1, pitch0=0.2, yaw0=-1.7, k_acc=1.0, k_head=0.5, k_bias=0.5))
    run_still(est, imu, q, 60.0, 0.005)
    assert est.b == pytest.approx(bias, rel=0.01)
    assert est.att == pytest.approx([0.1, 0.2, -2.0], abs=2e-3)


def test_estimator_bias_is_bounded_and_bypass_passes_the_truth() -> None:
    """The bias estimate stays within bias_max; mode 1 outputs the truth inputs and the gyro; init = 1 starts at the
    first measurement's attitude."""
    imu = ImuCore(ImuParams(gyro_bias_x=0.2))
    est = EstimatorCore(EstimatorParams(init=0))
    run_still(est, imu, (1.0, 0.0, 0.0, 0.0), 30.0)
    assert est.b[0] == pytest.approx(0.05)
    bypass = EstimatorCore(EstimatorParams(mode=1))
    out = bypass.step(0.0, H, [0.1, 0.2, 0.3], [0.0, 0.0, -9.8], 0.0, [0.4, 0.5, 0.6])
    assert out == [0.4, 0.5, 0.6, 0.1, 0.2, 0.3]
    start = EstimatorCore(EstimatorParams())
    q = rotation.from_euler(0.3, -0.6, 2.5)
    m = ImuCore(ImuParams()).step(0.0, H, [0.0] * 3, list(q))
    assert start.step(0.0, H, m[0:3], m[3:6], m[6], [0.0] * 3)[0:3] == pytest.approx([0.3, -0.6, 2.5], abs=1e-12)


def test_estimator_state_replays() -> None:
    """An estimator restored from get_state() continues bit for bit."""
    q = rotation.from_euler(0.1, 0.2, 0.3)
    imu = ImuCore(ImuParams(gyro_noise=1e-3, acc_noise=1e-2, seed=3))
    a = EstimatorCore(EstimatorParams())
    samples = [imu.step(k * H, H, [0.0] * 3, list(q)) for k in range(400)]
    for k, m in enumerate(samples[:200]):
        a.step(k * H, H, m[0:3], m[3:6], m[6], [0.0] * 3)
    b = EstimatorCore(EstimatorParams())
    b.set_state(a.get_state())
    for k, m in enumerate(samples[200:], 200):
        assert a.step(k * H, H, m[0:3], m[3:6], m[6], [0.0] * 3) == b.step(k * H, H, m[0:3], m[3:6], m[6], [0.0] * 3)


# -- vehicles ------------------------------------------------------------------------------------------------------


def test_paper_vehicle_hovers_at_half_thrust_and_is_the_default() -> None:
    """The paper vehicle is MultirotorParams' and MixerParams' default, hovers at half of its maximum thrust, and has
    3.47 N.m of roll and pitch and 0.49 N.m of yaw authority about hover."""
    defaults = MultirotorParams()
    for name, value in VEHICLES["paper"].values.items():
        assert getattr(defaults, name) == value
        assert getattr(MixerParams(), name, value) == value
    assert hover_fraction(VEHICLES["paper"].values) == pytest.approx(0.5)
    assert torque_authority(VEHICLES["paper"].values) == pytest.approx((3.4672, 3.4672, 0.4903), abs=1e-4)


def test_every_preset_is_valid_and_sourced() -> None:
    """Every vehicle and IMU preset validates in the FMUs it sets and names its source; the public airframes' hover
    fractions and disturbance follow from their published numbers."""
    for preset in VEHICLES.values():
        MultirotorParams(**preset.values).validate()
        MixerParams(**{k: v for k, v in preset.values.items() if k in MixerParams.__dataclass_fields__}).validate()
        assert preset.source
    for preset in IMUS.values():
        ImuParams(**preset.values).validate()
        assert preset.source
    assert hover_fraction(VEHICLES["px4_sih"].values) == pytest.approx(0.49, abs=0.005)
    assert VEHICLES["px4_sih"].values["k_f"] * VEHICLES["px4_sih"].values["w_max"] ** 2 == pytest.approx(5.0)
    with pytest.raises(KeyError, match="no vehicle 'crazyflie'; the vehicles: paper, hummingbird, px4_sih"):
        preset_values("vehicle", "crazyflie")
