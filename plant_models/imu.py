"""Inertial measurement unit of the realistic loop: a gyroscope and an accelerometer in physical units, and a heading
aid (native/src/core/qc_imu.c, operation for operation).

On the attitude stand the IMU sits at the pivot, the centre of mass, which does not accelerate: the accelerometer
measures the specific force f = -g R^T e3 (gravity in body axes; -g on z when level, z down) and the gyroscope the
body rates omega. Each sensor s (gyro: omega in rad/s; acc: f in m/s2), axis i, at the step t_k -> t_k + h:

    u = S (x - m x x),  S = diag(1 + scale_i)                 scale factor error and small-angle misalignment m
    v = u_i + bias_i + g_i,k + r_i,k + noise / sqrt(h) n_i,k   constant bias, bias instability, random walk, white
    f_i,k = a f_i,k-1 + (1 - a) v,  a = exp(-2 pi bandwidth h);  f_i,0 = v          output low-pass
    g_i,k+1 = phi g_i,k + sigma sqrt(1 - phi^2) n'_i,k,  phi = exp(-h / bias_tau)  bias instability (Gauss-Markov)
    sigma = bias_instability / 0.6173642831444414,  g_i,0 = sigma n''_i            (stationary from the start)
    r_i,k+1 = r_i,k + random_walk sqrt(h) n'''_i,k,  r_i,0 = 0                       bias (rate) random walk

noise is the noise density (rad/s/sqrt(Hz), m/s2/sqrt(Hz)): the white part's Allan deviation is noise / sqrt(tau).
bias_instability is the peak of the Gauss-Markov bias's Allan deviation, reached at tau = 1.89 bias_tau: the floor a
data sheet reads off its Allan plot as in-run bias stability (0.61736... = max over x of sqrt((2x - 3 + 4 exp(-x) -
exp(-2x)) / x^2), the Allan deviation of a unit Gauss-Markov process at tau = x bias_tau). random_walk is the rate
random walk: Allan deviation random_walk sqrt(tau / 3). The heading aid (a magnetometer's or an external heading) is
the true yaw plus heading_bias and heading_noise n_k (rad per sample), brought into [-pi, pi). The outputs are
sampled at `rate` (Hz; 0: every step) and held between samples: sample j is the first step with t_k >= t_0 + j / rate
- h / 2. The draws are counter-based, two normals at a time by the polar method (plant_models/noise.py: per process
three streams, their pairs the axes gyro x and y, gyro z and acc x, acc y and z; draw k): a restored FMU state replays
them. A term whose parameter is 0 is not applied: with every parameter at its default the gyro passes
the rates through bit for bit, the accelerometer gives -g R^T e3 and the heading the yaw of the attitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from fmu_src.control import portable_math as pmath
from fmu_src.control.paramspec import par

from . import rotation
from .multirotor import range_problem
from .noise import polar, stream_key

ADEV_PEAK = 0.6173642831444414  # the peak Allan deviation of a unit Gauss-Markov process (module docstring)
MAX_SEED = 2147483647  # an FMI 2 Integer
AXES = ("x", "y", "z")
# unit of the measurement, of the noise density, of the random walk density; what it is
SENSORS = {"gyro": ("rad/s", "rad/s0.5", "rad/s1.5", "gyroscope"), "acc": ("m/s2", "m/s1.5", "m/s2.5", "accelerometer")}
# streams of the counter-based noise, three per process (its six axes in pairs: gyro x-y, gyro z-acc x, acc y-z)
_WHITE, _GM, _WALK, _GM0, _HEADING = 0, 3, 6, 9, 12


class ImuError(ArithmeticError):
    """A measurement became non-finite."""


def _sensor_fields(s: str) -> dict:
    """The fields of one sensor (gyro or acc), with their units and descriptions."""
    unit, density, walk, what = SENSORS[s]
    out = {
        f"{s}_noise": par(0.0, density, f"{what} noise density (per sqrt(Hz)); >= 0", 0.0, 1.0e3),
        f"{s}_bias_instability": par(0.0, unit, f"{what} bias instability (peak Allan deviation of the bias); >= 0", 0.0, 1.0e3),
        f"{s}_bias_tau": par(100.0, "s", f"{what} bias correlation time (Gauss-Markov); > 0", 1.0e-6, 1.0e9),
        f"{s}_random_walk": par(0.0, walk, f"{what} bias random walk density (per sqrt(s)); >= 0", 0.0, 1.0e3),
    }
    for a in AXES:
        out[f"{s}_bias_{a}"] = par(0.0, unit, f"{what} constant bias on {a}", -1.0e3, 1.0e3)
    for a in AXES:
        out[f"{s}_scale_{a}"] = par(0.0, "1", f"{what} scale factor error on {a} (measured = (1 + error) true)", -0.5, 0.5)
    for a in AXES:
        out[f"{s}_misalign_{a}"] = par(0.0, "rad", f"{what} misalignment: rotation of its axes about body {a}", -0.5, 0.5)
    out[f"{s}_bandwidth"] = par(0.0, "Hz", f"{what} output low-pass bandwidth (first order); >= 0 (0: none)", 0.0, 1.0e6)
    return out


_G, _A = _sensor_fields("gyro"), _sensor_fields("acc")


@dataclass(frozen=True)
class ImuParams:
    """IMU parameters; every field is an FMU parameter of the same name (this module's docstring)."""

    gyro_noise: float = _G["gyro_noise"]
    gyro_bias_instability: float = _G["gyro_bias_instability"]
    gyro_bias_tau: float = _G["gyro_bias_tau"]
    gyro_random_walk: float = _G["gyro_random_walk"]
    gyro_bias_x: float = _G["gyro_bias_x"]
    gyro_bias_y: float = _G["gyro_bias_y"]
    gyro_bias_z: float = _G["gyro_bias_z"]
    gyro_scale_x: float = _G["gyro_scale_x"]
    gyro_scale_y: float = _G["gyro_scale_y"]
    gyro_scale_z: float = _G["gyro_scale_z"]
    gyro_misalign_x: float = _G["gyro_misalign_x"]
    gyro_misalign_y: float = _G["gyro_misalign_y"]
    gyro_misalign_z: float = _G["gyro_misalign_z"]
    gyro_bandwidth: float = _G["gyro_bandwidth"]
    acc_noise: float = _A["acc_noise"]
    acc_bias_instability: float = _A["acc_bias_instability"]
    acc_bias_tau: float = _A["acc_bias_tau"]
    acc_random_walk: float = _A["acc_random_walk"]
    acc_bias_x: float = _A["acc_bias_x"]
    acc_bias_y: float = _A["acc_bias_y"]
    acc_bias_z: float = _A["acc_bias_z"]
    acc_scale_x: float = _A["acc_scale_x"]
    acc_scale_y: float = _A["acc_scale_y"]
    acc_scale_z: float = _A["acc_scale_z"]
    acc_misalign_x: float = _A["acc_misalign_x"]
    acc_misalign_y: float = _A["acc_misalign_y"]
    acc_misalign_z: float = _A["acc_misalign_z"]
    acc_bandwidth: float = _A["acc_bandwidth"]
    heading_noise: float = par(0.0, "rad", "standard deviation of the heading aid's noise per sample; >= 0", 0.0, 10.0)
    heading_bias: float = par(0.0, "rad", "constant bias of the heading aid", -10.0, 10.0)
    rate: float = par(0.0, "Hz", "output sample rate (held between samples); >= 0 (0: every step)", 0.0, 1.0e9)
    gravity: float = par(9.80665, "m/s2", "gravitational acceleration g", 0.1, 100.0)
    seed: int = par(0, "1", f"seed of the noise draws, 0 to {MAX_SEED}", 0, MAX_SEED, integer=True)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its valid range."""
        for f in fields(self):
            problem = range_problem(f, getattr(self, f.name))
            if problem:
                raise ValueError(problem)
        if int(self.seed) != self.seed:
            raise ValueError(f"seed = {self.seed!r}: must be an integer in 0..{MAX_SEED}")


@dataclass(frozen=True)
class _Sensor:
    """One sensor's parameters in the order the step uses them."""

    noise: float
    sigma_gm: float
    tau_gm: float
    walk: float
    bias: tuple[float, float, float]
    scale: tuple[float, float, float]
    misalign: tuple[float, float, float]
    bandwidth: float

    @property
    def shaped(self) -> bool:
        return any(self.scale) or any(self.misalign)


def _sensor(p: ImuParams, s: str) -> _Sensor:
    g = lambda name: float(getattr(p, f"{s}_{name}"))  # noqa: E731
    return _Sensor(
        g("noise"),
        g("bias_instability") / ADEV_PEAK,
        g("bias_tau"),
        g("random_walk"),
        (g("bias_x"), g("bias_y"), g("bias_z")),
        (g("scale_x"), g("scale_y"), g("scale_z")),
        (g("misalign_x"), g("misalign_y"), g("misalign_z")),
        g("bandwidth"),
    )


class ImuCore:
    """The IMU's state: the step counter, the bias processes, the low-pass states and the held outputs."""

    def __init__(self, params: ImuParams, t0: float = 0.0) -> None:
        """The core of these parameters (validated); t0, the FMU core's start time, plays no part."""
        params.validate()
        self.params = params
        self.sensors = (_sensor(params, "gyro"), _sensor(params, "acc"))
        self._keys = tuple(stream_key(int(params.seed), s) for s in range(_HEADING + 1))
        self._draws = tuple(any(getattr(sen, name) != 0.0 for sen in self.sensors) for name in ("noise", "sigma_gm", "walk"))
        self.k = 0
        self.n = 0  # the samples taken
        self.t0 = 0.0  # the time of the first step
        self.gm = [0.0] * 6  # Gauss-Markov bias of gyro x, y, z, acc x, y, z
        self.walk = [0.0] * 6
        self.filt = [0.0] * 6
        self.out = [0.0] * 7  # gyro x, y, z, acc x, y, z, heading: the held sample
        if self._draws[1]:
            start = self._normals(_GM0, 0)
            for c in range(6):
                self.gm[c] = self.sensors[c // 3].sigma_gm * start[c]
        self._h = -1.0  # the step the coefficients are for

    def _normals(self, first: int, k: int) -> list[float]:
        """The six normals of draw k of a process (its three streams from `first`), one per axis."""
        out: list[float] = []
        for s in range(3):
            out += polar(self._keys[first + s], k)
        return out

    def _coefficients(self, h: float) -> None:
        self._h = h
        self._sqrt_h = math.sqrt(h)
        coef = []
        for sen in self.sensors:
            a = pmath.exp(-6.283185307179586 * sen.bandwidth * h) if sen.bandwidth != 0.0 else 0.0
            phi = pmath.exp(-h / sen.tau_gm)
            coef.append((a, phi, sen.sigma_gm * math.sqrt(1.0 - phi * phi), sen.noise / self._sqrt_h))
        self._coef = tuple(coef)

    def step(self, t: float, h: float, omega: list[float], q: list[float]) -> list[float]:
        """Sample k of the true rates `omega` and attitude `q` at t_k = t; returns and publishes the held outputs."""
        if h != self._h:
            self._coefficients(h)
        k = self.k
        if k == 0:
            self.t0 = t
        qq = (q[0], q[1], q[2], q[3])
        down = rotation.down_in_body(qq)
        g = self.params.gravity
        true = (list(omega), [-g * down[0], -g * down[1], -g * down[2]])
        white, gm, walk = (self._normals(f, k) if on else None for f, on in zip((_WHITE, _GM, _WALK), self._draws, strict=True))
        meas = []
        for j in range(2):
            meas += self._measure(k, j, true[j], (white, gm, walk))
        meas.append(self._heading(k, rotation.yaw_of(qq)))
        for i, v in enumerate(meas):
            if v - v != 0.0:
                raise ImuError(f"t = {t:.6g} s: the {_CHANNELS[i]} measurement became non-finite ({v!r})")
        rate = self.params.rate
        if rate == 0.0 or t >= self.t0 + self.n / rate - 0.5 * h:
            self.out = meas
            self.n += 1
        self.k = k + 1
        return self.out

    def _measure(self, k: int, j: int, x: list[float], draws) -> list[float]:
        """Sensor j's three axes of sample k from the true values x and the draws (white, Gauss-Markov, walk) of the six
        axes; advances its bias processes to k + 1."""
        sen = self.sensors[j]
        a, phi, c_gm, sd = self._coef[j]
        white, gm, walk = draws
        if sen.shaped:
            m, s = sen.misalign, sen.scale
            u = (x[0] - (m[1] * x[2] - m[2] * x[1]), x[1] - (m[2] * x[0] - m[0] * x[2]), x[2] - (m[0] * x[1] - m[1] * x[0]))
            x = [(1.0 + s[i]) * u[i] for i in range(3)]
        out = [0.0, 0.0, 0.0]
        for i in range(3):
            c = 3 * j + i
            v = x[i]
            if sen.bias[i] != 0.0:
                v = v + sen.bias[i]
            if sen.sigma_gm != 0.0:
                v = v + self.gm[c]
                self.gm[c] = phi * self.gm[c] + c_gm * gm[c]
            if sen.walk != 0.0:
                v = v + self.walk[c]
                self.walk[c] = self.walk[c] + sen.walk * self._sqrt_h * walk[c]
            if sen.noise != 0.0:
                v = v + sd * white[c]
            if sen.bandwidth != 0.0 and k > 0:
                v = a * self.filt[c] + (1.0 - a) * v
            self.filt[c] = v
            out[i] = v
        return out

    def _heading(self, k: int, yaw: float) -> float:
        p = self.params
        if p.heading_bias == 0.0 and p.heading_noise == 0.0:
            return yaw
        v = yaw + p.heading_bias
        if p.heading_noise != 0.0:
            v = v + p.heading_noise * polar(self._keys[_HEADING], k)[0]
        return rotation.wrap(v)

    def advance(self, t: float, h: float, u: list[float]) -> list[float]:
        """The FMU core's step (plant_models/registry.py): u = the true p, q, r and attitude quaternion (w, x, y, z)."""
        return list(self.step(t, h, u[0:3], u[3:7]))

    def outputs_now(self) -> list[float]:
        """gyro x, y, z, acc x, y, z, heading: the sample held (0 before the first step)."""
        return list(self.out)

    def get_state(self) -> dict:
        """The complete state as plain data."""
        return {
            "k": self.k,
            "n": self.n,
            "t0": self.t0,
            "gm": list(self.gm),
            "walk": list(self.walk),
            "filt": list(self.filt),
            "out": list(self.out),
        }

    def set_state(self, state: dict) -> None:
        """Continue from a state of `get_state`."""
        self.k = int(state["k"])
        self.n = int(state["n"])
        self.t0 = float(state["t0"])
        self.gm = [float(v) for v in state["gm"]]
        self.walk = [float(v) for v in state["walk"]]
        self.filt = [float(v) for v in state["filt"]]
        self.out = [float(v) for v in state["out"]]


_CHANNELS = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z", "heading")
