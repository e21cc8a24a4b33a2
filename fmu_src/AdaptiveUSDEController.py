"""FMU slave: Adaptive control with USDE (the paper's method), as registered in fmu_src/control/controllers.py."""

import fmu_src.controller_slave as _slave


class AdaptiveUSDEController(_slave.ControllerSlave):
    """The AdaptiveUSDEController FMU: the shared controller slave over its registry entry (title, equations, parameters)."""
