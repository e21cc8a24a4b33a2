"""Attitude estimator of the realistic loop: the explicit complementary filter on SO(3) with gyro bias estimation
(Mahony, Hamel and Pflimlin, "Nonlinear complementary filters on the special orthogonal group", IEEE TAC 53(5),
2008, section V), fusing the gyroscope, the accelerometer and a heading aid (native/src/core/qc_attitude_estimator.c,
operation for operation).

State: the attitude estimate q (body to world, plant_models/rotation.py) and the gyro bias estimate b. At the step
t_k -> t_k + h, from the gyro y, the accelerometer f and the heading psi_m of sample k:

    v = -f / |f|,  v_hat = R(q)^T e3                       measured and estimated gravity direction (down) in body
    e_psi = wrap(psi_m - yaw(q))                           heading error in [-pi, pi)
    omega_mes = k_acc (v x v_hat) + k_head e_psi v_hat     correction (Mahony's omega_mes; the heading term turns
                                                           about the world vertical only, as PX4's q estimator does)
    outputs at t_k: Euler(q) (yaw unwrapped) and y - b     the estimate of t_k, for the controller
    b <- min(max(b - k_bias omega_mes h, -bias_max), bias_max)
    q <- q * exp((y - b_k + omega_mes) h / 2)              exact for the held rate (b_k: the bias before the update)

The accelerometer term is left out when |f| = 0 (free fall: no direction). With init = 1 the first step starts the
estimate from the measurement (roll = atan2(-f_y, -f_z), pitch = atan2(f_x, sqrt(f_y^2 + f_z^2)), yaw = psi_m), with
init = 0 from roll0, pitch0, yaw0 (the estimator starting off). The default gains are PX4's attitude_estimator_q
defaults (ATT_W_ACC = 0.2, ATT_W_MAG = 0.1, ATT_W_GYRO_BIAS = 0.1, ATT_BIAS_MAX = 0.05 rad/s).

mode = 1 bypasses the filter to the truth: the controller's outputs are the true attitude inputs (roll_true,
pitch_true, yaw_true, wired from the plant) and the gyro's rates (true with a perfect IMU); the filter still runs and
its quaternion and bias outputs stay its own. Before the first step the outputs are 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from fmu_src.control import portable_math as pmath
from fmu_src.control.paramspec import par

from . import rotation
from .multirotor import range_problem


class EstimatorError(ArithmeticError):
    """A measurement or the estimate is not finite."""


@dataclass(frozen=True)
class EstimatorParams:
    """Estimator parameters; every field is an FMU parameter of the same name (this module's docstring)."""

    mode: int = par(0, "1", "0 = complementary filter, 1 = bypass: the true attitude and the gyro's rates", 0, 1, integer=True)
    k_acc: float = par(0.2, "rad/s", "gain of the accelerometer's correction (PX4 ATT_W_ACC); >= 0", 0.0, 1.0e3, tunable=True)
    k_head: float = par(0.1, "1/s", "gain of the heading aid's correction (PX4 ATT_W_MAG); >= 0", 0.0, 1.0e3, tunable=True)
    k_bias: float = par(0.1, "1/s", "gain of the gyro bias estimation (PX4 ATT_W_GYRO_BIAS); >= 0", 0.0, 1.0e3, tunable=True)
    bias_max: float = par(0.05, "rad/s", "bound of each gyro bias estimate (PX4 ATT_BIAS_MAX); >= 0", 0.0, 10.0, tunable=True)
    init: int = par(1, "1", "initial estimate: 1 = from the first measurement, 0 = roll0, pitch0, yaw0", 0, 1, integer=True)
    roll0: float = par(0.0, "rad", "initial roll estimate (init = 0)", -10.0, 10.0)
    pitch0: float = par(0.0, "rad", "initial pitch estimate (init = 0)", -10.0, 10.0)
    yaw0: float = par(0.0, "rad", "initial yaw estimate (init = 0)", -1.0e3, 1.0e3)
    bias0_x: float = par(0.0, "rad/s", "initial gyro bias estimate about x", -10.0, 10.0)
    bias0_y: float = par(0.0, "rad/s", "initial gyro bias estimate about y", -10.0, 10.0)
    bias0_z: float = par(0.0, "rad/s", "initial gyro bias estimate about z", -10.0, 10.0)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its valid range."""
        for f in fields(self):
            problem = range_problem(f, getattr(self, f.name))
            if problem:
                raise ValueError(problem)
        for name in ("mode", "init"):
            value = getattr(self, name)
            if int(value) != value:
                raise ValueError(f"{name} = {value!r}: must be an integer")


def _cross(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


class EstimatorCore:
    """The estimator's state: the attitude and bias estimates, the step counter and the published outputs."""

    def __init__(self, params: EstimatorParams, t0: float = 0.0) -> None:
        """The core of these parameters (validated); t0, the FMU core's start time, plays no part."""
        params.validate()
        self.params = params
        self.q = rotation.from_euler(params.roll0, params.pitch0, params.yaw0)
        self.yaw = params.yaw0  # the unwrapped yaw of the estimate, last published
        self.b = [params.bias0_x, params.bias0_y, params.bias0_z]
        self.k = 0
        self.out = [0.0] * 6  # roll, pitch, yaw, p, q, r for the controller
        self.att = [0.0] * 3  # roll, pitch, unwrapped yaw of the estimate
        self.b_used = [0.0] * 3  # the bias estimate the published rates were corrected with

    def retune(self, params: EstimatorParams) -> None:
        """Take new gains (the tunable parameters; validated, the core unchanged when refused); the estimate is kept."""
        params.validate()
        self.params = params

    def _start(self, f: list[float], heading: float) -> None:
        """The estimate of the first measurement: roll and pitch from gravity, yaw from the heading aid."""
        roll = pmath.atan2(-f[1], -f[2])
        pitch = pmath.atan2(f[0], math.sqrt(f[1] * f[1] + f[2] * f[2]))
        self.q = rotation.from_euler(roll, pitch, heading)
        self.yaw = heading

    def correction(self, f: list[float], heading: float, yaw: float) -> tuple[float, float, float]:
        """omega_mes of the current estimate (its raw yaw `yaw`) for the measurement (f, heading)."""
        p = self.params
        vh = rotation.down_in_body(self.q)
        e_psi = rotation.wrap(heading - yaw)
        w = [p.k_head * e_psi * vh[0], p.k_head * e_psi * vh[1], p.k_head * e_psi * vh[2]]
        n = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        if n != 0.0:
            c = _cross((-f[0] / n, -f[1] / n, -f[2] / n), vh)
            w = [w[0] + p.k_acc * c[0], w[1] + p.k_acc * c[1], w[2] + p.k_acc * c[2]]
        return w[0], w[1], w[2]

    def step(self, t: float, h: float, gyro: list[float], f: list[float], heading: float, truth: list[float]) -> list[float]:
        """Sample k of the IMU at t_k = t (and the true attitude, for mode 1); returns and publishes the outputs."""
        for name, v in (
            *zip(("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"), (*gyro, *f), strict=True),
            ("heading", heading),
        ):
            if not math.isfinite(v):
                raise EstimatorError(f"t = {t:.6g} s: the measurement {name} = {v!r} is not finite")
        p = self.params
        if self.k == 0 and p.init == 1:
            self._start(f, heading)
        roll, pitch, raw = rotation.to_euler(self.q)
        self.yaw = rotation.unwrap(raw, self.yaw)
        self.att = [roll, pitch, self.yaw]
        b = self.b
        self.b_used = list(b)
        rates = [gyro[0] - b[0], gyro[1] - b[1], gyro[2] - b[2]]
        self.out = list(truth[:3]) + list(gyro) if p.mode == 1 else self.att + rates
        w = self.correction(f, heading, raw)
        lim = p.bias_max
        self.b = [min(max(b[i] - p.k_bias * w[i] * h, -lim), lim) for i in range(3)]
        self.q = rotation.rotated(self.q, rates[0] + w[0], rates[1] + w[1], rates[2] + w[2], h)
        if not all(map(math.isfinite, (*self.q, *self.b))):
            raise EstimatorError(f"t = {t:.6g} s: the estimate became non-finite: q = {self.q}, bias = {self.b}")
        self.k += 1
        return self.out

    def advance(self, t: float, h: float, u: list[float]) -> list[float]:
        """The FMU core's step (plant_models/registry.py): u = gyro (3), acc (3), heading, true roll, pitch, yaw."""
        self.step(t, h, u[0:3], u[3:6], u[6], u[7:10])
        return self.outputs_now()

    def outputs_now(self) -> list[float]:
        """roll, pitch, yaw, p, q, r for the controller, the estimate's roll, pitch, yaw and the bias it used."""
        return [*self.out, *self.att, *self.b_used]

    def get_state(self) -> dict:
        """The complete state as plain data."""
        return {
            "q": list(self.q),
            "yaw": self.yaw,
            "b": list(self.b),
            "k": self.k,
            "out": list(self.out),
            "att": list(self.att),
            "b_used": list(self.b_used),
        }

    def set_state(self, state: dict) -> None:
        """Continue from a state of `get_state`."""
        self.q = tuple(float(v) for v in state["q"])  # type: ignore[assignment]
        self.yaw = float(state["yaw"])
        self.b = [float(v) for v in state["b"]]
        self.k = int(state["k"])
        self.out = [float(v) for v in state["out"]]
        self.att = [float(v) for v in state["att"]]
        self.b_used = [float(v) for v in state["b_used"]]
