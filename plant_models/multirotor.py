"""Multirotor attitude plant of the realistic loop: the rigid body on its attitude test stand in quaternions, driven by
four rotors with first-order motors (native/src/core/qc_multirotor.c, operation for operation).

The pivot is at the centre of mass (the paper's attitude-only model): the stand takes the thrust, the rotors' moments
turn the body. Rotor geometry, thrust and reaction torque: plant_models/rotors.py. With omega = (p, q, r):

    dq/dt = q * (0, omega) / 2                                          (unit quaternion, body to world: rotation.py)
    J domega/dt = -omega x (J omega) + tau_rotor(w, eta) + J_r W (q, -p, 0) + D(t)
    dw_i/dt = (c_i - w_i) / tau_m,  c_i = min(max(w_cmd_i, w_min), w_max)        (w_i = c_i when tau_m = 0)
    eta_i(t) = 1 before t_fault, eta_i from t_fault on                   (rotor i keeps eta_i of its thrust and torque)
    J and D(t): QuadrotorPlant's (inertia switch at t_switch, plant_models/quadrotor.py)

The speed command is held over a communication step; with c held, w_i(s) = c_i + (w_i(0) - c_i) exp(-s / tau_m) is
exact, and RK4 integrates (q, omega) with the rotors' torque at the stage times from it. A step is split at t_switch
and at t_fault, and q is normalised after every substep. The Euler angles (roll, pitch, yaw: QuadrotorPlant's names
and units, the yaw unwrapped) come from q, defined at every attitude: the plant has no singularity. The rotors start
at the hover speed sqrt(m g / (4 k_f)) (within the speed limits). `tau_rotor_*` and `thrust` are the torque and thrust
the rotors apply at the end of the step (the gyroscopic torque is not part of them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from fmu_src.control import portable_math as pmath
from fmu_src.control.paramspec import par

from . import rotation, rotors
from .quadrotor import PlantParams, disturbance, inertia

MAX_SPEED = 1.0e5  # rad/s: a bound on |w| that keeps k_f w^2 and the RK4 stages finite
MAX_FREQ = 1.0e6  # rad/s: a bound on dist_freq that keeps w t finite for every representable run time below 1e300


def _plant(name: str):  # the field of PlantParams of the same name, with its default and metadata
    f = next(f for f in fields(PlantParams) if f.name == name)
    m = f.metadata
    return par(f.default, m["unit"], m["description"], m["min"], m["max"])


class MultirotorError(ArithmeticError):
    """The plant cannot go on (a non-finite state, input or disturbance)."""


@dataclass(frozen=True)
class MultirotorParams:
    """Multirotor plant parameters; every field is an FMU parameter of the same name (this module's docstring)."""

    J_x0: float = _plant("J_x0")
    J_y0: float = _plant("J_y0")
    J_z0: float = _plant("J_z0")
    J_x1: float = _plant("J_x1")
    J_y1: float = _plant("J_y1")
    J_z1: float = _plant("J_z1")
    t_switch: float = _plant("t_switch")
    dist_amp: float = _plant("dist_amp")
    dist_freq: float = par(1.0, "rad/s", "disturbance base frequency w of D(t) (paper: 1)", 0.0, MAX_FREQ)
    roll0: float = _plant("roll0")
    pitch0: float = par(0.5, "rad", "initial pitch angle (paper: 0.5)")
    yaw0: float = _plant("yaw0")
    p0: float = _plant("p0")
    q0: float = _plant("q0")
    r0: float = _plant("r0")
    substeps: int = par(1, "1", "RK4 substeps per communication step", 1, 1000, integer=True)
    config: int = par(0, "1", "rotor layout: 0 = X (rotor 1 front right), 1 = + (rotor 1 front)", 0, 1, integer=True)
    arm: float = par(0.25, "m", "arm length L: distance from the centre of mass to each rotor axis", 1.0e-3, 100.0)
    k_f: float = par(9.80665e-6, "N.s2/rad2", "thrust coefficient k_f: thrust k_f w^2 per rotor", 1.0e-12, 1.0)
    k_m: float = par(2.4516625e-7, "N.m.s2/rad2", "reaction torque coefficient k_m: torque k_m w^2 per rotor", 1.0e-14, 1.0)
    w_min: float = par(0.0, "rad/s", "lowest rotor speed (negative: a reversible rotor); < w_max", -MAX_SPEED, MAX_SPEED)
    w_max: float = par(1000.0, "rad/s", "highest rotor speed", 1.0, MAX_SPEED)
    tau_m: float = par(0.03, "s", "motor time constant: dw/dt = (w_cmd - w) / tau_m (0: w = w_cmd)", 0.0, 10.0)
    J_r: float = par(0.0, "kg.m2", "inertia of one rotor and motor about its axis (gyroscopic torque; 0: none)", 0.0, 1.0)
    mass: float = par(2.0, "kg", "vehicle mass m (the rotors start at the hover speed of m g)", 1.0e-3, 1.0e4)
    gravity: float = par(9.80665, "m/s2", "gravitational acceleration g", 0.1, 100.0)
    t_fault: float = par(1.0e9, "s", "time from which rotor i delivers eta_i of its thrust and reaction torque")
    eta_1: float = par(1.0, "1", "effectiveness of rotor 1 from t_fault (1: intact, 0: lost)", 0.0, 1.0)
    eta_2: float = par(1.0, "1", "effectiveness of rotor 2 from t_fault (1: intact, 0: lost)", 0.0, 1.0)
    eta_3: float = par(1.0, "1", "effectiveness of rotor 3 from t_fault (1: intact, 0: lost)", 0.0, 1.0)
    eta_4: float = par(1.0, "1", "effectiveness of rotor 4 from t_fault (1: intact, 0: lost)", 0.0, 1.0)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its valid range."""
        for name in ("J_x0", "J_y0", "J_z0", "J_x1", "J_y1", "J_z1"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r} kg.m2: inertia must be finite and > 0")
        for f in fields(self):
            problem = range_problem(f, getattr(self, f.name))
            if problem:
                raise ValueError(problem)
        for name in ("substeps", "config"):
            value = getattr(self, name)
            if int(value) != value:
                raise ValueError(f"{name} = {value!r}: must be an integer")
        if not self.w_min < self.w_max:
            raise ValueError(f"w_min = {self.w_min!r} rad/s: must be below w_max = {self.w_max!r}")

    def effectiveness(self, t: float) -> tuple[float, float, float, float]:
        """eta(t): 1 for every rotor before t_fault, (eta_1, ..., eta_4) from t_fault on."""
        if t < self.t_fault:
            return (1.0, 1.0, 1.0, 1.0)
        return (self.eta_1, self.eta_2, self.eta_3, self.eta_4)


def range_problem(f, value: float) -> str | None:
    """What is wrong with a parameter's value against its field's finiteness, min and max (None: nothing)."""
    if not math.isfinite(value):
        return f"{f.name} = {value!r}: must be finite"
    lo, hi, unit = f.metadata["min"], f.metadata["max"], f.metadata["unit"]
    if lo is not None and value < lo:
        return f"{f.name} = {value!r} {unit}: must be >= {lo!r}"
    if hi is not None and value > hi:
        return f"{f.name} = {value!r} {unit}: must be <= {hi!r}"
    return None


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def _split(t: float, t_end: float, times: tuple[float, ...]) -> list[float]:
    """The ends of the segments of [t, t_end]: t, every time of `times` strictly inside, t_end (in order)."""
    inside = sorted({s for s in times if t < s < t_end})
    return [t, *inside, t_end]


class MultirotorCore:
    """Integrates the multirotor over communication steps; owns the full internal state."""

    def __init__(self, params: MultirotorParams) -> None:
        params.validate()
        self.params = params
        self.geometry = rotors.geometry(params.config, params.arm, params.k_f, params.k_m)
        self._d_t = math.nan  # the time of the last D evaluated, and its value
        self._d = (0.0, 0.0, 0.0)
        self._e_h = -1.0  # the substep the motor factors below are for
        self._e = (1.0, 1.0)
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        """The initial state at time t0: the attitude and rates of the parameters, the rotors at hover speed."""
        p = self.params
        self.t = t0
        q = rotation.from_euler(p.roll0, p.pitch0, p.yaw0)
        self.x = [*q, p.p0, p.q0, p.r0]
        w = _clamp(rotors.hover_speed(p.mass, p.gravity, p.k_f), p.w_min, p.w_max)
        self.w = [w, w, w, w]
        self.yaw = p.yaw0
        self._attitude()
        self.check(t0, self.x, self.w)

    def _attitude(self) -> None:
        """The Euler angles of the state's quaternion, the yaw unwrapped from the last one (computed once a step)."""
        roll, pitch, raw = rotation.to_euler((self.x[0], self.x[1], self.x[2], self.x[3]))
        self._rp = (roll, pitch)
        self.yaw = rotation.unwrap(raw, self.yaw)

    def _dist(self, t: float) -> tuple[float, float, float]:
        if t != self._d_t:
            if not abs(self.params.dist_freq * t) < math.inf:
                raise MultirotorError(f"t = {t:.6g} s: the disturbance D(t) cannot be evaluated (w t is not finite)")
            self._d_t = t
            self._d = disturbance(self.params, t)  # type: ignore[arg-type]
        return self._d

    def _motor(self, hs: float) -> tuple[float, float]:
        """(exp(-hs / (2 tau_m)), exp(-hs / tau_m)): the decay of a rotor's speed error over half and all of hs."""
        if hs != self._e_h:
            tau = self.params.tau_m
            self._e_h = hs
            self._e = (pmath.exp(-0.5 * hs / tau), pmath.exp(-hs / tau)) if tau != 0.0 else (0.0, 0.0)
        return self._e

    def step(self, t: float, h: float, w_cmd: list[float]) -> None:
        """Advance from t to t + h with the speed commands held; split at the inertia switch and at the fault."""
        p = self.params
        for i, c in enumerate(w_cmd):
            if not math.isfinite(c):
                raise MultirotorError(f"t = {t:.6g} s: the speed command w_cmd_{i + 1} = {c!r} rad/s is not finite")
        cmd = [_clamp(c, p.w_min, p.w_max) for c in w_cmd]
        n = int(p.substeps)
        t_end = t + h
        ends = _split(t, t_end, (p.t_switch, p.t_fault))
        x, w = self.x, self.w
        for a, b in zip(ends, ends[1:], strict=False):
            jj = inertia(p, a)  # type: ignore[arg-type]
            eta = p.effectiveness(a)
            hs = (b - a) / n
            for i in range(n):
                x, w = self._rk4(a + i * hs, x, w, cmd, jj, eta, hs)
        self.check(t_end, x, w)
        self.x, self.w, self.t = x, w, t_end
        self._attitude()

    def _speeds(self, w0: list[float], cmd: list[float], e: float) -> list[float]:
        """The rotor speeds a fraction e = exp(-s / tau_m) of the way from w0 to the commands (the commands when e = 0)."""
        if e == 0.0:
            return cmd
        return [cmd[i] + (w0[i] - cmd[i]) * e for i in range(4)]

    def _rotor(self, w: list[float], eta) -> tuple[float, float, float, float]:
        """The rotors' torque at speeds w and their angular momentum's W = sum c_i w_i."""
        _, tx, ty, tz = rotors.applied(self.geometry, w, eta)
        return tx, ty, tz, ((w[0] - w[1]) + w[2]) - w[3]

    def _torque(self, rotor: tuple[float, float, float, float], om: list[float]) -> tuple[float, float, float]:
        """The rotors' torque with the gyroscopic torque J_r W (q, -p, 0) of their angular momentum when J_r > 0."""
        tx, ty, tz, big_w = rotor
        jr = self.params.J_r
        if jr != 0.0:
            tx = tx + jr * big_w * om[1]
            ty = ty - jr * big_w * om[0]
        return tx, ty, tz

    def _deriv(self, t: float, y: list[float], rotor, jj) -> list[float]:
        """d(q, omega)/dt at time t and state y with the rotors' torque and W of `_rotor`."""
        om = y[4:7]
        dq = rotation.rate_product((y[0], y[1], y[2], y[3]), om[0], om[1], om[2])
        tx, ty, tz = self._torque(rotor, om)
        d0, d1, d2 = self._dist(t)
        jx, jy, jz = jj
        return [
            *dq,
            ((jy - jz) * om[1] * om[2] + tx + d0) / jx,
            ((jz - jx) * om[2] * om[0] + ty + d1) / jy,
            ((jx - jy) * om[0] * om[1] + tz + d2) / jz,
        ]

    def _rk4(self, t, x, w0, cmd, jj, eta, hs) -> tuple[list[float], list[float]]:
        """One RK4 substep of (q, omega) from t over hs, the rotors' speeds exact; q normalised at the end."""
        e_half, e_full = self._motor(hs)
        w_mid = self._speeds(w0, cmd, e_half)
        w_end = self._speeds(w0, cmd, e_full)
        if self.params.tau_m == 0.0:  # the rotors at their commands throughout: one torque for the four stages
            r_start = r_mid = r_end = self._rotor(cmd, eta)
        else:
            r_start, r_mid, r_end = self._rotor(w0, eta), self._rotor(w_mid, eta), self._rotor(w_end, eta)
        h2 = 0.5 * hs
        k1 = self._deriv(t, x, r_start, jj)
        k2 = self._deriv(t + h2, [x[i] + h2 * k1[i] for i in range(7)], r_mid, jj)
        k3 = self._deriv(t + h2, [x[i] + h2 * k2[i] for i in range(7)], r_mid, jj)
        k4 = self._deriv(t + hs, [x[i] + hs * k3[i] for i in range(7)], r_end, jj)
        h6 = hs / 6.0
        y = [x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in range(7)]
        q = rotation.normalized((y[0], y[1], y[2], y[3]))
        return [*q, y[4], y[5], y[6]], list(w_end)

    def check(self, t: float, x: list[float], w: list[float]) -> None:
        """Refuse a state with non-finite entries."""
        if not math.isfinite(sum(x) + sum(w)):  # a finite sum means every entry is finite
            for v in x + w:
                if not math.isfinite(v):
                    raise MultirotorError(f"t = {t:.6g} s: state became non-finite: {x + w}")

    def euler(self) -> tuple[float, float, float]:
        """Roll, pitch and the unwrapped yaw (rad) at the core's time."""
        return self._rp[0], self._rp[1], self.yaw

    def rotor_output(self) -> tuple[float, float, float, float]:
        """(thrust, tau_x, tau_y, tau_z) the rotors apply at the core's time (N, N.m)."""
        return rotors.applied(self.geometry, self.w, self.params.effectiveness(self.t))

    def inertia_now(self) -> tuple[float, float, float]:
        """J at the core's time."""
        return inertia(self.params, self.t)  # type: ignore[arg-type]

    def theta_true_now(self) -> tuple[float, float, float]:
        """theta = 1/J - 1 at the core's time."""
        jj = self.inertia_now()
        return (1.0 / jj[0] - 1.0, 1.0 / jj[1] - 1.0, 1.0 / jj[2] - 1.0)

    def disturbance_now(self) -> tuple[float, float, float]:
        """D at the core's time."""
        return self._dist(self.t)

    def advance(self, t: float, h: float, u: list[float]) -> list[float]:
        """The FMU core's step (plant_models/registry.py): t -> t + h with the speed commands u held; the outputs at t + h."""
        self.step(t, h, u)
        return self.outputs_now()

    def outputs_now(self) -> list[float]:
        """roll, pitch, yaw, p, q, r, the quaternion, the rotor speeds, the rotors' thrust and torque, J, theta_true, D."""
        thrust, tx, ty, tz = self.rotor_output()
        return [
            *self.euler(),
            *self.x[4:7],
            *self.x[0:4],
            *self.w,
            thrust,
            tx,
            ty,
            tz,
            *self.inertia_now(),
            *self.theta_true_now(),
            *self.disturbance_now(),
        ]

    def get_state(self) -> dict:
        """The complete state as plain data: the time, (q, omega), the rotor speeds, the unwrapped yaw."""
        return {"t": self.t, "x": list(self.x), "w": list(self.w), "yaw": self.yaw}

    def set_state(self, state: dict) -> None:
        """Continue from a state of `get_state`."""
        self.t = float(state["t"])
        self.x = [float(v) for v in state["x"]]
        self.w = [float(v) for v in state["w"]]
        self.yaw = float(state["yaw"])
        self._rp = rotation.to_euler((self.x[0], self.x[1], self.x[2], self.x[3]))[0:2]


def start(params: MultirotorParams, t0: float) -> MultirotorCore:
    """The plant's FMU core at the start time t0 (plant_models/registry.py). theta_true = 1/J - 1 is an output, so 1/J must be
    finite: ValueError naming the inertia when it is not, checked before the parameters are validated."""
    for name in ("J_x0", "J_y0", "J_z0", "J_x1", "J_y1", "J_z1"):
        j = getattr(params, name)
        if j > 0.0 and not math.isfinite(1.0 / j):
            raise ValueError(f"{name} = {j!r} kg.m2: 1/{name} is not finite (the theta_true output)")
    core = MultirotorCore(params)
    core.reset(t0)
    return core
