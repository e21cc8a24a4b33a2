"""Compute cost of each controller, in process and without FMI: microseconds per control step.

The inputs are a realistic trajectory recorded once from an in-process closed loop of the paper
scenario (plant, reference and the paper's adaptive-USDE controller, Gauss-Seidel semantics). Every
controller is then replayed open loop on the same inputs, the controllers interleaved round by round,
and the median over the rounds is reported (the machine is shared: a median of interleaved rounds is
robust to another process taking the core for a while).

- `estimator_costs`: `BacksteppingController.step` as a whole (control law, algebraic loop, estimator).
- `estimator_only_costs`: the estimator's own two calls per step, `lumped(x2)` and
  `advance(h, R, x2, tau, e_Omega)`, on the arguments the control law gave it in the replay.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

from fmu_src.control.controllers import CONTROLLERS, PAPER_METHOD
from fmu_src.control.linalg3 import euler_rate_matrix, matvec
from plant_models.quadrotor import PlantParams, QuadrotorCore
from plant_models.reference import ReferenceParams, evaluate

H = 0.001  # communication step of the paper scenario, s
Inputs = tuple[Any, ...]  # (t, theta, omega, ref, dref, ddref)


def closed_loop_inputs(n_steps: int, controller: str = PAPER_METHOD.model_name) -> list[Inputs]:
    """The controller inputs at each step of an in-process closed loop of the paper scenario."""
    plant = QuadrotorCore(PlantParams())
    plant.reset(0.0)
    ctrl = CONTROLLERS[controller].build()
    rp = ReferenceParams()
    out: list[Inputs] = []
    for k in range(n_steps):
        t = k * H
        x = plant.x
        ref, dref, ddref = evaluate(rp, t)
        args = (t, (x[0], x[1], x[2]), (x[3], x[4], x[5]), ref, dref, ddref)
        out.append(args)
        tau = ctrl.step(t, H, *args[1:])
        plant.step(t, H, tau)
    return out


def _time_steps(model: str, inputs: list[Inputs]) -> float:
    ctrl = CONTROLLERS[model].build()
    step = ctrl.step
    h = H
    t0 = time.perf_counter()
    for t, theta, omega, ref, dref, ddref in inputs:
        step(t, h, theta, omega, ref, dref, ddref)
    return time.perf_counter() - t0


def _estimator_args(model: str, inputs: list[Inputs]) -> list[tuple]:
    """(x2, R, tau, e_Omega) that the control law passes to the estimator at each step of the replay."""
    ctrl = CONTROLLERS[model].build()
    kt = ctrl.gains.k_Theta
    out = []
    for t, theta, omega, ref, dref, ddref in inputs:
        r = euler_rate_matrix(theta[0], theta[1])
        x2 = matvec(r, omega)
        e_om = tuple(x2[i] + kt * (theta[i] - ref[i]) - dref[i] for i in range(3))
        tau = ctrl.step(t, H, theta, omega, ref, dref, ddref)
        out.append((x2, r, tau, e_om))
    return out


def _time_estimator(model: str, args: list[tuple]) -> float:
    est = CONTROLLERS[model].build().estimator
    lumped, advance = est.lumped, est.advance
    h = H
    t0 = time.perf_counter()
    for x2, r, tau, e_om in args:
        lumped(x2)
        advance(h, r, x2, tau, e_om)
    return time.perf_counter() - t0


def _median_us(timer, subjects: dict[str, Any], n_steps: int, rounds: int) -> dict[str, float]:
    times: dict[str, list[float]] = {m: [] for m in subjects}
    for _ in range(rounds):
        for model, data in subjects.items():
            times[model].append(timer(model, data))
    return {m: statistics.median(ts) / n_steps * 1e6 for m, ts in times.items()}


def estimator_costs(n_steps: int = 5000, rounds: int = 5) -> dict[str, float]:
    """Microseconds per `BacksteppingController.step` of every registered controller (median of rounds)."""
    inputs = closed_loop_inputs(n_steps)
    return _median_us(_time_steps, {m: inputs for m in CONTROLLERS}, n_steps, rounds)


def estimator_only_costs(n_steps: int = 5000, rounds: int = 5) -> dict[str, float]:
    """Microseconds per step spent in each controller's estimator alone (lumped + advance; median of rounds)."""
    inputs = closed_loop_inputs(n_steps)
    return _median_us(_time_estimator, {m: _estimator_args(m, inputs) for m in CONTROLLERS}, n_steps, rounds)


if __name__ == "__main__":  # pragma: no cover - quick look from the shell
    full, own = estimator_costs(), estimator_only_costs()
    for m in CONTROLLERS:
        print(f"{m:24s} step {full[m]:6.2f} us   estimator alone {own[m]:6.2f} us")
