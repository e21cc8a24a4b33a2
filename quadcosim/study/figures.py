"""The study's figures (paper Figs. 3-15, the comparison, the torques, the paper-literal and delay runs), drawn from
the runs' traces (quadcosim.study.analysis) and the numbers of tables.json; one function per figure or family."""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fmu_src.control.controllers import CONTROLLERS, PAPER_METHOD

from ..cosim.metrics import AXES, VEC
from ..cosim.results import atomic_write_bytes
from .format import count, fmt
from .runs import DELAY_RUNS, PAPER, comparison_scenario

Traces = dict[str, dict]
Save = Callable[[str, Any, str], None]  # (figure key, matplotlib figure, caption)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    _plt().close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _has(tr: dict, key: str) -> bool:
    return key in tr and len(tr.get("t", [])) > 0


def _absmax_blocks(y: np.ndarray) -> np.ndarray:
    """|y| per envelope block (the envelope interleaves block minima and maxima)."""
    a = np.abs(y)
    if len(a) % 2:
        return a
    m = np.maximum(a[0::2], a[1::2])
    return np.repeat(m, 2, axis=0)


def figures(fig_dir: Path, tables: dict, traces: Traces) -> dict[str, dict]:
    """Write the study figures; return {key: {"file": name, "caption": text}} for those written."""
    plt = _plt()
    runs = tables["runs"]
    made: dict[str, dict] = {}

    def save(key: str, fig, caption: str) -> None:
        name = f"{key}.png"
        _save(fig, fig_dir / name)
        made[key] = {"file": f"figures/{name}", "caption": caption}

    paper = traces.get(PAPER, {})
    paper_method(plt, save, paper)
    gamma(plt, save, runs, [(n, traces.get(n, {})) for n in tables.get("gamma_runs", [])])
    comparators(plt, save, runs, traces)
    comp = [(e["scenario"], traces.get(e["scenario"], {})) for e in tables["comparison"]]
    comparison(plt, save, runs, [(n, tr) for n, tr in comp if _has(tr, "e")], len(tables["comparison"]))
    head_panel(
        plt,
        save,
        runs,
        traces,
        tables.get("literal_runs", []),
        "fig_literal",
        "Paper-literal parameters (theta_min = -5): the first 2 s (red: theta_hat = -1)",
        "The paper-literal runs: theta_hat, roll error and torque over the first 2 s, up to the stop of a failed run.",
    )
    head_panel(
        plt,
        save,
        runs,
        traces,
        list(DELAY_RUNS),
        "fig_delay",
        "theta_min = -0.5 with and without one step of loop delay, and the default under Jacobi (first 2 s)",
        "One step of loop delay: adaptive + USDE with theta_min = -0.5 under Gauss-Seidel and Jacobi, and the "
        "default (theta_min = 0) under Jacobi.",
    )
    jac = [(e["scenario"], traces.get(e["scenario"], {})) for e in tables["study"] if e["group"] == "jacobi"]
    jac = [(n, tr) for n, tr in jac if _has(tr, "e")]
    if jac:
        fig = _error_magnitudes(plt, jac, runs, "Jacobi master (one step of loop delay), defaults: |e| (block maxima, log scale)")
        save("fig_jacobi_errors", fig, f"The {count(len(jac))} controllers under the Jacobi master (one step of loop delay).")
    return made


# -- the paper's method ------------------------------------------------------------------------------------


def paper_method(plt, save: Save, paper: dict) -> None:
    """Figs. 3-10 of the paper's method on the paper scenario (`paper`: its traces)."""
    if _has(paper, "angle"):
        save(
            "fig03_tracking",
            _fig03_tracking(plt, paper),
            "Fig. 3: attitude tracking of the paper's method (reference assumed: 0.2 sin(0.5 t) rad).",
        )
        save(
            "fig04_errors",
            _fig04_errors(plt, paper),
            "Fig. 4: tracking errors of the paper's method; left the transient, right the whole run.",
        )
    if _has(paper, "theta_hat"):
        save(
            "fig05_07_theta_hat",
            _fig05_07_theta_hat(plt, paper),
            "Figs. 5-7: theta_hat against the true 1/J - 1 (the inertia switches at 40 s).",
        )
    if _has(paper, "G1_hat") and "G1_truth" in paper:
        save(
            "fig08_10_G1_hat",
            _fig08_10_g1_hat(plt, paper),
            "Figs. 8-10: the USDE's G1_hat against the true G1 and against what it tracks when "
            "theta_hat is wrong, G1 + R diag(theta - theta_hat) tau.",
        )


def _fig03_tracking(plt, paper: dict):
    t = paper["t"]
    fig, axs = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for i, ax in enumerate(AXES):
        axs[i].plot(t, np.degrees(paper["ref"][:, i]), "k--", lw=1, label="reference")
        axs[i].plot(t, np.degrees(paper["angle"][:, i]), lw=1, label="plant")
        axs[i].set_ylabel(f"{ax} [deg]")
    axs[0].legend(loc="upper right")
    axs[0].set_title("Adaptive + USDE (paper scenario, defaults): attitude tracking")
    axs[-1].set_xlabel("time [s]")
    return fig


def _fig04_errors(plt, paper: dict):
    t = paper["t"]
    fig, axs = plt.subplots(3, 2, figsize=(12, 7), sharex="col")
    for i, ax in enumerate(AXES):
        axs[i, 0].plot(paper["head_t"], np.degrees(paper["head_e"][:, i]), lw=1)
        axs[i, 0].set_ylabel(f"e_{ax} [deg]")
        e = np.degrees(paper["e"][:, i])
        axs[i, 1].plot(t, e, lw=0.6)
        late = t >= 2.0
        if late.any():
            lim = 1.1 * float(np.abs(e[late]).max()) or 1e-9
            axs[i, 1].set_ylim(-lim, lim)
    axs[0, 0].set_title("0-2 s (full resolution)")
    axs[0, 1].set_title("0-80 s, y axis scaled to t >= 2 s")
    axs[-1, 0].set_xlabel("time [s]")
    axs[-1, 1].set_xlabel("time [s]")
    fig.suptitle("Adaptive + USDE: attitude tracking errors")
    fig.tight_layout()
    return fig


def _fig05_07_theta_hat(plt, paper: dict):
    fig, axs = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for i in range(3):
        axs[i].plot(paper["t"], paper["theta_true"][:, i], "k--", lw=1, label="true 1/J - 1")
        axs[i].plot(paper["t"], paper["theta_hat"][:, i], lw=1, label="theta_hat")
        axs[i].set_ylabel(f"theta_{i + 1}")
    axs[0].legend(loc="upper right")
    axs[0].set_title("Adaptive + USDE: parameter estimates vs truth")
    axs[-1].set_xlabel("time [s]")
    return fig


def _fig08_10_g1_hat(plt, paper: dict):
    t = paper["t"]
    fig, axs = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for i in range(3):
        axs[i].plot(t, paper["G1_truth"][:, i], "k--", lw=1, label="true G1")
        if "G1_target" in paper:
            axs[i].plot(t, paper["G1_target"][:, i], color="tab:green", lw=0.8, label="G1 + R diag(theta - theta_hat) tau")
        axs[i].plot(t, paper["G1_hat"][:, i], color="tab:orange", lw=0.7, label="G1_hat (USDE)")
        late = t >= 1.0
        if late.any():
            both = np.concatenate([paper["G1_truth"][late, i], paper["G1_hat"][late, i]])
            lim = 1.5 * float(np.percentile(np.abs(both), 99.5))
            axs[i].set_ylim(-lim, lim)
        axs[i].set_ylabel(f"G1_{i + 1} [rad/s2]")
    axs[0].legend(loc="upper right", fontsize=8)
    axs[0].set_title("Adaptive + USDE: G1_hat vs truth (y axis clipped to t >= 1 s)")
    axs[-1].set_xlabel("time [s]")
    return fig


def gamma(plt, save: Save, runs: dict, gam: list[tuple[str, dict]]) -> None:
    """Fig. 11 (theta_hat for three adaptation gains) and the torques of the Gamma study."""
    if not (gam and all(_has(tr, "theta_hat") for _, tr in gam)):
        return
    fig, axs = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for i in range(3):
        axs[i].plot(gam[0][1]["t"], gam[0][1]["theta_true"][:, i], "k--", lw=1, label="true 1/J - 1")
        for n, tr in gam:
            axs[i].plot(tr["t"], tr["theta_hat"][:, i], lw=1, label=f"Gamma = {fmt(runs[n]['parameters']['Gamma'])}")
        axs[i].set_ylabel(f"theta_{i + 1}")
    axs[0].legend(loc="upper right", fontsize=8)
    axs[0].set_title("Fig. 11: parameter identification for three adaptive rates (defaults otherwise)")
    axs[-1].set_xlabel("time [s]")
    save("fig11_gamma", fig, "Fig. 11: theta_hat for Gamma = 5, 15, 25 against the truth.")

    fig, axs = plt.subplots(3, 2, figsize=(12, 7.5), sharex="col")
    for i, v in enumerate(VEC):
        for n, tr in gam:
            lab = f"Gamma = {fmt(runs[n]['parameters']['Gamma'])}"
            axs[i, 0].plot(tr["head_t"], tr["head_tau"][:, i], lw=0.8, label=lab)
            late = tr["t"] >= 2.0
            axs[i, 1].plot(tr["t"][late], tr["tau"][late, i], lw=0.6, label=lab)
        axs[i, 0].set_ylabel(f"tau_{v} [N.m]")
    axs[0, 0].legend(loc="upper right", fontsize=8)
    axs[0, 0].set_title("0-2 s (full resolution)")
    axs[0, 1].set_title("2-80 s (min/max envelope: chattering shows as band width)")
    axs[-1, 0].set_xlabel("time [s]")
    axs[-1, 1].set_xlabel("time [s]")
    fig.tight_layout()
    save("fig11_gamma_torques", fig, "Torques of the Gamma study (the paper states that a larger Gamma chatters more).")


# -- the comparators ---------------------------------------------------------------------------------------


def comparators(plt, save: Save, runs: dict, traces: Traces) -> None:
    """Tracking and tracking errors of every comparator: the paper's figures where it has some (Figs. 12-15)."""
    for kind in CONTROLLERS.values():
        if kind is PAPER_METHOD:
            continue
        n = comparison_scenario(kind)
        tr = traces.get(n, {})
        if not _has(tr, "angle"):
            continue
        figs = kind.paper_figures
        key = f"fig{figs.replace('-', '_')}_{kind.key}" if figs else f"fig_{kind.key}"
        what = f"Figs. {figs}" if figs else f"{kind.label} (no figure in the paper)"
        save(key, _tracking_errors(plt, tr, runs[n]["label"]), f"{what}: tracking and tracking errors of {runs[n]['label']}.")


def _tracking_errors(plt, tr: dict, title: str):
    fig, axs = plt.subplots(3, 2, figsize=(12, 7.5), sharex="col")
    t = tr["t"]
    late = t >= 2.0
    for i, ax in enumerate(AXES):
        a = axs[i, 0]
        a.plot(t, np.degrees(tr["ref"][:, i]), "k--", lw=1, label="reference")
        a.plot(t, np.degrees(tr["angle"][:, i]), lw=0.9, label="plant")
        a.set_ylabel(f"{ax} [deg]")
        b = axs[i, 1]
        e = np.degrees(tr["e"][:, i])
        b.plot(t, e, lw=0.6)
        if late.any():
            lim = 1.1 * float(np.abs(e[late]).max()) or 1e-9
            b.set_ylim(-lim, lim)
        b.set_ylabel(f"e_{ax} [deg]")
    axs[0, 0].legend(loc="upper right", fontsize=8)
    axs[0, 0].set_title(f"{title}: attitude tracking")
    axs[0, 1].set_title("tracking error (y axis scaled to t >= 2 s; the transient is clipped)")
    axs[-1, 0].set_xlabel("time [s]")
    axs[-1, 1].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def comparison(plt, save: Save, runs: dict, comp: list[tuple[str, dict]], n_controllers: int) -> None:
    """|e| of every controller side by side, and each one's torques."""
    if not comp:
        return
    fig = _error_magnitudes(
        plt,
        comp,
        runs,
        f"Tracking error magnitude of the {count(n_controllers)} controllers (block maxima, log scale)",
        switch_at=40.0,
    )
    save(
        "fig_comparison_errors",
        fig,
        f"Side by side: |e| of the {count(n_controllers)} controllers on a log scale; the inertia switches at 40 s.",
    )
    for n, tr in comp:
        fig, axs = plt.subplots(3, 2, figsize=(12, 7), sharex="col")
        for i, v in enumerate(VEC):
            axs[i, 0].plot(tr["head_t"], tr["head_tau"][:, i], lw=0.8)
            late = tr["t"] >= 2.0
            axs[i, 1].plot(tr["t"][late], tr["tau"][late, i], lw=0.6)
            axs[i, 0].set_ylabel(f"tau_{v} [N.m]")
        axs[0, 0].set_title("0-2 s (full resolution)")
        axs[0, 1].set_title("2-80 s (min/max envelope)")
        axs[-1, 0].set_xlabel("time [s]")
        axs[-1, 1].set_xlabel("time [s]")
        fig.suptitle(f"{runs[n]['label']}: control torques")
        fig.tight_layout()
        save(f"torques_{n}", fig, f"Control torques of {runs[n]['label']} (the paper shows none).")


def _error_magnitudes(plt, traces: list, runs: dict, title: str, switch_at: float | None = None):
    """|e| per axis of several runs on a log scale (block maxima), one row per axis."""
    fig, axs = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    for i, ax in enumerate(AXES):
        for n, tr in traces:
            mag = np.maximum(np.degrees(_absmax_blocks(tr["e"][:, i])), 1e-7)
            axs[i].semilogy(tr["t"], mag, lw=0.8, label=runs[n]["label"])
        axs[i].set_ylabel(f"|e_{ax}| [deg]")
        if switch_at is not None:
            axs[i].axvline(switch_at, color="k", lw=0.5, ls=":")
    axs[0].legend(loc="upper right", fontsize=7, ncol=2)
    axs[0].set_title(title)
    axs[-1].set_xlabel("time [s]")
    return fig


def head_panel(plt, save: Save, runs: dict, traces: Traces, names: list[str], key: str, title: str, caption: str) -> None:
    """theta_hat (x, y), the roll error and the torque of several runs over their first 2 s."""
    items = [(n, traces.get(n, {})) for n in names if len(traces.get(n, {}).get("head_t", [])) > 0]
    if not items:
        return
    fig, axs = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    for n, tr in items:
        r = runs[n]
        lab = r["label"] + ("" if r.get("completed") else f" (stopped at {fmt(r.get('stop_time_s'))} s)")
        ht = tr["head_t"]
        for i in range(2):
            if "head_theta_hat" in tr:
                axs[i].plot(ht, tr["head_theta_hat"][:, i], lw=1, label=lab)
        axs[2].plot(ht, np.degrees(tr["head_e"][:, 0]), lw=1, label=lab)
        axs[3].semilogy(ht, np.maximum(np.abs(tr["head_tau"]).max(axis=1), 1e-6), lw=1, label=lab)
    axs[0].set_ylabel("theta_hat_x")
    axs[1].set_ylabel("theta_hat_y")
    for a in axs[:2]:
        a.axhline(-1.0, color="r", lw=0.6, ls=":")
    axs[2].set_ylabel("e_roll [deg]")
    axs[2].set_ylim(-60, 60)
    axs[3].set_ylabel("max |tau| [N.m]")
    axs[0].legend(loc="upper right", fontsize=7)
    axs[0].set_title(title)
    axs[-1].set_xlabel("time [s]")
    save(key, fig, caption)
