"""FMU slave: ESO-based control [36], as registered in fmu_src/control/controllers.py."""

import fmu_src.controller_slave as _slave


class ESOController(_slave.ControllerSlave):
    """The ESOController FMU: the shared controller slave over its registry entry (title, equations, parameters)."""
