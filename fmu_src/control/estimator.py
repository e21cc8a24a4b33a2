"""The estimator contract: what an estimator provides to a control law that takes one (backstepping).

A controller is a control law plus zero or one estimator (fmu_src/control/laws.py). An estimator estimates the
inverse-inertia parameters theta = 1/J - 1 (dimensionless), a lumped term (G1, or Dw = G1 + G2, in rad/s2), or both;
its registry entry says which (`ControllerKind.estimates`). `Estimator` below is the contract, one method at a time;
tests/test_contract.py checks every registered estimator against it, each rule named in its failure message.
"""

from __future__ import annotations

import math
from typing import Protocol

from .linalg3 import Mat3, Vec3

ZERO3: Vec3 = (0.0, 0.0, 0.0)


class ControllerError(ArithmeticError):
    """The control law cannot produce a finite torque (its text starts with "t = ... s: ")."""


class Estimator(Protocol):
    """The estimator of a controller. Vectors are tuples of three floats (body axes, or Euler-angle axes for x2 and
    the lumped term). Within a step t_k -> t_k + h the law calls `lumped(x2_k)` and reads `theta_hat`, computes
    tau_k, then calls `advance` with the values of t_k (with tau_source = 1: at the start of the next step, with the
    torque applied over this one): nothing the estimator returns at t_k depends on a value after t_k.

    `uses_theta`: whether theta_hat is an estimate the law must use (it then solves (I + R diag(theta_hat)) tau = v -
    lumped exactly); `theta_hat`: the estimate of theta at t_k, (0, 0, 0) when `uses_theta` is False.
    """

    uses_theta: bool
    theta_hat: Vec3

    def lumped(self, x2: Vec3) -> Vec3:
        """The lumped estimate the law subtracts at t_k, in rad/s2, from the estimator's state at t_k and x2_k = R(Theta_k)
        Omega_k (rad/s) only (an estimator may start its state from the first x2 it sees). An estimator without a lumped
        term (the adaptive law alone) returns (0, 0, 0), always; the controller's G1_hat_* outputs are this value."""
        ...

    def advance(self, h: float, r: Mat3, x2: Vec3, tau: Vec3, e_omega: Vec3) -> None:
        """Move the state from t_k to t_k + h (s) with the values at t_k: R(Theta_k) (3x3, eq. (2)), x2_k (rad/s), the torque
        it is fed (N.m: tau_k commanded, or the torque applied over the step) and e_Omega_k (rad/s, eq. (25))."""
        ...

    def retune(self, *groups: object) -> None:
        """Take new values of its parameter groups (the registry entry's `groups`, in that order) from the next call on;
        they are validated by the caller first, and the state is kept."""
        ...

    def get_state(self) -> dict:
        """The complete internal state as plain JSON-able data (what an FMU state saves)."""
        ...

    def set_state(self, state: dict) -> None:
        """Continue exactly as the estimator that gave `state` (get_state) would: the same bits from the next call on."""
        ...


def check_positive(name: str, value: float, unit: str) -> None:
    """Raise ValueError naming `name`, its value and unit unless it is finite and > 0."""
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} = {value!r} {unit}: must be finite and > 0")


def check_nonnegative(name: str, value: float, unit: str) -> None:
    """Raise ValueError naming `name`, its value and unit unless it is finite and >= 0."""
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name} = {value!r} {unit}: must be finite and >= 0")


def check_torque(t: float, tau: Vec3) -> None:
    """Raise ControllerError naming the time when a law's torque is not finite (a law without an estimator)."""
    if not (math.isfinite(tau[0]) and math.isfinite(tau[1]) and math.isfinite(tau[2])):
        raise ControllerError(f"t = {t:.6g} s: torque became non-finite: {tau}")
