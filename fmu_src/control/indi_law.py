"""Incremental nonlinear dynamic inversion (INDI) attitude controller (Smeur, Chu and de Croon, "Adaptive incremental
nonlinear dynamic inversion for attitude control of micro air vehicles", JGCD 39(3), 2016), as Paparazzi's
stabilization_indi_simple runs it, with the reference's feed-forward.

The angular acceleration is Omega' = J^-1 (tau + D - Omega x J Omega). INDI does not model D or the gyroscopic
term: it measures their sum in the current angular acceleration and changes only the torque, by the inverse of the
control effectiveness G = J_hat^-1 (J_hat the nominal inertia). With H the second-order Butterworth low-pass
(butterworth.py) on both the rate and the torque that acted (the same filter on both keeps them in step):

    Omega_f = H Omega,   alpha_f = (Omega_f,k - Omega_f,k-1) / h      (Paparazzi's finite_difference_from_filter)
    tau_f   = H tau_k-1                                               (the actuator feedback, filtered)
    e_q     = vec(q^-1 q_d), w >= 0                                   (Paparazzi's quat_inv_comp_norm_shortest)
    nu      = k_att e_q + k_rate (Omega_r - Omega) + alpha_r          (the angular acceleration wanted)
    tau_k   = tau_f + J_hat (nu - alpha_f)                            (the paper's u = u_f + G^-1 (nu - Omega'_f))

Omega_r = R^T R_d Omega_d and alpha_r = R^T R_d dOmega_d - Omega x Omega_r are the reference's body rate and its
derivative (attitude.py); Paparazzi's simple INDI regulates to a set-point (Omega_r = alpha_r = 0), its reference
model feeds these forward. tau_k-1 (tau_source): 0, the torque this controller commanded at the last step (the
actuator is ideal); 1, the inputs tau_applied_x/y/z, the torque the plant held over the last step (an actuator's,
or the rotor mixer's delivered torque on the realistic loop). Both filters start at rest at their first input.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .attitude import body_motion, dcm, euler_error, quat_conj, quat_from_euler, quat_mul, reference_in_body, relative
from .butterworth import LowPass3, coefficients, nyquist_error, vec3
from .estimator import ControllerError, check_nonnegative, check_positive, check_torque
from .laws import ControlLaw
from .linalg3 import Vec3
from .paramspec import par
from .varspec import inp, out

OWN, APPLIED = 0, 1


@dataclass(frozen=True)
class INDIGains:
    """The virtual control and the filter (Paparazzi's TU Delft Bebop INDI airframe, Smeur's vehicle)."""

    k_att: float = par(
        600.0, "1/s2", "gain on the quaternion error's vector part (Paparazzi REF_ERR 600); >= 0", 0.0, tunable=True
    )
    k_rate: float = par(28.0, "1/s", "rate gain (Paparazzi REF_RATE = 28); >= 0", 0.0, tunable=True)
    filt_cutoff: float = par(
        8.0, "Hz", "cutoff of the rate and torque filter (Paparazzi FILT_CUTOFF 8 Hz); > 0", 0.0, tunable=True
    )

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its range."""
        check_nonnegative("k_att", self.k_att, "1/s2")
        check_nonnegative("k_rate", self.k_rate, "1/s")
        check_positive("filt_cutoff", self.filt_cutoff, "Hz")


@dataclass(frozen=True)
class NominalInertia:
    """The inertia the law inverts or feeds forward: the vehicle as built (paper eq. (40) before the payload)."""

    J_hat_x: float = par(0.16, "kg.m2", "nominal roll inertia (the paper's J_x before t_switch); > 0", 0.0, tunable=True)
    J_hat_y: float = par(0.16, "kg.m2", "nominal pitch inertia (the paper's J_y before t_switch); > 0", 0.0, tunable=True)
    J_hat_z: float = par(0.32, "kg.m2", "nominal yaw inertia (the paper's J_z before t_switch); > 0", 0.0, tunable=True)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its range."""
        for name in ("J_hat_x", "J_hat_y", "J_hat_z"):
            check_positive(name, getattr(self, name), "kg.m2")


@dataclass(frozen=True)
class ActuatorFeedback:
    """Which torque the increment is added to (module docstring)."""

    tau_source: int = par(
        OWN,
        "1",
        "actuator feedback: 0 the torque commanded at the last step, 1 the torque the plant held over the last step "
        "(inputs tau_applied_x/y/z)",
        OWN,
        APPLIED,
        integer=True,
    )

    def validate(self) -> None:
        """Raise ValueError when tau_source is neither 0 nor 1."""
        if self.tau_source not in (OWN, APPLIED):
            raise ValueError(f"tau_source = {self.tau_source!r}: must be 0 (commanded torque) or 1 (applied torque)")


class INDIController:
    """INDI with the same filter on the rate and the actuator feedback (module docstring)."""

    estimator = None  # a law of its own: it estimates neither theta nor a lumped term
    theta_used: Vec3 = (0.0, 0.0, 0.0)
    lumped_hat: Vec3 = (0.0, 0.0, 0.0)

    def __init__(self, gains: INDIGains, inertia: NominalInertia, feed: ActuatorFeedback) -> None:
        self.retune(gains, inertia)
        feed.validate()
        self.applied = feed.tau_source == APPLIED
        self.rate_lpf = LowPass3()
        self.tau_lpf = LowPass3()
        self.tau: Vec3 = (0.0, 0.0, 0.0)
        self.e_theta: Vec3 = (0.0, 0.0, 0.0)
        self.alpha_f: Vec3 = (0.0, 0.0, 0.0)  # the filtered angular acceleration of the last step
        self.nu: Vec3 = (0.0, 0.0, 0.0)  # the angular acceleration wanted at the last step

    def retune(self, gains: INDIGains, inertia: NominalInertia) -> None:
        """New gains and inertia (validated); the filter's coefficients follow at the next step."""
        gains.validate()
        inertia.validate()
        self.gains, self.inertia = gains, inertia
        self._h = -1.0
        self._c = coefficients(0.0, 1.0)

    def _coefficients(self, t: float, h: float) -> None:
        if h != self._h:
            why = nyquist_error("filt_cutoff", self.gains.filt_cutoff, h)
            if why is not None:
                raise ControllerError(f"t = {t:.6g} s: {why}")
            self._h, self._c = h, coefficients(self.gains.filt_cutoff, h)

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
        """tau_k from the measurements at t_k and the torque of the last step (`extra`: tau_applied_x/y/z, read with
        tau_source = 1), then the filters advance (module docstring); on a ControllerError the core is as it was."""
        if self.applied and extra is None:
            raise ValueError("tau_source = 1: the step needs the applied torque of the last step")
        self._coefficients(t, h)
        y_prev = self.rate_lpf.y1 if self.rate_lpf.started else omega
        y = self.rate_lpf.output(self._c, omega)
        af = ((y[0] - y_prev[0]) / h, (y[1] - y_prev[1]) / h, (y[2] - y_prev[2]) / h)
        last = (float(extra[0]), float(extra[1]), float(extra[2])) if self.applied and extra is not None else self.tau
        tf = self.tau_lpf.output(self._c, last)
        q, qd = quat_from_euler(theta[0], theta[1], theta[2]), quat_from_euler(ref[0], ref[1], ref[2])
        e = quat_mul(quat_conj(q), qd)
        if e[0] < 0.0:
            e = (-e[0], -e[1], -e[2], -e[3])
        omega_d, domega_d = body_motion(ref, dref, ddref)
        wr, ar = reference_in_body(relative(dcm(q), dcm(qd)), omega, omega_d, domega_d)
        g, j = self.gains, self.inertia
        ka, kr = g.k_att, g.k_rate
        nu = tuple(ka * e[i + 1] + kr * (wr[i] - omega[i]) + ar[i] for i in range(3))
        jj = (j.J_hat_x, j.J_hat_y, j.J_hat_z)
        tau = tuple(tf[i] + jj[i] * (nu[i] - af[i]) for i in range(3))
        check_torque(t, tau)
        self.rate_lpf.push(omega, y)
        self.tau_lpf.push(last, tf)
        self.tau, self.nu, self.alpha_f = tau, nu, af
        self.e_theta = euler_error(theta, ref)
        return tau

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """The law's own outputs: the filtered angular acceleration and the angular acceleration wanted."""
        return (*self.alpha_f, *self.nu)

    def catch_up(self, extra: Sequence[float]) -> None:
        """Nothing waits: the torque of the last step is read at the step that needs it."""

    def get_state(self) -> dict:
        """The complete internal state as plain data."""
        return {
            "rate_lpf": self.rate_lpf.get_state(),
            "tau_lpf": self.tau_lpf.get_state(),
            "tau": list(self.tau),
            "e_theta": list(self.e_theta),
            "alpha_f": list(self.alpha_f),
            "nu": list(self.nu),
        }

    def set_state(self, state: dict) -> None:
        """Restore get_state()'s data (the filter's coefficients are recomputed at the next step)."""
        self.rate_lpf.set_state(state["rate_lpf"])
        self.tau_lpf.set_state(state["tau_lpf"])
        self.tau, self.e_theta = vec3(state["tau"]), vec3(state["e_theta"])
        self.alpha_f, self.nu = vec3(state["alpha_f"]), vec3(state["nu"])
        self._h = -1.0


# The law of INDI: no estimator; the actuator feedback (tau_source = 1) comes in as its own inputs.
INDI = ControlLaw(
    "incremental nonlinear dynamic inversion",
    INDIController,
    (INDIGains, NominalInertia),
    (ActuatorFeedback,),
    inputs=tuple(
        inp(
            f"tau_applied_{a}",
            "N.m",
            f"torque applied about body {a} over the last step (an actuator's, or the rotor mixer's delivered torque); "
            "read only when tau_source = 1",
            optional=True,
        )
        for a in "xyz"
    ),
    outputs=(
        *(out(f"alpha_f_{a}", "rad/s2", f"filtered angular acceleration about body {a}") for a in "xyz"),
        *(out(f"nu_{a}", "rad/s2", f"angular acceleration wanted about body {a} (the virtual control)") for a in "xyz"),
    ),
)
