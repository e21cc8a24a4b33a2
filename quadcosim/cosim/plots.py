"""Figures of a run (PNG): attitude tracking, tracking errors, torques, theta_hat vs truth, G1_hat vs truth;
`figures_in_two` draws them in two processes."""

from __future__ import annotations

import io
import os
import pickle
import traceback
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fmu_src.control.controllers import CONTROLLERS, DW  # noqa: E402

from .metrics import AXES, VEC, SignalMap, lumped_truth  # noqa: E402
from .results import atomic_write_bytes  # noqa: E402

MAX_POINTS = 8000


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, n // MAX_POINTS))


def _save(fig, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def figures(
    time: np.ndarray, data: np.ndarray, sm: SignalMap, out: Path, title: str, controller_model: str, only: set[str] | None = None
) -> list[Path]:
    """Write the standard figures of one run into `out` (those named in `only`, if given); return their paths."""
    s = _decimate(len(time))
    t = time[s]
    d = data[s]
    paths = []
    for name, draw in FIGURES.items():
        if only is not None and name not in only:
            continue
        fig = draw(t, d, sm, title, controller_model)
        if fig is not None:
            paths.append(out / name)
            _save(fig, paths[-1])
    return paths


def figures_in_two(time: np.ndarray, data: np.ndarray, sm: SignalMap, out: Path, title: str, controller_model: str) -> list[Path]:
    """`figures`, drawn by this process and a forked second one, about half each (2 cores); the same files."""
    names = list(FIGURES)
    mine, theirs = set(names[:2]), set(names[2:])  # tracking + errors (insets) | torques, theta_hat, G1_hat
    args = (sm, out, title, controller_model)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            os.close(r)
            try:
                reply = ("ok", figures(time, data, *args, only=theirs))
            except Exception:
                reply = ("error", traceback.format_exc())
            with os.fdopen(w, "wb") as f:
                f.write(pickle.dumps(reply))
            code = 0
        finally:
            os._exit(code)
    os.close(w)
    try:
        paths = figures(time, data, *args, only=mine)
    finally:
        with os.fdopen(r, "rb") as f:
            raw = f.read()
        os.waitpid(pid, 0)
    status, value = pickle.loads(raw) if raw else ("error", "the second figure process stopped unexpectedly")
    if status != "ok":
        raise RuntimeError(value)
    got = {p.name: p for p in [*paths, *value]}
    return [got[n] for n in names if n in got]


def _three_axes():
    """One figure with a row per axis (roll, pitch, yaw or x, y, z) over a shared time axis."""
    return plt.subplots(3, 1, figsize=(9, 7), sharex=True)


def _finish(axs, title: str, legend: bool = False) -> None:
    if legend:
        axs[0].legend(loc="upper right")
    axs[0].set_title(title)
    axs[-1].set_xlabel("time [s]")


def _tracking(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        ax.plot(t, np.degrees(d[:, sm.ref[i]]), "k--", lw=1, label="reference")
        ax.plot(t, np.degrees(d[:, sm.angle[i]]), lw=1, label="plant")
        ax.set_ylabel(f"{AXES[i]} [deg]")
    _finish(axs, f"{title}: attitude tracking", legend=True)
    return fig


def _errors(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        ax.plot(t, np.degrees(d[:, sm.angle[i]] - d[:, sm.ref[i]]), lw=0.8)
        ax.set_ylabel(f"e_{AXES[i]} [deg]")
        steady = t >= 2.0
        if steady.any():
            lim = np.abs(np.degrees(d[steady, sm.angle[i]] - d[steady, sm.ref[i]])).max()
            inset = ax.inset_axes([0.55, 0.5, 0.43, 0.45])
            inset.plot(t[steady], np.degrees(d[steady, sm.angle[i]] - d[steady, sm.ref[i]]), lw=0.6)
            inset.set_ylim(-1.1 * lim, 1.1 * lim)
            inset.tick_params(labelsize=7)
    _finish(axs, f"{title}: attitude tracking errors (inset: t >= 2 s)")
    return fig


def _torques(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        ax.plot(t, d[:, sm.tau[i]], lw=0.8)
        ax.set_ylabel(f"tau_{VEC[i]} [N.m]")
    _finish(axs, f"{title}: control torques")
    return fig


def _theta_hat(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    if not (sm.theta_hat and sm.theta_true and np.any(d[:, sm.theta_hat])):
        return None
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        ax.plot(t, d[:, sm.theta_true[i]], "k--", lw=1, label="true 1/J - 1")
        ax.plot(t, d[:, sm.theta_hat[i]], lw=1, label="theta_hat")
        ax.set_ylabel(f"theta_{i + 1}")
    _finish(axs, f"{title}: parameter estimates", legend=True)
    return fig


def _g1_hat(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    truth = lumped_truth(d, sm, controller_model)
    if truth is None or not sm.g1_hat:
        return None
    label = "Dw = G1 + G2" if CONTROLLERS[controller_model].lumped_truth == DW else "G1"
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        ax.plot(t, truth[:, i], "k--", lw=1, label=f"true {label}")
        ax.plot(t, d[:, sm.g1_hat[i]], lw=0.8, label="estimate")
        lim = np.percentile(np.abs(truth[t >= 1.0, i]), 99.5) * 1.5 if (t >= 1.0).any() else None
        if lim:
            ax.set_ylim(-lim, lim)
        ax.set_ylabel(f"{label.split(' ')[0]}_{i + 1} [rad/s2]")
    _finish(axs, f"{title}: lumped-term estimate vs truth (y axis clipped to t >= 1 s)", legend=True)
    return fig


# The figures, in order; each draws one or returns None when the run has nothing to show for it.
FIGURES = {
    "tracking.png": _tracking,
    "errors.png": _errors,
    "torques.png": _torques,
    "theta_hat.png": _theta_hat,
    "G1_hat.png": _g1_hat,
}
