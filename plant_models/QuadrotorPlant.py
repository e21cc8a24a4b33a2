"""FMU slave: the quadrotor attitude plant (plant_models/quadrotor.py) with its truth signals."""

import math

import fmu_src.fmi_runtime as _rt
from fmu_src.control.paramspec import fmu_parameters, from_flat
from plant_models.quadrotor import PlantParams, QuadrotorCore

TORQUES = ("tau_x", "tau_y", "tau_z")


class QuadrotorPlant(_rt.QuadSlave):
    description = (
        "Quadrotor rigid-body attitude dynamics (paper eqs. (1)-(2)) with an inertia switch at t_switch "
        "(eq. (40)) and external disturbance torques D(t); RK4 with the torque held over a step"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in TORQUES:
            self.add_input(name, "N.m", f"control torque about body {name[-1]}, held over the step")
        for name, what in (("roll", "roll angle phi"), ("pitch", "pitch angle theta"), ("yaw", "yaw angle psi")):
            self.add_output(name, "rad", f"{what} (Euler angle, state)")
        for name in ("p", "q", "r"):
            self.add_output(name, "rad/s", f"body rate {name} (state)")
        for a in "xyz":
            self.add_output(f"J_{a}", "kg.m2", f"true inertia J_{a} (truth)")
        for a in "xyz":
            self.add_output(f"theta_true_{a}", "1", f"true theta_{a} = 1/J_{a} - 1 (truth)")
        for a in "xyz":
            self.add_output(f"D_{a}", "N.m", f"disturbance torque D_{a}(t) (truth)")
        for a in "xyz":
            self.add_output(
                f"G1_true_{a}",
                "rad/s2",
                f"true lumped term G1_{a} = [dR/dt Omega + R J^-1(-Omega x J Omega + D) + (R - I) tau]_{a} (truth)",
                depends=TORQUES,
                lazy=True,
            )
        self.add_parameters(fmu_parameters(PlantParams))

    def refresh_outputs(self):
        # G1_true depends on the torque set after the step: computed when read, once per new torque or state.
        if self.core is not None:
            g = self.core.g1_true(self._u)
            s = g[0] + g[1] + g[2]
            if s - s == 0.0 or all(map(math.isfinite, g)):  # s - s is 0 for a finite sum: every entry is finite
                self._y[15:18] = g
            else:
                self._g1_overflow(g)
        self._lazy_stale = False

    def _g1_overflow(self, g):
        """G1_true overflowed (a huge torque input): keep the last finite value, log it, fail the next step."""
        u = self._u
        msg = (
            f"{self.instance_name}: t = {self.time:.6g} s: G1_true = ({g[0]!r}, {g[1]!r}, {g[2]!r}) is not finite "
            f"for the torque (tau_x, tau_y, tau_z) = ({u[0]:.6g}, {u[1]:.6g}, {u[2]:.6g}) N.m; "
            f"G1_true keeps its last finite value"
        )
        self.log(msg, _rt.Fmi2Status.error)
        self._fail(msg)

    def make_core(self, values):
        for name in ("J_x0", "J_y0", "J_z0", "J_x1", "J_y1", "J_z1"):  # theta_true = 1/J - 1 is an output
            j = values[name]
            if j > 0.0 and not math.isfinite(1.0 / j):  # (j <= 0 and non-finite j: PlantParams.validate)
                raise ValueError(f"{name} = {j!r} kg.m2: 1/{name} is not finite (the theta_true output)")
        core = QuadrotorCore(from_flat(PlantParams, values))
        core.reset(self.time)
        return core

    def retune_core(self, values):
        raise ValueError("the plant has no tunable parameters")

    def publish(self):
        core = self.core
        y = self._y  # outputs in declaration order: states, J, theta_true, D, G1_true (lazy)
        y[0:6] = core.x
        y[6:9] = core.inertia_now()
        y[9:12] = core.theta_true_now()
        y[12:15] = core.disturbance_now()
        self._lazy_stale = True

    def compute(self, t, h):
        self.core.step(t, h, self._u)  # _u: the torque, held over the step
        self.publish()
