"""FMU slave: the attitude reference Theta_d(t) and its derivatives (plant_models/reference.py)."""

import math

import fmu_src.fmi_runtime as _rt
from fmu_src.control.paramspec import fmu_parameters, from_flat
from plant_models.reference import AXES, ReferenceCore, ReferenceParams


class ReferenceOverflow(ArithmeticError):
    """A reference output overflowed (the parameters make it too large)."""


class AttitudeReference(_rt.QuadSlave):
    description = ("Attitude reference: sine (default, 0.2 sin(0.5 t) rad on every axis, the paper scenario's "
                   "assumption), constant or quintic smoothed step; angle, rate and acceleration")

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
        return ReferenceCore(from_flat(ReferenceParams, values), self.time)

    def retune_core(self, values):
        self.core.retune(from_flat(ReferenceParams, values))

    def publish(self):
        ang, vel, acc = self.core.outputs()
        if not math.isfinite(sum(ang) + sum(vel) + sum(acc)):  # a finite sum means every output is finite
            self._check_finite(ang, vel, acc)
        y = self._y  # outputs in declaration order: angles, rates, accelerations
        y[0:3] = ang
        y[3:6] = vel
        y[6:9] = acc

    def _check_finite(self, *groups):
        """Raise (a failed step, or a refused initialization) naming the first non-finite output; outputs unchanged."""
        for suffix, values in zip(("_ref", "_ref_dot", "_ref_ddot"), groups, strict=True):
            for a, v in zip(AXES, values, strict=True):
                if not math.isfinite(v):
                    raise ReferenceOverflow(f"t = {self.core.t:.6g} s: reference output {a}{suffix} = {v!r} is not finite: "
                                            f"the amplitude, frequency or rise time make it overflow")

    def compute(self, t, h):
        self.core.t = t + h
        self.publish()
