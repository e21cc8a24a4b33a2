"""FMU slave: adaptive control with USDE (the paper's method).

Backstepping (25), (29) with the USDE (16) for G1 and the adaptive law (5) for theta = 1/J - 1.
"""

import fmu_src.controller_slave as _slave


class AdaptiveUSDEController(_slave.ControllerSlave):
    KIND = "AdaptiveUSDEController"
    description = (
        "Adaptive control with USDE (the paper's method): Backstepping (25), (29) with the USDE (16) for G1 "
        "and the adaptive law (5) for theta = 1/J - 1."
    )
