"""FMU slave: the attitude reference Theta_d(t) and its derivatives (plant_models/reference.py)."""

import math
import sys

import fmu_src.fmi_runtime as _rt
from fmu_src.control.paramspec import fmu_parameters, from_flat
from plant_models.reference import AXES, ReferenceCore, ReferenceParams

LIMIT = sys.float_info.max / 2  # outputs are bounded below this (half the largest double: room for rounding)


def bounded(p: ReferenceParams) -> ReferenceParams:
    """`p`, validated, once its largest outputs are known to stay finite (checked here, not at every step).

    Bounds per axis: angle |offset| + |amp|; sine: rate |amp| omega, acceleration |amp| omega^2; smoothed
    step: rate 1.875 |amp| / t_rise, acceleration 5.774 |amp| / t_rise^2 (the quintic's largest slopes)."""
    p.validate()
    for a in AXES:
        off, amp = getattr(p, f"offset_{a}"), getattr(p, f"amp_{a}")
        if not abs(off) + abs(amp) < LIMIT:
            raise ValueError(
                f"offset_{a} = {off!r} rad, amp_{a} = {amp!r} rad: the reference angle |offset| + |amp| "
                f"must stay below {LIMIT:.3g} rad"
            )
        if p.mode == 0:
            w = getattr(p, f"omega_{a}")
            if not (2.0 * abs(amp) * w < LIMIT and 2.0 * abs(amp) * w * w < LIMIT):
                raise ValueError(
                    f"amp_{a} = {amp!r} rad, omega_{a} = {w!r} rad/s: the reference rate |amp| omega and "
                    f"acceleration |amp| omega^2 must stay below {LIMIT:.3g}"
                )
        elif p.mode == 2:
            tr, tr2 = p.t_rise, p.t_rise * p.t_rise
            rate = 1.875 / tr * abs(amp)
            acc = 5.774 / tr2 * abs(amp) if tr2 > 0.0 else math.inf
            if not (rate < LIMIT and acc < LIMIT):
                raise ValueError(
                    f"amp_{a} = {amp!r} rad, t_rise = {tr!r} s: the smoothed step's rate 1.875 |amp| / t_rise "
                    f"and acceleration 5.774 |amp| / t_rise^2 must stay below {LIMIT:.3g} (and t_rise^2 > 0)"
                )
    return p


class AttitudeReference(_rt.QuadSlave):
    description = (
        "Attitude reference: sine (default, 0.2 sin(0.5 t) rad on every axis, the paper scenario's "
        "assumption), constant or quintic smoothed step; angle, rate and acceleration"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for a in AXES:
            self.add_output(f"{a}_ref", "rad", f"reference {a} angle")
        for a in AXES:
            self.add_output(f"{a}_ref_dot", "rad/s", f"first time derivative of the reference {a} angle")
        for a in AXES:
            self.add_output(f"{a}_ref_ddot", "rad/s2", f"second time derivative of the reference {a} angle")
        self.add_parameters(fmu_parameters(ReferenceParams))

    def make_core(self, values):
        return ReferenceCore(bounded(from_flat(ReferenceParams, values)), self.time)

    def retune_core(self, values):
        self.core.retune(bounded(from_flat(ReferenceParams, values)))

    def publish(self):
        ang, vel, acc = self.core.outputs()
        y = self._y  # outputs in declaration order: angles, rates, accelerations
        y[0:3] = ang
        y[3:6] = vel
        y[6:9] = acc

    def compute(self, t, h):
        self.core.t = t + h
        self.publish()
