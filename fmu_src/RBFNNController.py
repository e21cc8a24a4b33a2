"""FMU slave: RBFNN-based control [37].

Backstepping (25), (29) with an RBF network (44)-(45) for Dw = G1 + G2; theta_hat = 0.
"""

import fmu_src.controller_slave as _slave


class RBFNNController(_slave.ControllerSlave):
    KIND = "RBFNNController"
    description = (
        "RBFNN-based control [37]: Backstepping (25), (29) with an RBF network (44)-(45) for Dw = G1 + G2; theta_hat = 0."
    )
