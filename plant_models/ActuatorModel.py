"""FMU slave: the torque actuator (plant_models/actuator.py) between the controller and the plant."""

import fmu_src.fmi_runtime as _rt
from fmu_src.control.paramspec import fmu_parameters, from_flat
from plant_models.actuator import AXES, ActuatorCore, ActuatorParams


class ActuatorModel(_rt.QuadSlave):
    description = (
        "Torque actuator: a delay of n samples, saturation, first-order motor lag and rate limit per axis; "
        "outputs the applied torque; every default passes the command through"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for a in AXES:
            self.add_input(f"tau_cmd_{a}", "N.m", f"commanded torque about body {a} (from the controller's tau_{a})")
        for a in AXES:
            self.add_output(
                f"tau_applied_{a}",
                "N.m",
                f"torque applied about body {a}, held over the step (to the plant's tau_{a})",
            )
        self.add_parameters(fmu_parameters(ActuatorParams))

    def make_core(self, values):
        return ActuatorCore(from_flat(ActuatorParams, values))

    def retune_core(self, values):
        self.core.retune(from_flat(ActuatorParams, values))

    def publish(self):
        self._y[0:3] = self.core.out

    def compute(self, t, h):
        self._y[0:3] = self.core.step(h, self._u)
