"""FMU slave: ESO-based control [36].

Backstepping (25), (29) with a second-order linear ESO (43) for Dw = G1 + G2; theta_hat = 0.
"""

import fmu_src.controller_slave as _slave


class ESOController(_slave.ControllerSlave):
    KIND = "ESOController"
    description = (
        "ESO-based control [36]: Backstepping (25), (29) with a second-order linear ESO (43) for Dw = G1 + G2; theta_hat = 0."
    )
