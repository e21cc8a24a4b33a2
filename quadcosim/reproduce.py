"""The paper's study (Tables 2-3, Figs. 3-15) as one job: runs every study scenario in parallel, then
writes tables.json, the figures and the report (report.md, report.html) into one folder.

    DIR/runs/<scenario>/   timeseries.csv, metrics.json and the per-run figures (quadcosim.runner.run)
    DIR/figures/*.png      the study's figures (paper Figs. 3-15 and torques)
    DIR/tables.json        every number of the report, with the paper's printed values beside ours
    DIR/report.md, DIR/report.html   the report (the HTML has the figures inline)

Each scenario runs in its own worker process (a fresh interpreter per run, as `quadcosim run` would).
Besides the co-simulations, two small in-process checks back the report's explanation of the
one-step-delay results: the exact discrete-time linearisation of the USDE rate loop and a theta_min
scan of the nonlinear closed loop; and the per-step compute cost of every controller is measured.
"""

from __future__ import annotations

import math
import os
import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from .cosim import scenario as S
from .fmus.catalog import ROOT
from .cosim.metrics import AXES, VEC, WINDOWS

# The paper's printed values (Tables 2 and 3, DESIGN section 5); printed as "RMSE (rad)" but they are
# eq. (41)'s sigma_e and look like degrees.
PAPER_TABLE: dict[str, dict[str, float]] = {
    "suggested (adaptive + USDE)": {"roll": 1.1784, "pitch": 1.2365, "yaw": 0.0188},
    "adaptive control [35]": {"roll": 1.2838, "pitch": 1.3069, "yaw": 0.2401},
    "USDE-based control [18]": {"roll": 1.2362, "pitch": 1.2866, "yaw": 0.0906},
    "ESO-based control [36]": {"roll": 1.0877, "pitch": 1.6745, "yaw": 0.0276},
    "RBFNN-based control [37]": {"roll": 1.1871, "pitch": 1.1888, "yaw": 0.0530},
}


@dataclass(frozen=True)
class StudyRun:
    scenario: str  # file stem under the scenario folder
    group: str  # comparison | gamma | literal | jacobi | theta_min | diagnostic
    label: str  # short name in tables and figures
    expect: str  # "complete", "stop" or "either": what the lead's runs showed; a surprise is reported


STUDY: tuple[StudyRun, ...] = (
    StudyRun("paper", "comparison", "adaptive + USDE (the paper's method)", "complete"),
    StudyRun("paper_adaptive", "comparison", "adaptive only [35]", "complete"),
    StudyRun("paper_usde", "comparison", "USDE only [18]", "complete"),
    StudyRun("paper_eso", "comparison", "ESO [36]", "complete"),
    StudyRun("paper_rbfnn", "comparison", "RBFNN [37]", "complete"),
    StudyRun("paper_gamma5", "gamma", "Gamma = 5", "complete"),
    StudyRun("paper_gamma15", "gamma", "Gamma = 15", "complete"),
    StudyRun("paper_literal_gamma5", "literal", "paper-literal, Gamma = 5", "either"),
    StudyRun("paper_literal_gamma15", "literal", "paper-literal, Gamma = 15", "either"),
    StudyRun("paper_literal", "literal", "paper-literal, Gamma = 25", "stop"),
    StudyRun("jacobi_adaptive_usde", "jacobi", "adaptive + USDE, Jacobi", "complete"),
    StudyRun("jacobi_adaptive", "jacobi", "adaptive only, Jacobi", "complete"),
    StudyRun("jacobi_usde", "jacobi", "USDE only, Jacobi", "complete"),
    StudyRun("jacobi_eso", "jacobi", "ESO, Jacobi", "complete"),
    StudyRun("jacobi_rbfnn", "jacobi", "RBFNN, Jacobi", "complete"),
    StudyRun("paper_theta_exact", "diagnostic", "adaptive + USDE, theta_hat fixed at the truth of 0-40 s", "complete"),
    StudyRun("theta_min_m05", "theta_min", "theta_min = -0.5, Gauss-Seidel", "complete"),
    StudyRun("jacobi_theta_min_m05", "theta_min", "theta_min = -0.5, Jacobi", "stop"),
)
# The Gamma study of Fig. 11 (defaults otherwise); Gamma = 25 is the paper scenario itself.
GAMMA_RUNS = ("paper_gamma5", "paper_gamma15", "paper")
LITERAL_RUNS = ("paper_literal_gamma5", "paper_literal_gamma15", "paper_literal")

# theta_min values of the in-process delay scan, per master ordering (delay in steps).
SCAN = {1: (-0.5, -0.4, -0.3, -0.2, 0.0), 0: (-0.5, -0.6, -0.7, -0.8)}
SCAN_HORIZON = 5.0  # s: the initial transient, where theta_hat sits at theta_min
TRACE_POINTS = 4000  # min/max envelope blocks per figure trace
HEAD = 2.0  # s of full-resolution traces kept for the transient figures


def scenario_dir_default() -> Path:
    local = Path.cwd() / "scenarios"
    return local if (local / "paper.toml").is_file() else ROOT / "scenarios"


# -- worker side -------------------------------------------------------------------------------------------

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


def _g2(roll: np.ndarray, pitch: np.ndarray, theta: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """R(Theta) diag(theta) tau, row by row."""
    sph, cph, tth, sec = np.sin(roll), np.cos(roll), np.tan(pitch), 1.0 / np.cos(pitch)
    d = theta * tau
    return np.stack([d[:, 0] + sph * tth * d[:, 1] + cph * tth * d[:, 2],
                     cph * d[:, 1] - sph * d[:, 2],
                     sph * sec * d[:, 1] + cph * sec * d[:, 2]], axis=1)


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
    from .cosim.metrics import lumped_truth
    from .cosim.runner import signal_map

    sm = signal_map(sc, columns)
    names = [c.name for c in columns]
    model = sc.controller.model
    col = {n: i for i, n in enumerate(names)}
    t = time_
    angle, ref, tau = data[:, sm.angle], data[:, sm.ref], data[:, sm.tau]
    sig: dict[str, np.ndarray] = {"angle": angle, "ref": ref, "e": angle - ref, "tau": tau}
    if sm.theta_true:
        sig["theta_true"] = data[:, sm.theta_true]
    if sm.theta_hat:
        sig["theta_hat"] = data[:, sm.theta_hat]
    if sm.g1_hat:
        sig["G1_hat"] = data[:, sm.g1_hat]
    truth = lumped_truth(data, sm, model)
    if truth is not None:
        sig["G1_truth"] = truth
    events: dict[str, Any] = {}
    if len(t) == 0:
        return events, {"t": [], "head_t": []}
    uses_theta = model in ("AdaptiveUSDEController", "AdaptiveController")
    if uses_theta and "theta_hat" in sig:
        th = sig["theta_hat"]
        lo = np.array([params.get(f"theta_min_{a}", 0.0) for a in VEC])
        events["theta_hat_min"] = {a: float(th[:, i].min()) for i, a in enumerate(VEC)}
        events["theta_hat_at_min"] = {a: _first_time(t, th[:, i] <= lo[i] + 1e-12) for i, a in enumerate(VEC)}
        events["theta_hat_below_minus1"] = {a: _first_time(t, th[:, i] <= -1.0) for i, a in enumerate(VEC)}
    events["tau_peak"] = {a: float(np.abs(tau[:, i]).max()) for i, a in enumerate(VEC)}
    events["tau_above_100"] = _first_time(t, np.abs(tau).max(axis=1) > 100.0)
    masks = _window_masks(t, sc.stop)
    if model == "AdaptiveUSDEController" and "G1_truth" in sig and "theta_hat" in sig:
        # What the USDE actually tracks: G1 + G2 - G2_hat = G1 + R diag(theta - theta_hat) tau.
        target = sig["G1_truth"] + _g2(angle[:, 0], angle[:, 1], sig["theta_true"] - sig["theta_hat"], tau)
        sig["G1_target"] = target
        chk = {}
        for w, m in masks.items():
            if m.any():
                chk[w] = {"vs_G1": {a: float(np.sqrt(np.mean((sig["G1_hat"][m, i] - sig["G1_truth"][m, i]) ** 2)))
                                    for i, a in enumerate(VEC)},
                          "vs_G1_plus_G2_mismatch": {a: float(np.sqrt(np.mean((sig["G1_hat"][m, i] - target[m, i]) ** 2)))
                                                     for i, a in enumerate(VEC)}}
        events["G1_hat_rmse"] = chk
    if model == "RBFNNController":
        # zeta of eq. (45) at each step, from the measured x2 and the previous torque (as the network sees it).
        b = params.get("b_rbf", 70.0)
        centres_equal = all(params.get(f"c_tau_{j}", 0.0) == params.get("c_tau_1", 0.0) and
                            params.get(f"c_x2_{j}", 0.0) == params.get("c_x2_1", 0.0) for j in range(1, 10))
        x2 = _x2(data, col, sc.role("plant").name, angle)
        tau_prev = np.vstack([np.zeros((1, 3)), tau[:-1]])
        c_tau, c_x2 = params.get("c_tau_1", 0.0), params.get("c_x2_1", 0.0)
        zeta = np.exp(-((tau_prev - c_tau) ** 2 + (x2 - c_x2) ** 2) / (2.0 * b * b))
        events["rbf"] = {"centres_all_equal": centres_equal, "b_rbf": b,
                         "zeta_min": {w: float(zeta[m].min()) for w, m in masks.items() if m.any()},
                         "zeta_max": {w: float(zeta[m].max()) for w, m in masks.items() if m.any()}}
    keys = list(sig)
    stacked = np.hstack([sig[k] for k in keys])
    tt, yy = envelope(t, stacked)
    head = t < HEAD
    traces: dict[str, Any] = {"t": tt, "head_t": t[head].copy()}
    for j, k in enumerate(keys):
        traces[k] = yy[:, 3 * j:3 * j + 3]
        traces["head_" + k] = sig[k][head].copy()
    return events, traces


def _x2(data: np.ndarray, col: dict[str, int], plant: str, angle: np.ndarray) -> np.ndarray:
    """x2 = R(Theta) Omega from the plant's attitude and body-rate columns."""
    om = data[:, [col[f"{plant}.{w}"] for w in ("p", "q", "r")]]
    roll, pitch = angle[:, 0], angle[:, 1]
    sph, cph, tth, sec = np.sin(roll), np.cos(roll), np.tan(pitch), 1.0 / np.cos(pitch)
    return np.stack([om[:, 0] + sph * tth * om[:, 1] + cph * tth * om[:, 2],
                     cph * om[:, 1] - sph * om[:, 2],
                     sph * sec * om[:, 1] + cph * sec * om[:, 2]], axis=1)


def effective_parameters(sc: S.Scenario) -> dict[str, float]:
    """Every controller parameter of the scenario: the FMU's defaults with the scenario's values applied."""
    from fmu_src.control.controllers import CONTROLLERS

    ctrl = sc.controller
    out = {p.name: p.default for p in CONTROLLERS[ctrl.model].parameters()}
    out.update(ctrl.parameters)
    return out


def run_one(path: str, fmu_dir: str | None, out_dir: str) -> dict:
    """Worker: run one scenario into out_dir with quadcosim.runner.run; return its metrics, log and traces."""
    from .cosim.runner import run

    t0 = time.perf_counter()
    name = Path(path).stem
    try:
        sc = S.load(path, Path(fmu_dir) if fmu_dir else None)
        name = sc.name
        out = Path(out_dir)
        for stale in out.glob("*.png"):  # figures of an earlier run of this scenario would mislead
            stale.unlink()
        summary = run(sc, out, plots=True, progress=False)
        res = summary.result
        params = effective_parameters(sc)
        events, traces = ({}, {"t": [], "head_t": []})
        if res.time is not None and res.rows > 0:
            events, traces = analyse(sc, res.time[:res.rows], res.data[:res.rows], res.columns, params)
        err = res.error
        return {"name": name, "metrics": summary.metrics, "log": list(res.log), "params": params,
                "stop_time": (None if err is None else getattr(err, "time", None)),
                "failed_instance": (None if err is None else getattr(err, "instance", None)),
                "events": events, "traces": traces, "wall": time.perf_counter() - t0}
    except S.ScenarioError:
        raise
    except Exception as exc:  # a crash (not a simulation stop): reported, the study goes on
        return {"name": name, "crash": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(),
                "wall": time.perf_counter() - t0}


# -- the delay explanation: linear analysis and nonlinear scan -------------------------------------------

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
    from fmu_src.control.controllers import CONTROLLERS
    from plant_models.quadrotor import PlantParams, QuadrotorCore

    values = {}
    for a in VEC:
        values.update({f"theta_hat0_{a}": theta_hat, f"theta_min_{a}": theta_hat, f"theta_max_{a}": theta_hat + 1e-9})
    kind = CONTROLLERS["AdaptiveUSDEController"]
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
    return {"rho": rho, "crossover_rad_s": wc, "lag_phase_deg": lag, "delay_phase_deg": math.degrees(h * wc),
            "hold_phase_deg": math.degrees(0.5 * h * wc),
            "margin_without_delay_deg": 180.0 - lag - math.degrees(0.5 * h * wc),
            "margin_with_delay_deg": 180.0 - lag - math.degrees(1.5 * h * wc)}


def simulate_in_process(theta_min: float, delay: int, horizon: float = SCAN_HORIZON, h: float = 1e-3) -> dict:
    """The adaptive-USDE closed loop on the paper scenario with the in-process cores (plant RK4, the
    controller core): `delay` steps of loop delay, theta_min on every axis. Diverged = the plant or the
    controller stopped (as the FMUs would), or |tau| > 1e6 N.m."""
    from fmu_src.control.controllers import CONTROLLERS
    from fmu_src.control.estimator import ControllerError
    from plant_models.quadrotor import PlantError, PlantParams, QuadrotorCore
    from plant_models.reference import ReferenceParams, evaluate

    ctrl = CONTROLLERS["AdaptiveUSDEController"].build({f"theta_min_{a}": theta_min for a in VEC})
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
    return {"theta_min": theta_min, "delay_steps": delay, "horizon_s": horizon, "outcome": outcome,
            "time_s": when, "reason": why, "theta_hat_reached_min_at_s": reached}


def delay_check() -> dict:
    """Worker: the linearisation and the nonlinear theta_min scan behind the one-step-delay finding."""
    from fmu_src.control.controllers import CONTROLLERS
    from plant_models.quadrotor import PlantParams

    t0 = time.perf_counter()
    defaults = {p.name: p.default for p in CONTROLLERS["AdaptiveUSDEController"].parameters()}
    k = defaults["k"]
    pp = PlantParams()
    b_true = {"x": 1.0 / pp.J_x0, "y": 1.0 / pp.J_y0, "z": 1.0 / pp.J_z0}  # 1 + theta before the switch
    crit = {name: critical_theta_hat(d) for name, d in (("gauss-seidel", 0), ("jacobi", 1))}
    ratios = {"USDE only (theta_hat = 0)": b_true["x"], "theta_min = 0 (default)": b_true["x"],
              "theta_min = -0.5": b_true["x"] / 0.5}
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


# -- compute cost of each controller ----------------------------------------------------------------------

def controller_costs() -> dict:
    """Per-step costs of the five controllers, measured in process by quadcosim.costs."""
    try:
        from . import costs as _costs  # imported lazily: the study runs without it

        full, own = _costs.estimator_costs(), _costs.estimator_only_costs()
    except (ImportError, AttributeError) as exc:
        return {"source": f"not measured: quadcosim.costs unavailable ({exc})", "controllers": {}}
    return {"source": "quadcosim.costs: estimator_costs() and estimator_only_costs(), median of interleaved rounds "
                      "on a recorded closed-loop input trajectory, in process",
            "controllers": {m: {"step_us": float(full[m]), "estimator_us": float(own[m])} for m in full if m in own}}


# -- the study ------------------------------------------------------------------------------------------

@dataclass
class StudyResult:
    tables: dict
    traces: dict[str, dict]
    out: Path
    crashed: list[str]
    wall: float


def _progress(total: int, enabled: bool) -> tuple[Callable[[str], None], Callable[[], None]]:
    if enabled:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="run", desc="reproduce", leave=False)

        def note(msg: str) -> None:
            bar.update(1)
            bar.write(msg, file=sys.stderr)

        return note, bar.close
    done = [0]

    def note(msg: str) -> None:
        done[0] += 1
        print(f"[{done[0]}/{total}] {msg}", file=sys.stderr, flush=True)

    return note, lambda: None


def run_study(out: Path, jobs: int | None = None, fmu_dir: Path | None = None, scenario_dir: Path | None = None,
              sweeps: list[Path] | None = None, progress: bool | None = None, study: tuple[StudyRun, ...] = STUDY) -> StudyResult:
    """Run every study scenario (in parallel), the in-process checks and the cost measurement; write
    tables.json, the figures and the report into `out`."""
    from . import report

    t_start = time.perf_counter()
    scenario_dir = scenario_dir or scenario_dir_default()
    paths = {}
    for entry in study:  # validate everything before any run starts: a bad file costs nothing
        p = scenario_dir / f"{entry.scenario}.toml"
        sc = S.load(p, fmu_dir)
        paths[entry.scenario] = (p, sc)
    if not jobs:
        jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if progress is None:
        progress = sys.stderr.isatty()
    note, close = _progress(len(study) + 1, progress)
    results: dict[str, dict] = {}
    check: dict = {}
    # Long runs first; the short ones (expected to stop early) and the in-process check fill in.
    order = sorted(study, key=lambda e: e.expect != "complete")
    ctx = get_context("spawn")
    try:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, max_tasks_per_child=1) as pool:
            futures: dict[Future, str] = {}
            for e in order:
                p, sc = paths[e.scenario]
                futures[pool.submit(run_one, str(p), str(fmu_dir) if fmu_dir else None, str(out / "runs" / sc.name))] = e.scenario
            futures[pool.submit(delay_check)] = ""
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    key = futures[f]
                    res = f.result()
                    if key == "":
                        check = res
                        note(f"delay check (linear analysis + theta_min scan): {res['wall']:.1f} s")
                        continue
                    results[key] = res
                    if "crash" in res:
                        note(f"{key}: CRASHED: {res['crash']}")
                    else:
                        m = res["metrics"]
                        state = "completed" if m["completed"] else f"stopped at t = {res['stop_time']:.4g} s"
                        note(f"{key}: {state} ({m['rows']} steps, {res['wall']:.1f} s)")
    finally:
        close()
    costs = controller_costs()
    tables = build_tables(study, paths, results, check, costs, report.find_sweeps(sweeps), time.perf_counter() - t_start)
    traces = {k: v.get("traces", {}) for k, v in results.items()}
    report.write(out, tables, traces)
    tables["wall_time_s"] = time.perf_counter() - t_start
    from .cosim.results import atomic_write_json

    atomic_write_json(out / "tables.json", tables)
    crashed = [k for k, v in results.items() if "crash" in v]
    return StudyResult(tables, traces, out, crashed, time.perf_counter() - t_start)


def _fmu_errors(log: list[str]) -> list[str]:
    return [line for line in log if line.startswith(("[Error]", "[Fatal]"))]


def build_tables(study: tuple[StudyRun, ...], paths: dict, results: dict[str, dict], check: dict, costs: dict,
                 sweeps: list[dict], wall: float) -> dict:
    """Everything the report says, as numbers (tables.json)."""
    runs: dict[str, dict] = {}
    for e in study:
        _, sc = paths[e.scenario]
        r = results.get(e.scenario, {"crash": "no result"})
        base = {"scenario": e.scenario, "group": e.group, "label": e.label, "expect": e.expect,
                "controller": sc.controller.model, "algorithm": sc.algorithm, "file": f"scenarios/{e.scenario}.toml",
                "overrides": dict(sc.controller.parameters), "paper_table": sc.paper_table}
        if "crash" in r:
            runs[e.scenario] = {**base, "crash": r["crash"], "completed": False}
            continue
        m = r["metrics"]
        runs[e.scenario] = {
            **base, "completed": bool(m["completed"]), "rows": m["rows"], "error": m["error"],
            "stop_time_s": r["stop_time"], "failed_instance": r["failed_instance"], "fmu_log_errors": _fmu_errors(r["log"]),
            "wall_time_s": m["wall_time_s"], "parameters": r["params"],
            "tracking": m.get("tracking", {}), "effort": m.get("effort", {}), "estimation": m.get("estimation", {}),
            "samples": m.get("samples", {}), "events": r["events"],
            "surprise": (e.expect == "complete" and not m["completed"]) or (e.expect == "stop" and m["completed"]),
        }
    comparison = []
    for e in study:
        if e.group != "comparison":
            continue
        run = runs[e.scenario]
        row = {"scenario": e.scenario, "label": e.label, "paper_table": run["paper_table"],
               "paper": PAPER_TABLE.get(run["paper_table"])}
        tr = run.get("tracking", {}).get("all")
        if tr and run.get("completed"):
            row["sigma_e_deg"] = {a: tr[a]["sigma_e_deg"] for a in AXES}
            row["sigma_e_rad"] = {a: tr[a]["sigma_e_rad"] for a in AXES}
        comparison.append(row)
    return {
        "generated_by": "quadcosim reproduce",
        "windows": {k: list(v) for k, v in WINDOWS.items()},
        "paper_table": {"unit_as_printed": "rad (the values look like degrees)", "rows": PAPER_TABLE},
        "study": [{"scenario": e.scenario, "group": e.group, "label": e.label, "expect": e.expect} for e in study],
        "gamma_runs": list(GAMMA_RUNS), "literal_runs": list(LITERAL_RUNS),
        "runs": runs,
        "comparison": comparison,
        "delay_check": {k: v for k, v in check.items() if k != "wall"},
        "costs": costs,
        "sweeps": sweeps,
        "wall_time_s": wall,
    }
