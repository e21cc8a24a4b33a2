"""The FMU slave shared by the five controllers: maps FMI variables to `BacksteppingController`.

Sampled-data semantics: fmi2DoStep(t_k, h) reads the inputs set at t_k, computes tau_k, publishes it
and advances the estimator to t_k + h. The outputs therefore do not depend directly on inputs set
after the step (ModelStructure: no direct feedthrough); the plant holds tau_k over [t_k, t_k + h].

The optional inputs tau_applied_x/y/z (declared after the parameters, so every older value reference stays)
carry the torque an actuator applied over the last step; the estimator reads them only when the parameter
tau_source is 1 (fmu_src/control/backstepping.py).
"""

from fmu_src.control.backstepping import APPLIED_TORQUE_INPUTS
from fmu_src.control.controllers import CONTROLLERS, ControllerKind
from fmu_src.fmi_runtime import QuadSlave

ANGLES = ("roll", "pitch", "yaw")
RATES = ("p", "q", "r")


class ControllerSlave(QuadSlave):
    """Base of every controller slave: a subclass named like a registry entry (CONTROLLERS) is that FMU."""

    kind: ControllerKind

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.kind = CONTROLLERS[cls.__name__]
        cls.description = cls.kind.fmu_description

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        kind = self.kind
        for a in ANGLES:
            self.add_input(a, "rad", f"measured {a} angle (from the plant)")
        for w in RATES:
            self.add_input(w, "rad/s", f"measured body rate {w} (from the plant)")
        for a in ANGLES:
            self.add_input(f"{a}_ref", "rad", f"reference {a} angle")
        for a in ANGLES:
            self.add_input(f"{a}_ref_dot", "rad/s", f"reference {a} rate")
        for a in ANGLES:
            self.add_input(f"{a}_ref_ddot", "rad/s2", f"reference {a} acceleration")
        for a in "xyz":
            self.add_output(
                f"tau_{a}", "N.m", f"control torque about body {a}, computed from the inputs at the start of the step"
            )
        for a in ANGLES:
            self.add_output(f"e_{a}", "rad", f"attitude tracking error e_Theta = {a} - {a}_ref at the start of the step")
        for a in "xyz":
            self.add_output(
                f"theta_hat_{a}", "1", f"estimate of theta_{a} = 1/J_{a} - 1 used for the torque (0 if not estimated)"
            )
        for a in "xyz":
            self.add_output(f"G1_hat_{a}", "rad/s2", f"lumped estimate subtracted by the control law: {kind.lumped_meaning}")
        self.add_parameters(kind.parameters())
        for name in APPLIED_TORQUE_INPUTS:
            self.add_input(
                name,
                "N.m",
                f"torque applied about body {name[-1]} over the last step (from an actuator); read only when tau_source = 1",
            )

    def make_core(self, values):
        return self.kind.build(values)

    def retune_core(self, values):
        self.core.catch_up(self._u[15:18])  # the update of the last step runs with the parameters of that step
        self.kind.retune(self.core, values)

    def publish(self):
        c = self.core
        y = self._y  # outputs in declaration order: tau, e, theta_hat, G1_hat
        y[0:3] = c.tau
        y[3:6] = c.e_theta
        y[6:9] = c.theta_used
        y[9:12] = c.lumped_hat

    def compute(self, t, h):
        u = self._u  # inputs in declaration order: angles, rates, reference, its rate and acceleration, applied torque
        c = self.core
        c.step(t, h, u[0:3], u[3:6], u[6:9], u[9:12], u[12:15], u[15:18])
        y = self._y  # publish(), inlined on the hot path
        y[0:3] = c.tau
        y[3:6] = c.e_theta
        y[6:9] = c.theta_used
        y[9:12] = c.lumped_hat
