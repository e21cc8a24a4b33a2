"""FMU slave: Adaptive control [35], as registered in fmu_src/control/controllers.py."""

import fmu_src.controller_slave as _slave


class AdaptiveController(_slave.ControllerSlave):
    """The AdaptiveController FMU: the shared controller slave over its registry entry (title, equations, parameters)."""
