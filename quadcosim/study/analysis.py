"""Analyses behind the study report: the events and checks of one run's record with its figure traces, and the
in-process delay check (the exact linearisation of the closed loop and a nonlinear theta_min scan) that backs
the one-step-delay finding.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from fmu_src.control.controllers import CONTROLLERS, G1, PAPER_METHOD
from fmu_src.control.rbfnn import RBFParams

from ..cosim import scenario as S
from ..cosim.frames import rate_matrix_apply
from ..cosim.metrics import VEC, WINDOWS, lumped_truth
from ..cosim.runner import signal_map

# theta_min values of the in-process delay scan, per master ordering (delay in steps).
SCAN = {1: (-0.5, -0.4, -0.3, -0.2, 0.0), 0: (-0.5, -0.6, -0.7, -0.8)}
SCAN_HORIZON = 5.0  # s: the initial transient, where theta_hat sits at theta_min
TRACE_POINTS = 4000  # min/max envelope blocks per figure trace
HEAD = 2.0  # s of full-resolution traces kept for the transient figures


# -- one run's record --------------------------------------------------------------------------------------


def envelope(t: np.ndarray, y: np.ndarray, blocks: int = TRACE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Min/max envelope of y (rows x columns) over `blocks` time blocks, interleaved: no chattering is
    aliased away when a long record is drawn with a few thousand points."""
    n = len(t)
    m = max(1, math.ceil(n / blocks))
    if m == 1:
        return t.copy(), y.copy()
    nb = math.ceil(n / m)
    pad = nb * m - n
    yp = np.concatenate([y, np.repeat(y[-1:], pad, axis=0)]) if pad else y
    yb = yp.reshape(nb, m, -1)
    tb = t[::m][:nb]
    tm = np.minimum(tb + (m // 2) * (t[1] - t[0]), t[-1])
    tt = np.empty(2 * nb)
    tt[0::2], tt[1::2] = tb, tm
    yy = np.empty((2 * nb, y.shape[1]))
    yy[0::2], yy[1::2] = yb.min(axis=1), yb.max(axis=1)
    return tt, yy


def _first_time(t: np.ndarray, mask: np.ndarray) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def _window_masks(t: np.ndarray, stop: float) -> dict[str, np.ndarray]:
    out = {}
    for name, (a, b) in WINDOWS.items():
        b = stop if name == "all" else b
        out[name] = (t >= a) & ((t <= b) if b >= stop else (t < b))
    return out


def analyse(sc: S.Scenario, time_: np.ndarray, data: np.ndarray, columns: list, params: dict[str, float]) -> tuple[dict, dict]:
    """Events and checks of one run (full resolution) and its figure traces (envelopes + the first HEAD s)."""
    sm = signal_map(sc, columns)
    kind = CONTROLLERS[sc.controller.model]
    t = time_
    angle, ref, tau = data[:, sm.angle], data[:, sm.ref], data[:, sm.tau]
    sig: dict[str, np.ndarray] = {"angle": angle, "ref": ref, "e": angle - ref, "tau": tau}
    if sm.theta_true:
        sig["theta_true"] = data[:, sm.theta_true]
    if sm.theta_hat:
        sig["theta_hat"] = data[:, sm.theta_hat]
    if sm.g1_hat:
        sig["G1_hat"] = data[:, sm.g1_hat]
    truth = lumped_truth(data, sm, kind.model_name)
    if truth is not None:
        sig["G1_truth"] = truth
    events: dict[str, Any] = {}
    if len(t) == 0:
        return events, {"t": [], "head_t": []}
    if kind.estimates_theta and "theta_hat" in sig:
        events.update(_theta_events(t, sig["theta_hat"], params))
    events["tau_peak"] = {a: float(np.abs(tau[:, i]).max()) for i, a in enumerate(VEC)}
    events["tau_above_100"] = _first_time(t, np.abs(tau).max(axis=1) > 100.0)
    masks = _window_masks(t, sc.stop)
    if kind.estimates_theta and kind.lumped_truth == G1 and "G1_truth" in sig and "theta_hat" in sig:
        events["G1_hat_rmse"] = _g1_target_check(sig, masks)
    if RBFParams in kind.groups:
        col = {c.name: i for i, c in enumerate(columns)}
        events["rbf"] = _rbf_events(data, col, sc.role("plant").name, angle, tau, params, masks)
    return events, _traces(t, sig)


def _theta_events(t: np.ndarray, th: np.ndarray, params: dict[str, float]) -> dict[str, Any]:
    """Lowest theta_hat, when it first reached theta_min and when it first reached -1, per axis."""
    lo = np.array([params.get(f"theta_min_{a}", 0.0) for a in VEC])
    return {
        "theta_hat_min": {a: float(th[:, i].min()) for i, a in enumerate(VEC)},
        "theta_hat_at_min": {a: _first_time(t, th[:, i] <= lo[i] + 1e-12) for i, a in enumerate(VEC)},
        "theta_hat_below_minus1": {a: _first_time(t, th[:, i] <= -1.0) for i, a in enumerate(VEC)},
    }


def _g1_target_check(sig: dict[str, np.ndarray], masks: dict[str, np.ndarray]) -> dict:
    """RMSE of G1_hat against G1 and against what the USDE actually tracks with theta_hat wrong:
    G1 + G2 - G2_hat = G1 + R diag(theta - theta_hat) tau (stored as the trace G1_target)."""
    angle = sig["angle"]
    target = sig["G1_truth"] + rate_matrix_apply(angle[:, 0], angle[:, 1], (sig["theta_true"] - sig["theta_hat"]) * sig["tau"])
    sig["G1_target"] = target
    chk = {}
    for w, m in masks.items():
        if m.any():
            chk[w] = {
                "vs_G1": {
                    a: float(np.sqrt(np.mean((sig["G1_hat"][m, i] - sig["G1_truth"][m, i]) ** 2))) for i, a in enumerate(VEC)
                },
                "vs_G1_plus_G2_mismatch": {
                    a: float(np.sqrt(np.mean((sig["G1_hat"][m, i] - target[m, i]) ** 2))) for i, a in enumerate(VEC)
                },
            }
    return chk


def _rbf_events(
    data: np.ndarray,
    col: dict[str, int],
    plant: str,
    angle: np.ndarray,
    tau: np.ndarray,
    params: dict[str, float],
    masks: dict[str, np.ndarray],
) -> dict[str, Any]:
    """zeta of eq. (45) at each step, from the measured x2 and the previous torque (as the network sees it)."""
    b = params.get("b_rbf", 70.0)
    centres_equal = all(
        params.get(f"c_tau_{j}", 0.0) == params.get("c_tau_1", 0.0) and params.get(f"c_x2_{j}", 0.0) == params.get("c_x2_1", 0.0)
        for j in range(1, 10)
    )
    omega = data[:, [col[f"{plant}.{w}"] for w in ("p", "q", "r")]]
    x2 = rate_matrix_apply(angle[:, 0], angle[:, 1], omega)  # x2 = R(Theta) Omega
    tau_prev = np.vstack([np.zeros((1, 3)), tau[:-1]])
    c_tau, c_x2 = params.get("c_tau_1", 0.0), params.get("c_x2_1", 0.0)
    zeta = np.exp(-((tau_prev - c_tau) ** 2 + (x2 - c_x2) ** 2) / (2.0 * b * b))
    return {
        "centres_all_equal": centres_equal,
        "b_rbf": b,
        "zeta_min": {w: float(zeta[m].min()) for w, m in masks.items() if m.any()},
        "zeta_max": {w: float(zeta[m].max()) for w, m in masks.items() if m.any()},
    }


def _traces(t: np.ndarray, sig: dict[str, np.ndarray]) -> dict[str, Any]:
    """Every signal as a min/max envelope over the run and at full resolution over the first HEAD s."""
    keys = list(sig)
    stacked = np.hstack([sig[k] for k in keys])
    tt, yy = envelope(t, stacked)
    head = t < HEAD
    traces: dict[str, Any] = {"t": tt, "head_t": t[head].copy()}
    for j, k in enumerate(keys):
        traces[k] = yy[:, 3 * j : 3 * j + 3]
        traces["head_" + k] = sig[k][head].copy()
    return traces


def effective_parameters(sc: S.Scenario) -> dict[str, float]:
    """Every controller parameter of the scenario: the FMU's defaults with the scenario's values applied."""
    ctrl = sc.controller
    out = {p.name: p.default for p in CONTROLLERS[ctrl.model].parameters()}
    out.update(ctrl.parameters)
    return out


# -- the delay explanation: linear analysis and nonlinear scan ----------------------------------------------


def _flatten(state: Any, out: list[float]) -> None:
    if isinstance(state, dict):
        for key in sorted(state):
            _flatten(state[key], out)
    elif isinstance(state, (list, tuple)):
        for v in state:
            _flatten(v, out)
    elif isinstance(state, (int, float)) and not isinstance(state, bool):
        out.append(float(state))


def _unflatten(template: Any, flat: list[float], pos: list[int]) -> Any:
    if isinstance(template, dict):
        return {key: _unflatten(template[key], flat, pos) for key in sorted(template)}
    if isinstance(template, (list, tuple)):
        return [_unflatten(v, flat, pos) for v in template]
    if isinstance(template, (int, float)) and not isinstance(template, bool):
        pos[0] += 1
        return flat[pos[0] - 1]
    return template


def loop_jacobian(theta_hat: float, delay: int, h: float = 1e-3, eps: float = 1e-6) -> np.ndarray:
    """Jacobian of one closed-loop step of the adaptive-USDE loop at rest (zero reference and
    disturbance, plant before the inertia switch), from the in-process cores themselves: the plant's RK4
    step and `BacksteppingController.step` with all its estimator filters. theta_hat is frozen at
    `theta_hat` on every axis (the projection is active there); `delay` steps (0 or 1) of loop delay.
    State: plant [Theta, Omega], the controller's complete internal state, the held torque."""
    from plant_models.quadrotor import PlantParams, QuadrotorCore

    values = {}
    for a in VEC:
        values.update({f"theta_hat0_{a}": theta_hat, f"theta_min_{a}": theta_hat, f"theta_max_{a}": theta_hat + 1e-9})
    kind = PAPER_METHOD
    plant_params = PlantParams(roll0=0.0, pitch0=0.0, yaw0=0.0, dist_amp=0.0)
    zero = (0.0, 0.0, 0.0)

    def fresh():
        ctrl = kind.build(values)
        plant = QuadrotorCore(plant_params)
        ctrl.step(0.0, h, zero, zero, zero, zero, zero)  # initialises the filters from the first sample
        return ctrl, plant

    ctrl0, _ = fresh()
    template = ctrl0.get_state()

    def step(s: np.ndarray) -> np.ndarray:
        ctrl, plant = fresh()
        plant.x = list(s[:6])
        ctrl.set_state(_unflatten(template, list(s[6:-3]), [0]))
        x = plant.x
        tau = ctrl.step(h, h, (x[0], x[1], x[2]), (x[3], x[4], x[5]), zero, zero, zero)
        plant.step(h, h, tuple(s[-3:]) if delay else tau)
        flat: list[float] = []
        _flatten(ctrl.get_state(), flat)
        return np.array(plant.x + flat + list(tau))

    base: list[float] = []
    _flatten(template, base)
    s0 = np.zeros(6 + len(base) + 3)
    s0[6:-3] = base
    n = len(s0)
    jac = np.empty((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = eps
        jac[:, j] = (step(s0 + d) - step(s0 - d)) / (2.0 * eps)
    return jac


def spectral_radius(theta_hat: float, delay: int) -> float:
    return float(max(abs(np.linalg.eigvals(loop_jacobian(theta_hat, delay)))))


def critical_theta_hat(delay: int, lo: float = -0.95, hi: float = 0.0, iters: int = 24) -> float | None:
    """The theta_hat (every axis, frozen) below which the linearised loop is unstable; None if stable on [lo, hi]."""
    if spectral_radius(lo, delay) < 1.0:
        return None
    if spectral_radius(hi, delay) >= 1.0:
        return hi
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if spectral_radius(mid, delay) >= 1.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def crossover_estimate(rho: float, k: float = 0.01, h: float = 1e-3) -> dict[str, float]:
    """Continuous-time estimate: loop gain (rho - 1)/(k s + 1); its crossover and the phase a delay of one
    step and the zero-order hold (h/2) cost there."""
    g = rho - 1.0
    wc = math.sqrt(max(g * g - 1.0, 0.0)) / k
    lag = math.degrees(math.atan(k * wc))
    return {
        "rho": rho,
        "crossover_rad_s": wc,
        "lag_phase_deg": lag,
        "delay_phase_deg": math.degrees(h * wc),
        "hold_phase_deg": math.degrees(0.5 * h * wc),
        "margin_without_delay_deg": 180.0 - lag - math.degrees(0.5 * h * wc),
        "margin_with_delay_deg": 180.0 - lag - math.degrees(1.5 * h * wc),
    }


def simulate_in_process(theta_min: float, delay: int, horizon: float = SCAN_HORIZON, h: float = 1e-3) -> dict:
    """The adaptive-USDE closed loop on the paper scenario with the in-process cores (plant RK4, the
    controller core): `delay` steps of loop delay, theta_min on every axis. Diverged = the plant or the
    controller stopped (as the FMUs would), or |tau| > 1e6 N.m."""
    from fmu_src.control.estimator import ControllerError
    from plant_models.quadrotor import PlantError, PlantParams, QuadrotorCore
    from plant_models.reference import ReferenceParams, evaluate

    ctrl = PAPER_METHOD.build({f"theta_min_{a}": theta_min for a in VEC})
    plant = QuadrotorCore(PlantParams())
    rp = ReferenceParams()
    held = (0.0, 0.0, 0.0)
    reached = None
    outcome, when, why = "stable", horizon, ""
    for k in range(round(horizon / h)):
        t = k * h
        x = plant.x
        r, dr, ddr = evaluate(rp, t)
        try:
            tau = ctrl.step(t, h, (x[0], x[1], x[2]), (x[3], x[4], x[5]), r, dr, ddr)
        except ControllerError as exc:
            outcome, when, why = "diverged", t, str(exc)
            break
        if reached is None and min(ctrl.theta_used[0], ctrl.theta_used[1]) <= theta_min + 1e-12:
            reached = t
        if max(abs(tau[0]), abs(tau[1]), abs(tau[2])) > 1e6:
            outcome, when, why = "diverged", t, "|tau| > 1e6 N.m"
            break
        try:
            plant.step(t, h, held if delay else tau)
        except PlantError as exc:
            outcome, when, why = "diverged", t + h, str(exc)
            break
        held = tau
    return {
        "theta_min": theta_min,
        "delay_steps": delay,
        "horizon_s": horizon,
        "outcome": outcome,
        "time_s": when,
        "reason": why,
        "theta_hat_reached_min_at_s": reached,
    }


def delay_check() -> dict:
    """Worker: the linearisation and the nonlinear theta_min scan behind the one-step-delay finding."""
    from plant_models.quadrotor import PlantParams

    t0 = time.perf_counter()
    defaults = {p.name: p.default for p in PAPER_METHOD.parameters()}
    k = defaults["k"]
    pp = PlantParams()
    b_true = {"x": 1.0 / pp.J_x0, "y": 1.0 / pp.J_y0, "z": 1.0 / pp.J_z0}  # 1 + theta before the switch
    crit = {name: critical_theta_hat(d) for name, d in (("gauss-seidel", 0), ("jacobi", 1))}
    ratios = {
        "USDE only (theta_hat = 0)": b_true["x"],
        "theta_min = 0 (default)": b_true["x"],
        "theta_min = -0.5": b_true["x"] / 0.5,
    }
    radius = {name: {str(th): spectral_radius(th, d) for th in (0.0, -0.5)} for name, d in (("gauss-seidel", 0), ("jacobi", 1))}
    linear = {
        "model": "Jacobian of one closed-loop step of the in-process cores (plant RK4, adaptive-USDE controller) at rest: "
        "zero reference and disturbance, J before the switch, theta_hat frozen on every axis, h = 1 ms",
        "b_true_before_switch": b_true,
        "critical_theta_hat": crit,
        "critical_ratio_roll_pitch": {name: (b_true["x"] / (1.0 + v) if v is not None else None) for name, v in crit.items()},
        "spectral_radius": radius,
        "ratios": ratios,
        "crossover_estimate": {name: crossover_estimate(rho, k) for name, rho in ratios.items()},
    }
    scan = [simulate_in_process(v, d) for d, values in SCAN.items() for v in values]
    return {"linear": linear, "scan": scan, "wall": time.perf_counter() - t0}
