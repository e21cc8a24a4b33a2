"""FMU slave: the attitude reference Theta_d(t) and its derivatives (plant_models/reference.py)."""

import fmu_src.fmi_runtime as _rt
from fmu_src.control.paramspec import fmu_parameters, from_flat
from plant_models.reference import AXES, ReferenceCore, ReferenceParams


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
        y = self._y  # outputs in declaration order: angles, rates, accelerations
        y[0:3] = ang
        y[3:6] = vel
        y[6:9] = acc

    def compute(self, t, h):
        self.core.t = t + h
        self.publish()
