"""A controller of one's own for `quadcosim compare`: PD on the Euler-angle error plus a first-order disturbance
observer, with the controllers' interface (15 inputs, tau_x/y/z). Model: dx2/dt = tau + d, x2 = R(Theta) Omega."""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

ANGLES = ("roll", "pitch", "yaw")
INPUTS = (*ANGLES, "p", "q", "r", *(a + s for s in ("_ref", "_ref_dot", "_ref_ddot") for a in ANGLES))


class MyController(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.kp, self.kd, self.L = 25.0, 10.0, 50.0  # PD gains [1/s2, 1/s], observer bandwidth [rad/s]
        for name in INPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("tau_x", "tau_y", "tau_z"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        for name in ("kp", "kd", "L"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.z = None  # observer state: d_hat = z + L x2

    def do_step(self, current_time, step_size):
        ph, th, p, q, r = self.roll, self.pitch, self.p, self.q, self.r
        x2 = (
            p + math.sin(ph) * math.tan(th) * q + math.cos(ph) * math.tan(th) * r,
            math.cos(ph) * q - math.sin(ph) * r,
            (math.sin(ph) * q + math.cos(ph) * r) / math.cos(th),
        )  # dTheta/dt, paper eq. (2)
        if self.z is None:
            self.z = [-self.L * x for x in x2]  # d_hat(0) = 0
        tau = []
        for i, a in enumerate(ANGLES):
            e, de = getattr(self, a) - getattr(self, a + "_ref"), x2[i] - getattr(self, a + "_ref_dot")
            d_hat = self.z[i] + self.L * x2[i]
            u = getattr(self, a + "_ref_ddot") - self.kd * de - self.kp * e - d_hat
            self.z[i] += step_size * (-self.L * self.z[i] - self.L * (self.L * x2[i] + u))  # d_hat' = L (d - d_hat)
            tau.append(u)
        self.tau_x, self.tau_y, self.tau_z = tau
        return True
