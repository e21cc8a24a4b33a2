"""FMU slave: Adaptive control [35]. Backstepping (25), (29) with the adaptive law (5) only: G1_hat = 0."""

import fmu_src.controller_slave as _slave


class AdaptiveController(_slave.ControllerSlave):
    KIND = "AdaptiveController"
    description = "Adaptive control [35]: Backstepping (25), (29) with the adaptive law (5) only: G1_hat = 0."
