"""FMU slave: USDE-based control [18], as registered in fmu_src/control/controllers.py."""

import fmu_src.controller_slave as _slave


class USDEController(_slave.ControllerSlave):
    """The USDEController FMU: the shared controller slave over its registry entry (title, equations, parameters)."""
