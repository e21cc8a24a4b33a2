"""Metrics of a closed-loop run (docs/design.md section 5), per axis and per time window, computed chunk by chunk.

With e = Theta - Theta_d (plant attitude minus reference, both at t_k) and h the communication step:

    sigma_e = sqrt(mean((|e| - mean|e|)^2))     paper eq. (41): the standard deviation of |e|, not an RMSE
    RMSE    = sqrt(mean(e^2))
    IAE     = sum |e_k| h,   ITAE = sum t_k |e_k| h                     (left Riemann sums)
    effort  = sum ||tau_k||^2 h  (exact for the held torque),  peak = max |tau|,
    TV      = sum |tau_{k+1} - tau_k| over consecutive samples inside the window (chattering)
    dtau_rms = sqrt(mean((tau_{k+1} - tau_k)^2)) over the same increments: the torque chatter of
              docs/benchmark.md (an RMS, so that it does not grow with the window's length)
    band entry = the first sample time from which |e| stays below BAND_DEG (1 deg) to the window's end: the
              window's start when |e| never leaves the band, None when it is outside at the window's end
    estimation: RMSE of theta_hat - theta_true and of G1_hat - (its truth)

The truth of G1_hat is the controller's registry entry's (fmu_src/control/controllers.py, `lumped_truth`): G1_true
for the adaptive-USDE controller, Dw_true = G1_true + R diag(theta_true) tau (the lumped G1 + G2) for the lumped
comparators (USDE, ESO, RBFNN); adaptive-only estimates no G1. tau there is the torque the plant applies: the
actuator's tau_applied when the run has an actuator, else the controller's tau. The torque metrics (effort, peak,
TV) are the controller's commanded torque.
Samples t_k belong to the window [a, b); the last window also holds t = stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmu_src.control.controllers import CONTROLLERS, G1

from .frames import rate_matrix_apply

WINDOWS: dict[str, tuple[float, float]] = {
    "0-2": (0.0, 2.0),
    "2-40": (2.0, 40.0),
    "40-42": (40.0, 42.0),
    "42-80": (42.0, 80.0),
    "all": (0.0, 80.0),
}
AXES = ("roll", "pitch", "yaw")
BAND_DEG = 1.0  # the tracking band whose entry time the transient figures report (docs/benchmark.md)
VEC = ("x", "y", "z")


def windows_for(start: float, stop: float) -> dict[str, tuple[float, float]]:
    """The paper's windows clipped to the run; windows outside it are left out."""
    out = {}
    for name, (a, b) in WINDOWS.items():
        if name == "all":
            out[name] = (start, stop)
            continue
        a2, b2 = max(a, start), min(b, stop)
        if b2 > a2:
            out[name] = (a2, b2)
    return out


@dataclass
class SignalMap:
    """Column indices of the signals the metrics need."""

    angle: list[int]
    ref: list[int]
    tau: list[int]
    theta_hat: list[int] | None
    theta_true: list[int] | None
    g1_hat: list[int] | None
    g1_true: list[int] | None
    applied: list[int] | None = None  # the torque the plant applies, when an actuator is between (else `tau`)

    @classmethod
    def from_columns(
        cls, names: list[str], plant: str, reference: str, controller: str | None, actuator: str | None = None
    ) -> SignalMap:
        idx = {n: i for i, n in enumerate(names)}

        def cols(prefix: str, suffixes) -> list[int] | None:
            try:
                return [idx[f"{prefix}{s}"] for s in suffixes]
            except KeyError:
                return None

        angle = cols(f"{plant}.", AXES)
        ref = cols(f"{reference}.", [f"{a}_ref" for a in AXES])
        tau = cols(f"{controller}.tau_", VEC) if controller else cols(f"{plant}.tau_", VEC)
        if angle is None or ref is None or tau is None:
            raise KeyError("the record lacks plant attitude, reference or torque columns")
        return cls(
            angle,
            ref,
            tau,
            cols(f"{controller}.theta_hat_", VEC) if controller else None,
            cols(f"{plant}.theta_true_", VEC),
            cols(f"{controller}.G1_hat_", VEC) if controller else None,
            cols(f"{plant}.G1_true_", VEC),
            cols(f"{actuator}.tau_applied_", VEC) if actuator else None,
        )


def lumped_truth(data: np.ndarray, sm: SignalMap, controller_model: str) -> np.ndarray | None:
    """Truth for the controller's G1_hat columns, per its registry entry (see module docstring); None if it
    estimates no lumped term or is not a registered controller."""
    kind = CONTROLLERS.get(controller_model)
    truth = kind.lumped_truth if kind is not None else None
    if sm.g1_true is None or truth is None:
        return None
    g1 = data[:, sm.g1_true]
    if truth == G1 or sm.theta_true is None:
        return g1
    # Dw = G1 + G2 with G2 = R diag(theta_true) tau.
    tau = data[:, sm.applied if sm.applied is not None else sm.tau]
    g2 = rate_matrix_apply(data[:, sm.angle[0]], data[:, sm.angle[1]], data[:, sm.theta_true] * tau)
    return g1 + g2


class _Win:
    def __init__(self) -> None:
        self.n = 0
        self.shift = np.full(3, np.nan)
        self.s1 = np.zeros(3)
        self.s2 = np.zeros(3)
        self.sq = np.zeros(3)
        self.iae = np.zeros(3)
        self.itae = np.zeros(3)
        self.emax = np.zeros(3)
        self.effort = np.zeros(3)
        self.peak = np.zeros(3)
        self.tv = np.zeros(3)
        self.dtau_sq = np.zeros(3)
        self.n_dtau = 0
        self.last_out = np.full(3, -np.inf)  # time of the last sample with |e| >= BAND_DEG (-inf: none yet)
        self.t_first = np.nan
        self.t_last = np.nan
        self.last_tau: np.ndarray | None = None
        self.th_sq = np.zeros(3)
        self.g1_sq = np.zeros(3)
        self.last_theta_hat: np.ndarray | None = None
        self.last_theta_true: np.ndarray | None = None


class MetricsAccumulator:
    """Feed chunks of (time, data) in order; `result()` gives the nested metrics dictionary."""

    def __init__(self, sm: SignalMap, step: float, start: float, stop: float, controller_model: str = "") -> None:
        self.sm = sm
        self.h = step
        self.windows = windows_for(start, stop)
        self.stop = stop
        self.model = controller_model
        self.w = {name: _Win() for name in self.windows}

    def update(self, t: np.ndarray, data: np.ndarray) -> None:
        sm, h = self.sm, self.h
        e = data[:, sm.angle] - data[:, sm.ref]
        ae = np.abs(e)
        band = math.radians(BAND_DEG)
        tau = data[:, sm.tau]
        th_err = (data[:, sm.theta_hat] - data[:, sm.theta_true]) if (sm.theta_hat and sm.theta_true) else None
        truth = lumped_truth(data, sm, self.model)
        g_err = (data[:, sm.g1_hat] - truth) if (truth is not None and sm.g1_hat) else None
        for name, (a, b) in self.windows.items():
            last = b >= self.stop
            mask = (t >= a) & ((t <= b) if last else (t < b))
            if not mask.any():
                continue
            w = self.w[name]
            aew, ew, tw, tauw = ae[mask], e[mask], t[mask], tau[mask]
            if np.isnan(w.shift[0]):
                w.shift = aew[0].copy()
            d = aew - w.shift
            w.n += len(tw)
            w.s1 += d.sum(axis=0)
            w.s2 += (d * d).sum(axis=0)
            w.sq += (ew * ew).sum(axis=0)
            w.iae += aew.sum(axis=0) * h
            w.itae += (tw[:, None] * aew).sum(axis=0) * h
            w.emax = np.maximum(w.emax, aew.max(axis=0))
            w.effort += (tauw * tauw).sum(axis=0) * h
            w.peak = np.maximum(w.peak, np.abs(tauw).max(axis=0))
            seq = tauw if w.last_tau is None else np.vstack([w.last_tau[None, :], tauw])
            dtau = np.diff(seq, axis=0)
            w.tv += np.abs(dtau).sum(axis=0)
            w.dtau_sq += (dtau * dtau).sum(axis=0)
            w.n_dtau += len(dtau)
            outside = aew >= band
            if outside.any():
                last = len(tw) - 1 - np.argmax(outside[::-1], axis=0)  # per axis, the last row outside the band
                w.last_out = np.where(outside.any(axis=0), tw[last], w.last_out)
            if np.isnan(w.t_first):
                w.t_first = float(tw[0])
            w.t_last = float(tw[-1])
            w.last_tau = tauw[-1].copy()
            if th_err is not None:
                w.th_sq += (th_err[mask] ** 2).sum(axis=0)
                w.last_theta_hat = data[mask][-1, sm.theta_hat].copy()
                w.last_theta_true = data[mask][-1, sm.theta_true].copy()
            if g_err is not None:
                w.g1_sq += (g_err[mask] ** 2).sum(axis=0)

    def result(self) -> dict:
        out: dict = {"windows": {k: list(v) for k, v in self.windows.items()}, "tracking": {}, "effort": {}, "estimation": {}}
        for name, w in self.w.items():
            if w.n == 0:
                continue
            n = w.n
            mean_d = w.s1 / n
            var = np.maximum(w.s2 / n - mean_d * mean_d, 0.0)
            sig = np.sqrt(var)
            rmse = np.sqrt(w.sq / n)
            out["tracking"][name] = {
                ax: {
                    "sigma_e_rad": float(sig[i]),
                    "sigma_e_deg": float(math.degrees(sig[i])),
                    "rmse_rad": float(rmse[i]),
                    "rmse_deg": float(math.degrees(rmse[i])),
                    "iae": float(w.iae[i]),
                    "itae": float(w.itae[i]),
                    "max_abs_deg": float(math.degrees(w.emax[i])),
                    "band_entry_s": _band_entry(w, i, self.h),
                }
                for i, ax in enumerate(AXES)
            }
            out["effort"][name] = {
                **{
                    f"tau_{v}": {
                        "effort": float(w.effort[i]),
                        "peak": float(w.peak[i]),
                        "tv": float(w.tv[i]),
                        "dtau_rms": float(math.sqrt(w.dtau_sq[i] / w.n_dtau)) if w.n_dtau else 0.0,
                    }
                    for i, v in enumerate(VEC)
                },
                "total": {
                    "effort": float(w.effort.sum()),
                    "peak": float(w.peak.max()),
                    "tv": float(w.tv.sum()),
                    "dtau_rms": float(math.sqrt(w.dtau_sq.max() / w.n_dtau)) if w.n_dtau else 0.0,
                },
            }
            est = {}
            if w.last_theta_hat is not None:
                est["theta_rmse"] = {v: float(math.sqrt(w.th_sq[i] / n)) for i, v in enumerate(VEC)}
                est["theta_hat_end"] = {v: float(w.last_theta_hat[i]) for i, v in enumerate(VEC)}
                est["theta_true_end"] = {v: float(w.last_theta_true[i]) for i, v in enumerate(VEC)}
            if w.g1_sq.any():
                est["G1_rmse"] = {v: float(math.sqrt(w.g1_sq[i] / n)) for i, v in enumerate(VEC)}
            out["estimation"][name] = est
            out["samples"] = out.get("samples", {})
            out["samples"][name] = n
        return out


def _band_entry(w: _Win, i: int, h: float) -> float | None:
    """When axis i entered the band for good (module docstring): None if its last sample is outside."""
    if w.last_out[i] == -np.inf:
        return w.t_first
    if w.last_out[i] >= w.t_last:
        return None
    return float(w.last_out[i] + h)


def compute(
    time: np.ndarray, data: np.ndarray, sm: SignalMap, step: float, start: float, stop: float, controller_model: str = ""
) -> dict:
    acc = MetricsAccumulator(sm, step, start, stop, controller_model)
    acc.update(time, data)
    return acc.result()
