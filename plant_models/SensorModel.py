"""FMU slave: the attitude and body-rate sensor (plant_models/sensor.py) between the plant and the controller."""

import fmu_src.fmi_runtime as _rt
from fmu_src.control.paramspec import fmu_parameters, from_flat
from plant_models.sensor import ANGLES, CHANNELS, SensorCore, SensorParams

WHAT = {
    "roll": "roll angle",
    "pitch": "pitch angle",
    "yaw": "yaw angle",
    "p": "body rate p",
    "q": "body rate q",
    "r": "body rate r",
}


class SensorModel(_rt.QuadSlave):
    description = (
        "Attitude and body-rate sensor: white noise, constant bias, bias random walk (counter-based, seeded), "
        "quantisation, first-order low-pass and a delay of n samples per channel; every default passes through"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for c in CHANNELS:
            self.add_input(c, "rad" if c in ANGLES else "rad/s", f"true {WHAT[c]} (from the plant)")
        for c in CHANNELS:
            self.add_output(
                f"{c}_meas",
                "rad" if c in ANGLES else "rad/s",
                f"measured {WHAT[c]}, sample of the start of the step (to the controller's input {c})",
            )
        self.add_parameters(fmu_parameters(SensorParams))

    def make_core(self, values):
        return SensorCore(from_flat(SensorParams, values))

    def retune_core(self, values):
        self.core.retune(from_flat(SensorParams, values))

    def publish(self):
        self._y[0:6] = self.core.out

    def compute(self, t, h):
        self._y[0:6] = self.core.step(t, h, self._u)
