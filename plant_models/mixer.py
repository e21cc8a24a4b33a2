"""Rotor mixer of the realistic loop: the controller's torque and a collective thrust to four rotor speed commands, with
desaturation, a command delay and the delivered torque measured from the rotors' speeds (native/src/core/qc_mixer.c,
operation for operation).

At the step t_k -> t_k + h, from the commanded torque tau = (tau_x, tau_y, tau_z) and the collective thrust T (m g, the
hover thrust, unless thrust_source = 1 takes the `thrust_cmd` input), with the allocation of plant_models/rotors.py
and the thrust limits f_min = k_f w_min |w_min|, f_max = k_f w_max^2 of each rotor:

    v_i = bx_i tau_x + by_i tau_y          roll and pitch share of rotor i's thrust
    y_i = bz_i tau_z                       yaw share
    1. roll and pitch first: if max v - min v > f_max - f_min, v is scaled down to fit and the yaw share dropped
    2. then yaw: y is scaled by the largest lambda in [0, 1] with max(v + lambda y) - min(v + lambda y) <= f_max - f_min
    3. then thrust: t = T / 4 moved into [f_min - min(v + y), f_max - max(v + y)] (the nearest point)
    f_i = t + (v_i + y_i),  w_cmd_i = sign(f_i) sqrt(|f_i| / k_f)        the speed whose thrust k_f w |w| is f_i

so that a saturated rotor sacrifices thrust before yaw and yaw before roll and pitch (the priority of PX4's
sequential desaturation, ControlAllocationSequentialDesaturation); `saturated` is 1 in a step where any of the
three changed the command. When every f_i is within its limits nothing is changed: tau and T are allocated exactly.
The commands pass a delay of `delay` samples (the motor-command path: ESC update and bus latency), with the hover
speed as the history before the run. From the rotor speeds the plant reports at t_k (ESC telemetry) the mixer
computes, with its own rotor constants and no knowledge of a fault, the delivered thrust and torque
(`thrust_applied`, `tau_applied_*`: rotors.applied with eta = 1), for a controller's tau_applied inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from fmu_src.control.paramspec import par

from . import rotors
from .multirotor import MultirotorParams, range_problem

MAX_DELAY = 1000  # samples: the delay line of the native FMU is a fixed array of this length
_VEHICLE = ("config", "arm", "k_f", "k_m", "w_min", "w_max", "mass", "gravity")


def _vehicle(name: str):  # MultirotorParams' field of this name, default and metadata: the two FMUs agree by default
    f = next(f for f in fields(MultirotorParams) if f.name == name)
    m = f.metadata
    return par(f.default, m["unit"], m["description"], m["min"], m["max"], integer=m["integer"])


class MixerError(ArithmeticError):
    """A command or a measured speed is not finite."""


@dataclass(frozen=True)
class MixerParams:
    """Mixer parameters; every field is an FMU parameter of the same name (this module's docstring)."""

    config: int = _vehicle("config")
    arm: float = _vehicle("arm")
    k_f: float = _vehicle("k_f")
    k_m: float = _vehicle("k_m")
    w_min: float = _vehicle("w_min")
    w_max: float = _vehicle("w_max")
    mass: float = _vehicle("mass")
    gravity: float = _vehicle("gravity")
    thrust_source: int = par(0, "1", "collective thrust: 0 = hover thrust m g, 1 = the thrust_cmd input", 0, 1, integer=True)
    delay: int = par(
        0, "1", f"delay of the speed commands in samples (communication steps), 0 to {MAX_DELAY}", 0, MAX_DELAY, integer=True
    )

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its valid range."""
        for f in fields(self):
            problem = range_problem(f, getattr(self, f.name))
            if problem:
                raise ValueError(problem)
        for name in ("config", "thrust_source", "delay"):
            value = getattr(self, name)
            if int(value) != value:
                raise ValueError(f"{name} = {value!r}: must be an integer")
        if not self.w_min < self.w_max:
            raise ValueError(f"w_min = {self.w_min!r} rad/s: must be below w_max = {self.w_max!r}")


def _spread(v: list[float]) -> float:
    return max(v) - min(v)


def _yaw_scale(v: list[float], y: list[float], room: float) -> float:
    """The largest lambda in [0, 1] with (v_i + lambda y_i) - (v_j + lambda y_j) <= room for every pair."""
    lam = 1.0
    for i in range(4):
        for j in range(4):
            dy = y[i] - y[j]
            if dy > 0.0:
                lam = min(lam, (room - (v[i] - v[j])) / dy)
    return max(lam, 0.0)


def allocate(g: rotors.Geometry, tau: list[float], thrust: float, f_min: float, f_max: float) -> tuple[list[float], bool]:
    """The four rotor thrusts for (thrust, tau) within [f_min, f_max], desaturated (this module's docstring), and
    whether the desaturation changed anything."""
    v = [g.bx[i] * tau[0] + g.by[i] * tau[1] for i in range(4)]
    y = [g.bz[i] * tau[2] for i in range(4)]
    room = f_max - f_min
    changed = False
    s = _spread(v)
    if s > room:
        k = room / s
        v = [vi * k for vi in v]
        y = [0.0, 0.0, 0.0, 0.0]
        changed = True
    elif _spread([v[i] + y[i] for i in range(4)]) > room:
        lam = _yaw_scale(v, y, room)
        y = [lam * yi for yi in y]
        changed = True
    u = [v[i] + y[i] for i in range(4)]
    t = 0.25 * thrust
    lo, hi = f_min - min(u), f_max - max(u)
    if t < lo or t > hi:
        t = lo if t < lo else hi
        changed = True
    f = [t + u[i] for i in range(4)]
    return [f_min if fi < f_min else f_max if fi > f_max else fi for fi in f], changed


class MixerCore:
    """The mixer's state: the step counter, the delay line and the published outputs."""

    def __init__(self, params: MixerParams, t0: float = 0.0) -> None:
        """The core of these parameters (validated); t0, the FMU core's start time, plays no part."""
        params.validate()
        self.params = params
        self.geometry = rotors.geometry(params.config, params.arm, params.k_f, params.k_m)
        self.f_min = params.k_f * rotors.signed_square(params.w_min)
        self.f_max = params.k_f * (params.w_max * params.w_max)
        w = rotors.hover_speed(params.mass, params.gravity, params.k_f)
        self.hover = min(max(w, params.w_min), params.w_max)
        self.k = 0
        self.out = [self.hover] * 4  # the speed commands published
        self.applied: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # (T, tau) from the measured speeds
        self.saturated = 0.0
        # the last `delay` commands, slot k % delay holding the command of k - delay (a fixed length from the start)
        self.line: list[list[float]] = [[self.hover] * 4] * int(params.delay)

    def step(self, t: float, tau: list[float], thrust_cmd: float, w_meas: list[float]) -> list[float]:
        """The commands of sample k from the torque and thrust commands at t_k = t; publishes them (delayed), the
        delivered thrust and torque of the measured speeds and the saturation flag."""
        p = self.params
        for name, x in (*zip(("tau_cmd_x", "tau_cmd_y", "tau_cmd_z"), tau, strict=True), ("thrust_cmd", thrust_cmd)):
            if not math.isfinite(x) and (name != "thrust_cmd" or p.thrust_source == 1):
                raise MixerError(f"t = {t:.6g} s: the command {name} = {x!r} is not finite")
        for i, w in enumerate(w_meas):
            if not math.isfinite(w):
                raise MixerError(f"t = {t:.6g} s: the measured rotor speed w_{i + 1} = {w!r} rad/s is not finite")
        thrust = thrust_cmd if p.thrust_source == 1 else p.mass * p.gravity
        f, changed = allocate(self.geometry, tau, thrust, self.f_min, self.f_max)
        cmd = [rotors.speed_for(fi, p.k_f) for fi in f]
        n = int(p.delay)
        if n:
            j = self.k % n
            cmd, self.line[j] = self.line[j], cmd
        self.k += 1
        self.out = cmd
        self.applied = rotors.applied(self.geometry, w_meas, (1.0, 1.0, 1.0, 1.0))
        self.saturated = 1.0 if changed else 0.0
        return cmd

    def advance(self, t: float, h: float, u: list[float]) -> list[float]:
        """The FMU core's step (plant_models/registry.py): u = tau_cmd x, y, z, thrust_cmd, the measured speeds w_1 .. w_4."""
        self.step(t, u[0:3], u[3], u[4:8])
        return self.outputs_now()

    def outputs_now(self) -> list[float]:
        """w_cmd_1 .. 4, the delivered tau_x, tau_y, tau_z and thrust, the saturation flag (hover and 0 before the
        first step)."""
        a = self.applied
        return [*self.out, a[1], a[2], a[3], a[0], self.saturated]

    def get_state(self) -> dict:
        """The complete state as plain data."""
        return {
            "k": self.k,
            "line": [list(v) for v in self.line],
            "out": list(self.out),
            "applied": list(self.applied),
            "saturated": self.saturated,
        }

    def set_state(self, state: dict) -> None:
        """Continue from a state of `get_state`."""
        self.k = int(state["k"])
        self.line = [[float(x) for x in v] for v in state["line"]]
        self.out = [float(v) for v in state["out"]]
        self.applied = tuple(float(v) for v in state["applied"])  # type: ignore[assignment]
        self.saturated = float(state["saturated"])
