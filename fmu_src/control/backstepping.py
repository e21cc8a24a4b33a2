"""Backstepping attitude controller (paper eqs. (24)-(29)) over an exchangeable estimator.

With x1 = Theta, x2 = R(Theta) Omega:

    e_Theta = x1 - x1d                                  (24)
    xbar2   = -k_Theta e_Theta + dx1d                    (25)
    e_Omega = x2 - xbar2
    dxbar2  = -k_Theta (x2 - dx1d) + ddx1d               (measurable: no numerical differentiation)
    v       = -k_Omega e_Omega + dxbar2 - e_Theta
    tau     = v - G1_hat - R diag(theta_hat) tau        (29), solved exactly:
              (I + R diag(theta_hat)) tau = v - G1_hat

Order within a communication step t_k -> t_k + h (DESIGN section 3): tau_k from the estimator state
at t_k, then the estimator advances to t_k + h with x2_k, tau_k and e_Omega_k.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .estimator import ControllerError, Estimator
from .paramspec import par
from .linalg3 import SingularMatrixError, Vec3, euler_rate_matrix, matvec, solve_i_plus_r_diag


@dataclass(frozen=True)
class BacksteppingGains:
    """Feedback gains of eqs. (25) and (29) (paper Table 1)."""

    k_Theta: float = par(5.0, "1/s", "attitude-loop gain k_Theta, eq. (25) (paper Table 1); > 0", 0.0, tunable=True)
    k_Omega: float = par(10.0, "1/s", "rate-loop gain k_Omega, eq. (29) (paper Table 1); > 0", 0.0, tunable=True)
    cond_max: float = par(1e8, "1", "largest condition number of I + R diag(theta_hat) accepted", 1.0, tunable=True)

    def validate(self) -> None:
        if not (math.isfinite(self.k_Theta) and self.k_Theta > 0.0):
            raise ValueError(f"k_Theta = {self.k_Theta!r} 1/s: must be finite and > 0")
        if not (math.isfinite(self.k_Omega) and self.k_Omega > 0.0):
            raise ValueError(f"k_Omega = {self.k_Omega!r} 1/s: must be finite and > 0")
        if not (math.isfinite(self.cond_max) and self.cond_max >= 1.0):
            raise ValueError(f"cond_max = {self.cond_max!r}: must be finite and >= 1")


class BacksteppingController:
    """The shared control law; all five controllers differ only in `estimator`."""

    def __init__(self, gains: BacksteppingGains, estimator: Estimator) -> None:
        gains.validate()
        self.gains = gains
        self.estimator = estimator
        self.tau: Vec3 = (0.0, 0.0, 0.0)
        self.e_theta: Vec3 = (0.0, 0.0, 0.0)
        self.lumped_hat: Vec3 = (0.0, 0.0, 0.0)
        self.theta_used: Vec3 = estimator.theta_hat  # the theta_hat that produced tau (diagnostic)

    def retune(self, gains: BacksteppingGains) -> None:
        gains.validate()
        self.gains = gains

    def step(self, t: float, h: float, theta: Vec3, omega: Vec3, ref: Vec3, dref: Vec3, ddref: Vec3) -> Vec3:
        """Compute tau_k from the measurements at t_k, then advance the estimator to t_k + h."""
        g = self.gains
        kt, ko = g.k_Theta, g.k_Omega
        r = euler_rate_matrix(theta[0], theta[1])
        x2 = matvec(r, omega)
        e_th = (theta[0] - ref[0], theta[1] - ref[1], theta[2] - ref[2])
        e_om = (
            x2[0] + kt * e_th[0] - dref[0],
            x2[1] + kt * e_th[1] - dref[1],
            x2[2] + kt * e_th[2] - dref[2],
        )
        v = (
            -ko * e_om[0] - kt * (x2[0] - dref[0]) + ddref[0] - e_th[0],
            -ko * e_om[1] - kt * (x2[1] - dref[1]) + ddref[1] - e_th[1],
            -ko * e_om[2] - kt * (x2[2] - dref[2]) + ddref[2] - e_th[2],
        )
        est = self.estimator
        lumped = est.lumped(x2)
        rhs = (v[0] - lumped[0], v[1] - lumped[1], v[2] - lumped[2])
        if est.uses_theta:
            th = est.theta_hat
            try:
                tau = solve_i_plus_r_diag(r, th, rhs, g.cond_max)
            except SingularMatrixError as exc:
                raise ControllerError(
                    f"t = {t:.6g} s: algebraic loop (I + R diag(theta_hat)) tau = v - G1_hat cannot be solved: "
                    f"{exc}; theta_hat = ({th[0]:.6g}, {th[1]:.6g}, {th[2]:.6g}). theta_hat <= -1 means a "
                    f"negative or infinite inverse inertia: raise theta_min above -1"
                ) from None
        else:
            tau = rhs
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1]) and math.isfinite(tau[2])):
            raise ControllerError(f"t = {t:.6g} s: torque became non-finite: {tau}")
        self.tau = tau
        self.e_theta = e_th
        self.lumped_hat = lumped
        self.theta_used = est.theta_hat
        est.advance(h, r, x2, tau, e_om)
        return tau

    def get_state(self) -> dict:
        return {
            "tau": list(self.tau),
            "e_theta": list(self.e_theta),
            "lumped_hat": list(self.lumped_hat),
            "theta_used": list(self.theta_used),
            "estimator": self.estimator.get_state(),
        }

    def set_state(self, state: dict) -> None:
        self.tau = tuple(state["tau"])
        self.e_theta = tuple(state["e_theta"])
        self.lumped_hat = tuple(state["lumped_hat"])
        self.theta_used = tuple(state["theta_used"])
        self.estimator.set_state(state["estimator"])
