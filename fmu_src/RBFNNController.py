"""FMU slave: RBFNN-based control [37], as registered in fmu_src/control/controllers.py."""

import fmu_src.controller_slave as _slave


class RBFNNController(_slave.ControllerSlave):
    """The RBFNNController FMU: the shared controller slave over its registry entry (title, equations, parameters)."""
