"""The lean metrics of a run: only what a robustness probe reads, in one vectorised pass over the kept record.

A probe of the robustness battery (benchmark/robustness.py) reads, of a run's metrics, per window the worst axis's RMSE
and largest |e| (tracks, diverged), the RMS of the torque increment (chatter), and of the nominal run the transient's
peak torques, its torque-squared integral and the entry into the 1 deg band; margins read the spectra of an excited
run. This module computes exactly those, on the record of exactly the columns they need (attitude, reference,
commanded torque, and the applied torque when the run has spectra), with the same keys as cosim.metrics:

    {"windows", "tracking": {w: {axis: {rmse_deg, max_abs_deg, band_entry_s}}},
     "effort": {w: {"total": {effort, peak, peak_after_10ms, dtau_rms}}}, "spectra" (excited runs)}

Every number is bit for bit cosim.metrics.MetricsAccumulator's: that one adds each chunk's terms one after the other
(a sequential sum per chunk of `chunk` rows, cosim.master.Master.run's) and adds the chunk's sum to the window's; here
the same terms are summed over the same pieces (a window's rows cut at the chunk boundaries) in the same order, down
the rows (engine.sums: in C, or by numpy's accumulate, which is sequential by definition), and the pieces' sums added
one after the other. Maxima do not depend on the order. tests/test_lean_metrics.py compares the two on the battery's runs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..engine.sums import piece_sums
from . import spectra as SP
from .metrics import AXES, BAND_DEG, LATE_S, VEC, SignalMap, windows_for
from .scenario import Scenario, fmu_variables

CHUNK = 8192  # rows: cosim.master.Master.run's chunk, whose boundaries the sums follow
TRACKING_KEYS = ("rmse_deg", "max_abs_deg", "band_entry_s")  # what tracking[w][axis] holds here
EFFORT_KEYS = ("effort", "peak", "peak_after_10ms", "dtau_rms")  # what effort[w]["total"] holds here


def gives(path: str) -> bool:
    """Whether the metric at the dotted `path` ("tracking.42-80.roll.max_abs_deg") is one the lean metrics give (bit
    for bit the full metrics' number there, for every window the run covers)."""
    parts = path.split(".")
    if len(parts) != 4:
        return False
    kind, _, which, key = parts
    if kind == "tracking":
        return which in AXES and key in TRACKING_KEYS
    return kind == "effort" and which == "total" and key in EFFORT_KEYS


def columns(sc: Scenario) -> list[str] | None:
    """The record's columns the lean metrics read ("instance.variable", through each component's variable map): the
    plant's attitude, the reference, the controller's torque and, with a test excitation, the actuator's applied torque;
    None when one of them is not an output of its FMU (the full metrics then, which say so their own way)."""
    plant, ref, ctrl = sc.role("plant"), sc.role("reference"), sc.controller
    if plant is None or ref is None or ctrl is None:
        return None
    want = [(plant, a) for a in AXES] + [(ref, f"{a}_ref") for a in AXES] + [(ctrl, f"tau_{v}") for v in VEC]
    act = sc.role("actuator")
    if SP.excitation_of(sc) is not None and act is not None:
        want += [(act, f"tau_applied_{v}") for v in VEC]
    names = []
    for comp, var in want:
        own = comp.map.get(var, var)
        v = fmu_variables(comp.fmu).get(own)
        if v is None or v.causality != "output":
            return None
        names.append(f"{comp.name}.{own}")
    return names


def signal_map(sc: Scenario, names: list[str]) -> SignalMap:
    """The SignalMap of a record of `names` (columns()), by cosim.metrics' own names."""
    act = sc.role("actuator")
    aliases = {f"{c.name}.{ours}": f"{c.name}.{theirs}" for c in sc.components.values() for ours, theirs in c.map.items()}
    return SignalMap.from_columns(
        names, sc.role("plant").name, sc.role("reference").name, sc.controller.name, act.name if act else None, aliases
    )


def compute(time: np.ndarray, data: np.ndarray, sm: SignalMap, sc: Scenario, chunk: int = CHUNK) -> dict[str, Any]:
    """The lean metrics (module docstring) of the rows `time`, `data` of a run of `sc`, recorded in chunks of `chunk`."""
    if not len(time):  # a run that ended in its first step: no metrics, as cosim.metrics gives none
        return {}
    wins = windows_for(sc.start, sc.stop)
    out: dict[str, Any] = {"windows": {k: list(v) for k, v in wins.items()}, "tracking": {}, "effort": {}}
    q = _quantities(data, sm)
    for name, (a, b) in wins.items():
        i = int(np.searchsorted(time, a, "left"))
        j = int(np.searchsorted(time, b, "right" if b >= sc.stop else "left"))
        if j > i:
            out["tracking"][name], out["effort"][name] = _window(time, q, i, j, a, sc.step, chunk)
    excitation = SP.excitation_of(sc)
    if excitation is not None and sm.applied is not None:
        acc = SP.SpectrumAccumulator(*excitation, sm.tau, sm.applied, sc.step, sc.start, wins)
        for k0 in range(0, len(time), chunk):
            acc.update(time[k0 : k0 + chunk], data[k0 : k0 + chunk])
        out["spectra"] = acc.result()
    return out


def _quantities(data: np.ndarray, sm: SignalMap) -> np.ndarray:
    """(15, rows), one quantity per contiguous row (numpy is slow on rows of three): per axis e^2, tau^2, the squared
    torque increment tau_k - tau_k-1 (row 0: 0.0, never summed), |e| and |tau|."""
    q = np.empty((15, len(data)))
    for k in range(3):
        e = np.subtract(data[:, sm.angle[k]], data[:, sm.ref[k]], out=q[9 + k])
        np.multiply(e, e, out=q[k])
        np.abs(e, out=q[9 + k])
        tau = data[:, sm.tau[k]]
        np.multiply(tau, tau, out=q[3 + k])
        q[6 + k, 0] = 0.0
        d = np.subtract(tau[1:], tau[:-1], out=q[6 + k, 1:])
        np.multiply(d, d, out=d)
        np.abs(tau, out=q[12 + k])
    return q


def _window(
    t: np.ndarray, q: np.ndarray, i: int, j: int, a: float, h: float, chunk: int
) -> tuple[dict[str, Any], dict[str, Any]]:
    """tracking[w] and effort[w]["total"] of the window of rows i .. j - 1 (starting at time a); `q`: _quantities."""
    edges = [i, *range((i // chunk + 1) * chunk, j, chunk), j]
    sums = piece_sums(q[0:6].T, edges)
    # The window's first sample has no increment: its first piece's increments start one row later (the original
    # adds 0.0 first, which adds exactly); a window of one sample has none.
    inc = piece_sums(q[6:9].T, [i + 1, *edges[1:]]) if j - i > 1 else np.zeros((1, 3))
    sq, effort, dtau_sq = np.zeros(3), np.zeros(3), np.zeros(3)
    for s in sums:
        sq += s[0:3]
        effort += s[3:6] * h
    for s in inc:
        dtau_sq += s
    n, n_dtau = j - i, j - i - 1
    rmse = np.sqrt(sq / n)
    ae, atau, tw = q[9:12, i:j], q[12:15, i:j], t[i:j]
    emax = ae.max(axis=1)
    outside = ae >= math.radians(BAND_DEG)
    tracking = {
        ax: {
            "rmse_deg": float(math.degrees(rmse[k])),
            "max_abs_deg": float(math.degrees(emax[k])),
            "band_entry_s": _band_entry(tw, outside[k], h),
        }
        for k, ax in enumerate(AXES)
    }
    dtau_rms = np.sqrt(dtau_sq / n_dtau) if n_dtau else np.zeros(3)
    late = int(np.searchsorted(tw, a + LATE_S, "left"))  # t increases: the rows from 10 ms on are one slice
    peak_late = np.maximum(np.zeros(3), atau[:, late:].max(axis=1)) if late < len(tw) else np.zeros(3)
    total = {
        "effort": float(effort.sum()),
        "peak": float(atau.max(axis=1).max()),
        "peak_after_10ms": float(peak_late.max()),
        "dtau_rms": float(dtau_rms.max()),
    }
    return tracking, {"total": total}


def _band_entry(tw: np.ndarray, outside: np.ndarray, h: float) -> float | None:
    """cosim.metrics' band entry of one axis: the window's first time when |e| never leaves the band, None when the
    last sample is outside, else the last time outside plus one step."""
    if not outside.any():
        return float(tw[0])
    last = float(tw[len(tw) - 1 - int(np.argmax(outside[::-1]))])
    return None if last >= float(tw[-1]) else float(last + h)
