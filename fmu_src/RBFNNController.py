"""FMU slave: RBFNN-based control [37]; title, equations and parameters from its entry in fmu_src/control/controllers.py."""

import fmu_src.controller_slave as _slave


class RBFNNController(_slave.ControllerSlave):
    """The RBFNNController FMU: the shared controller slave over CONTROLLERS["RBFNNController"]."""
