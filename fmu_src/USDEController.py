"""FMU slave: USDE-based control [18]. Backstepping (25), (29) with a lumped USDE (42) for Dw = G1 + G2; theta_hat = 0."""

import fmu_src.controller_slave as _slave


class USDEController(_slave.ControllerSlave):
    KIND = "USDEController"
    description = "USDE-based control [18]: Backstepping (25), (29) with a lumped USDE (42) for Dw = G1 + G2; theta_hat = 0."
