"""Geometric tracking control on SO(3) (Lee, Leok and McClamroch, "Geometric tracking control of a quadrotor UAV on
SE(3)", IEEE CDC 2010, the attitude controller (10)-(11), its eqs. for e_R and e_Omega):

    e_R     = 1/2 vee(R_d^T R - R^T R_d)
    e_Omega = Omega - R^T R_d Omega_d
    M       = -k_R e_R - k_Omega e_Omega + Omega x J_hat Omega - J_hat (hat(Omega) R^T R_d Omega_d - R^T R_d dOmega_d)

with R, R_d the rotations of Theta and Theta_d and Omega_d, dOmega_d the reference's body angular velocity and
acceleration (attitude.py); the last term is J_hat times alpha_r = R^T R_d dOmega_d - Omega x R^T R_d Omega_d.
J_hat is the nominal inertia (NominalInertia, indi_law.py). The law has no internal state: M_k depends on the inputs
at t_k only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .attitude import body_motion, dcm, euler_error, quat_from_euler, reference_in_body, relative
from .butterworth import vec3
from .estimator import check_positive, check_torque
from .indi_law import NominalInertia
from .laws import ControlLaw
from .linalg3 import Vec3
from .paramspec import par
from .varspec import out

# Lee et al.'s example: k_R = 8.81, k_Omega = 2.54 for J = diag(0.0820, 0.0845, 0.1377) kg.m2; scaled by the ratio of
# the traces, tr(J_hat) / tr(J_Lee) = 0.64 / 0.3042, so that k_R / J and k_Omega / J (the closed loop's natural
# frequency squared and twice its damping times it) stay the example's on average over the axes.
TRACE_RATIO = (0.16 + 0.16 + 0.32) / (0.0820 + 0.0845 + 0.1377)


@dataclass(frozen=True)
class GeometricGains:
    """Lee et al.'s attitude gains, scaled to this vehicle (TRACE_RATIO)."""

    k_R: float = par(8.81 * TRACE_RATIO, "N.m", "attitude gain k_R (Lee et al. 8.81, x 2.104); > 0", 0.0, tunable=True)
    k_W: float = par(2.54 * TRACE_RATIO, "N.m.s", "Lee's rate gain k_Omega (2.54, x 2.104); > 0", 0.0, tunable=True)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its range."""
        check_positive("k_R", self.k_R, "N.m")
        check_positive("k_W", self.k_W, "N.m.s")


class GeometricController:
    """Lee, Leok and McClamroch's attitude tracking law (module docstring)."""

    estimator = None  # a law of its own: it estimates neither theta nor a lumped term
    theta_used: Vec3 = (0.0, 0.0, 0.0)
    lumped_hat: Vec3 = (0.0, 0.0, 0.0)

    def __init__(self, gains: GeometricGains, inertia: NominalInertia) -> None:
        self.retune(gains, inertia)
        self.tau: Vec3 = (0.0, 0.0, 0.0)
        self.e_theta: Vec3 = (0.0, 0.0, 0.0)
        self.e_R: Vec3 = (0.0, 0.0, 0.0)
        self.e_Omega: Vec3 = (0.0, 0.0, 0.0)

    def retune(self, gains: GeometricGains, inertia: NominalInertia) -> None:
        """New gains and inertia (validated)."""
        gains.validate()
        inertia.validate()
        self.gains, self.inertia = gains, inertia

    def step(
        self,
        t: float,
        h: float,
        theta: Vec3,
        omega: Vec3,
        ref: Vec3,
        dref: Vec3,
        ddref: Vec3,
        extra: Sequence[float] | None = None,
    ) -> Vec3:
        """M_k from the measurements at t_k (module docstring)."""
        rel = relative(dcm(quat_from_euler(theta[0], theta[1], theta[2])), dcm(quat_from_euler(ref[0], ref[1], ref[2])))
        # R_d^T R - R^T R_d = rel^T - rel: its vee is (rel[1][2] - rel[2][1], rel[2][0] - rel[0][2], rel[0][1] - rel[1][0]).
        e_r = (
            0.5 * (rel[1][2] - rel[2][1]),
            0.5 * (rel[2][0] - rel[0][2]),
            0.5 * (rel[0][1] - rel[1][0]),
        )
        omega_d, domega_d = body_motion(ref, dref, ddref)
        wr, ar = reference_in_body(rel, omega, omega_d, domega_d)
        e_w = (omega[0] - wr[0], omega[1] - wr[1], omega[2] - wr[2])
        g, j = self.gains, self.inertia
        kr, kw = g.k_R, g.k_W
        j0, j1, j2 = j.J_hat_x, j.J_hat_y, j.J_hat_z
        o0, o1, o2 = omega
        h0, h1, h2 = j0 * o0, j1 * o1, j2 * o2  # J_hat Omega
        tau = (
            -kr * e_r[0] - kw * e_w[0] + (o1 * h2 - o2 * h1) + j0 * ar[0],
            -kr * e_r[1] - kw * e_w[1] + (o2 * h0 - o0 * h2) + j1 * ar[1],
            -kr * e_r[2] - kw * e_w[2] + (o0 * h1 - o1 * h0) + j2 * ar[2],
        )
        check_torque(t, tau)
        self.tau, self.e_R, self.e_Omega = tau, e_r, e_w
        self.e_theta = euler_error(theta, ref)
        return tau

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """The law's own outputs: e_R and e_Omega."""
        return (*self.e_R, *self.e_Omega)

    def catch_up(self, extra: Sequence[float]) -> None:
        """Nothing waits (the law has no state)."""

    def get_state(self) -> dict:
        """The outputs of the last step (the law keeps no other state)."""
        return {"tau": list(self.tau), "e_theta": list(self.e_theta), "e_R": list(self.e_R), "e_Omega": list(self.e_Omega)}

    def set_state(self, state: dict) -> None:
        """Restore get_state()'s data."""
        self.tau, self.e_theta = vec3(state["tau"]), vec3(state["e_theta"])
        self.e_R, self.e_Omega = vec3(state["e_R"]), vec3(state["e_Omega"])


# Lee et al.'s law: no estimator; its own outputs are the errors on SO(3).
GEOMETRIC = ControlLaw(
    "geometric tracking on SO(3)",
    GeometricController,
    (GeometricGains, NominalInertia),
    outputs=(
        *(out(f"e_R_{a}", "1", f"attitude error e_R = 1/2 vee(R_d^T R - R^T R_d) about body {a}") for a in "xyz"),
        *(out(f"e_Omega_{a}", "rad/s", f"rate error e_Omega = Omega - R^T R_d Omega_d about body {a}") for a in "xyz"),
    ),
)
