"""The study report: figures from the runs' traces, tables and findings from tables.json, written as
Markdown (report.md) and as the same content in HTML with the figures inline (report.html).

Every number in the text comes from the `tables` dictionary (tables.json); the findings are phrased
with conditionals on those numbers, so the text stays true when a number changes.
"""

from __future__ import annotations

import base64
import html
import io
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from .cosim.metrics import AXES, VEC
from .cosim.results import atomic_write_bytes

WINDOW_NAMES = ("0-2", "2-40", "40-42", "42-80", "all")
WINDOW_TITLES = {"0-2": "0-2 s (initial transient)", "2-40": "2-40 s (steady, first inertia)",
                 "40-42": "40-42 s (inertia switch)", "42-80": "42-80 s (steady, second inertia)", "all": "0-80 s (whole run)"}
SWEEP_HINT = "quadcosim sweep scenarios/sweeps/<file>.toml"


# -- sweeps ---------------------------------------------------------------------------------------------

def find_sweeps(dirs: list[Path] | None) -> list[dict]:
    """Sweep result folders to include: the ones given, else results/sweeps/*/ that hold a summary.md."""
    if dirs:
        from .errors import UsageError

        found = []
        for d in dirs:
            if not (d / "summary.md").is_file():
                raise UsageError(f"--sweeps {d}: no summary.md in that folder (a sweep writes it: {SWEEP_HINT})")
            found.append(d)
    else:
        found = sorted(p.parent for p in (Path.cwd() / "results" / "sweeps").glob("*/summary.md"))
    return [{"dir": str(d), "summary_md": str(d / "summary.md"),
             "summary_json": str(d / "summary.json") if (d / "summary.json").is_file() else None} for d in found]


# -- formatting -------------------------------------------------------------------------------------------

def fmt(x: Any, digits: int = 4) -> str:
    """A number as the report prints it: `digits` significant digits; '-' for missing."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def _cell(c: Any) -> str:
    return (c if isinstance(c, str) else fmt(c)).replace("|", "\\|")


def table(header: list[str], rows: list[list[Any]]) -> str:
    """A Markdown pipe table; numbers through fmt(), pipes inside cells escaped."""
    out = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(_cell(c) for c in r) + " |")
    return "\n".join(out)


def _ranking(values: dict[str, float]) -> list[str]:
    return [k for k, _ in sorted(values.items(), key=lambda kv: kv[1])]


# -- figures ----------------------------------------------------------------------------------------------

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


def figures(fig_dir: Path, tables: dict, traces: dict[str, dict]) -> dict[str, dict]:
    """Write the study figures; return {key: {"file": name, "caption": text}} for those written."""
    plt = _plt()
    runs = tables["runs"]
    made: dict[str, dict] = {}

    def save(key: str, fig, caption: str) -> None:
        name = f"{key}.png"
        _save(fig, fig_dir / name)
        made[key] = {"file": f"figures/{name}", "caption": caption}

    paper = traces.get("paper", {})
    if _has(paper, "angle"):
        t = paper["t"]
        fig, axs = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
        for i, ax in enumerate(AXES):
            axs[i].plot(t, np.degrees(paper["ref"][:, i]), "k--", lw=1, label="reference")
            axs[i].plot(t, np.degrees(paper["angle"][:, i]), lw=1, label="plant")
            axs[i].set_ylabel(f"{ax} [deg]")
        axs[0].legend(loc="upper right")
        axs[0].set_title("Adaptive + USDE (paper scenario, defaults): attitude tracking")
        axs[-1].set_xlabel("time [s]")
        save("fig03_tracking", fig, "Fig. 3: attitude tracking of the paper's method (reference assumed: 0.2 sin(0.5 t) rad).")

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
        save("fig04_errors", fig, "Fig. 4: tracking errors of the paper's method; left the transient, right the whole run.")

    if _has(paper, "theta_hat"):
        fig, axs = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
        for i in range(3):
            axs[i].plot(paper["t"], paper["theta_true"][:, i], "k--", lw=1, label="true 1/J - 1")
            axs[i].plot(paper["t"], paper["theta_hat"][:, i], lw=1, label="theta_hat")
            axs[i].set_ylabel(f"theta_{i + 1}")
        axs[0].legend(loc="upper right")
        axs[0].set_title("Adaptive + USDE: parameter estimates vs truth")
        axs[-1].set_xlabel("time [s]")
        save("fig05_07_theta_hat", fig, "Figs. 5-7: theta_hat against the true 1/J - 1 (the inertia switches at 40 s).")

    if _has(paper, "G1_hat") and "G1_truth" in paper:
        t = paper["t"]
        fig, axs = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
        for i in range(3):
            axs[i].plot(t, paper["G1_truth"][:, i], "k--", lw=1, label="true G1")
            if "G1_target" in paper:
                axs[i].plot(t, paper["G1_target"][:, i], color="tab:green", lw=0.8,
                            label="G1 + R diag(theta - theta_hat) tau")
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
        save("fig08_10_G1_hat", fig, "Figs. 8-10: the USDE's G1_hat against the true G1 and against what it tracks when "
             "theta_hat is wrong, G1 + R diag(theta - theta_hat) tau.")

    gam = [(n, traces.get(n, {})) for n in tables.get("gamma_runs", [])]
    if all(_has(tr, "theta_hat") for _, tr in gam) and gam:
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

    paper_figs = {"paper_adaptive": ("fig12_13_adaptive", "Figs. 12-13"), "paper_usde": ("fig14_15_usde", "Figs. 14-15"),
                  "paper_eso": ("fig_eso", "ESO (no figure in the paper)"),
                  "paper_rbfnn": ("fig_rbfnn", "RBFNN (no figure in the paper)")}
    for n, (key, what) in paper_figs.items():
        tr = traces.get(n, {})
        if _has(tr, "angle"):
            save(key, _tracking_errors(plt, tr, runs[n]["label"]), f"{what}: tracking and tracking errors of {runs[n]['label']}.")

    comp = [(e["scenario"], traces.get(e["scenario"], {})) for e in tables["comparison"]]
    comp = [(n, tr) for n, tr in comp if _has(tr, "e")]
    if comp:
        fig = _error_magnitudes(plt, comp, runs, "Tracking error magnitude of the five controllers "
                                "(block maxima, log scale)", switch_at=40.0)
        save("fig_comparison_errors", fig,
             "Side by side: |e| of the five controllers on a log scale; the inertia switches at 40 s.")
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

    def head_panel(names: list[str], key: str, title: str, caption: str) -> None:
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

    head_panel(tables.get("literal_runs", []), "fig_literal",
               "Paper-literal parameters (theta_min = -5): the first 2 s (red: theta_hat = -1)",
               "The paper-literal runs: theta_hat, roll error and torque over the first 2 s, up to the stop of a failed run.")
    head_panel(["theta_min_m05", "jacobi_theta_min_m05", "jacobi_adaptive_usde"], "fig_delay",
               "theta_min = -0.5 with and without one step of loop delay, and the default under Jacobi (first 2 s)",
               "One step of loop delay: adaptive + USDE with theta_min = -0.5 under Gauss-Seidel and Jacobi, and the "
               "default (theta_min = 0) under Jacobi.")

    jac = [(e["scenario"], traces.get(e["scenario"], {})) for e in tables["study"] if e["group"] == "jacobi"]
    jac = [(n, tr) for n, tr in jac if _has(tr, "e")]
    if jac:
        fig = _error_magnitudes(plt, jac, runs, "Jacobi master (one step of loop delay), defaults: |e| "
                                "(block maxima, log scale)")
        save("fig_jacobi_errors", fig, "The five controllers under the Jacobi master (one step of loop delay).")
    return made


# -- the text ---------------------------------------------------------------------------------------------

def _sig(run: dict, window: str, axis: str, key: str = "sigma_e_deg") -> float | None:
    try:
        return run["tracking"][window][axis][key]
    except (KeyError, TypeError):
        return None


def _pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


def _outcome(run: dict) -> str:
    if "crash" in run:
        return f"crashed: {run['crash']}"
    if run.get("completed"):
        return "completed"
    return f"stopped at t = {fmt(run.get('stop_time_s'))} s"


def _log_message(run: dict) -> str:
    msgs = run.get("fmu_log_errors") or []
    if not msgs:
        return run.get("error") or ""
    return msgs[0]


def assumptions(tables: dict) -> list[str]:
    runs = tables["runs"]
    rbf = runs.get("paper_rbfnn", {}).get("parameters", {})
    usde = runs.get("paper", {}).get("parameters", {})
    eso = runs.get("paper_eso", {}).get("parameters", {})
    return [
        "**Reference trajectory (assumed).** Theta_d(t) = 0.2 sin(0.5 t) rad on roll, pitch and yaw. The paper does not "
        "state its reference; every comparison with its numbers rests on this assumption (DESIGN section 4).",
        "**The paper's table unit.** Tables 2 and 3 print \"RMSE (rad)\", but the quantity is eq. (41), "
        "sigma_e = sqrt(mean((|e| - mean|e|)^2)), the standard deviation of |e| (not an RMSE), and the values look like "
        "degrees. We give sigma_e in deg and in rad, and the RMSE separately.",
        "**Adaptive law.** sigma = phi^T e_Omega with phi = R diag(tau) (the paper prints phi e_Omega; its Lyapunov "
        "steps (32)-(36) need the transpose). Forward Euler over the step, then a componentwise clamp into "
        "[theta_min, theta_max] (discrete projection).",
        "**Decomposition of the dynamics.** dx2/dt = G1 + phi theta + tau with "
        "G1 = dR/dt Omega + R J^-1 (-Omega x J Omega + D) + (R - I) tau: the (R - I) tau residual belongs to G1 so that "
        "the split is exact (the paper's eq. (3) drops it). The algebraic loop (I + R diag(theta_hat)) tau = v - G1_hat "
        "is solved exactly each step.",
        f"**theta_min safeguard.** The FMUs' default is theta_min = {fmt(usde.get('theta_min_x', 0.0))} on every axis "
        "(J_hat <= 1 kg.m2), not the paper's -5, which lets theta_hat pass -1 (a negative or infinite inverse inertia). "
        "The paper-literal set (theta_min = -5) runs as its own scenarios for Gamma = 5, 15 and 25; see the findings.",
        f"**USDE.** Filter constant k = {fmt(usde.get('k', 0.01))} s; filters discretised exactly for the 1 ms step "
        "(tau and G2_hat held over the step; x2 with the first-order-hold update; see fmu_src/control/usde.py); "
        "x2_f(0) = x2(0) (the paper's x2_f(0) = 0 is the same here, since Omega(0) = 0).",
        f"**ESO.** Second-order linear ESO (43) per axis, omega0 = {fmt(eso.get('omega0', 100.0))} rad/s, discretised "
        "exactly for inputs held over the step; x2hat(0) = x2(0) (no peaking from a wrong initial state).",
        f"**RBFNN.** L = 9 nodes, all centres delta = [0, 0], width b = {fmt(rbf.get('b_rbf', 70.0))}, "
        "zeta_j = exp(-||Phi - delta||^2 / (2 b^2)) with Phi_i = [tau_i of the previous step, x2_i] (the paper prints "
        "the norm unsquared). The paper gives no weight law; we use w_i' = Gamma_w (zeta e_Omega_i - sigma_w w_i) "
        f"(sigma-modification) with Gamma_w = {fmt(rbf.get('Gamma_w', 10.0))} and sigma_w = {fmt(rbf.get('sigma_w', 0.01))}, "
        "forward Euler.",
        "**Comparators.** Adaptive only [35]: G1_hat = 0, same adaptive law and projection. USDE only [18], ESO [36], "
        "RBFNN [37]: theta_hat = 0 and one lumped estimate of Dw = G1 + G2 (so their G1_hat columns are compared with "
        "G1 + G2). All five share the backstepping law (25), (29) with k_Theta = 5, k_Omega = 10.",
        "**Metrics.** e = Theta - Theta_d (plant attitude minus reference at t_k). RMSE = sqrt(mean(e^2)); "
        "IAE = sum |e_k| h and ITAE = sum t_k |e_k| h [rad.s, rad.s^2] (left Riemann sums, h = 1 ms); control effort = "
        "sum tau_k^2 h [N^2.m^2.s]; peak = max |tau|; total variation TV = sum |tau_{k+1} - tau_k| [N.m] (chattering). "
        "Windows hold the samples t_k in [a, b); the last holds t = 80 s; 'all' is the whole run.",
        "**Sampled-data semantics.** A controller FMU's fmi2DoStep(t_k, h) reads the inputs at t_k, computes tau_k, "
        "publishes it and advances its estimator; the plant holds tau_k over [t_k, t_k + h] (RK4). Gauss-Seidel steps "
        "controller, plant, reference (no loop delay); Jacobi steps every FMU on the previous exchange (one step of "
        "delay, as OSP libcosim). Row k of a record: plant and reference at t_k, and the torque held over [t_k, t_k + h].",
    ]


def main_table(tables: dict) -> str:
    rows = []
    for r in tables["comparison"]:
        p = r.get("paper") or {}
        d = r.get("sigma_e_deg") or {}
        rad = r.get("sigma_e_rad") or {}
        rows.append([r["paper_table"] or r["label"], *[p.get(a) for a in AXES], *[d.get(a) for a in AXES],
                     *[rad.get(a) for a in AXES]])
    return table(["method (paper's row)", "paper roll", "paper pitch", "paper yaw", "ours sigma_e roll [deg]", "pitch [deg]",
                  "yaw [deg]", "ours sigma_e roll [rad]", "pitch [rad]", "yaw [rad]"], rows)


def window_tables(tables: dict, names: list[str]) -> list[str]:
    runs = tables["runs"]
    out = []
    for w in WINDOW_NAMES:
        rows_a, rows_b, rows_c = [], [], []
        for n in names:
            r = runs[n]
            tr = r.get("tracking", {}).get(w)
            ef = r.get("effort", {}).get(w)
            if not tr:
                continue
            rows_a.append([r["label"], *[tr[a]["sigma_e_deg"] for a in AXES], *[tr[a]["sigma_e_rad"] for a in AXES],
                           *[tr[a]["rmse_deg"] for a in AXES]])
            rows_b.append([r["label"], *[tr[a]["iae"] for a in AXES], *[tr[a]["itae"] for a in AXES],
                           *[tr[a]["max_abs_deg"] for a in AXES]])
            if ef:
                rows_c.append([r["label"], *[ef[f"tau_{v}"]["effort"] for v in VEC], *[ef[f"tau_{v}"]["peak"] for v in VEC],
                               *[ef[f"tau_{v}"]["tv"] for v in VEC]])
        out.append(f"### Window {WINDOW_TITLES[w]}")
        out.append(table(["controller", "sigma_e roll [deg]", "pitch", "yaw", "sigma_e roll [rad]", "pitch", "yaw",
                          "RMSE roll [deg]", "pitch", "yaw"], rows_a))
        out.append(table(["controller", "IAE roll [rad.s]", "pitch", "yaw", "ITAE roll [rad.s2]", "pitch", "yaw",
                          "max abs e roll [deg]", "pitch", "yaw"], rows_b))
        out.append(table(["controller", "effort tau_x [N2.m2.s]", "tau_y", "tau_z", "peak tau_x [N.m]", "tau_y", "tau_z",
                          "TV tau_x [N.m]", "tau_y", "tau_z"], rows_c))
    return out


def findings(tables: dict) -> list[str]:
    """The findings, each a Markdown paragraph or list, from the numbers alone."""
    runs = tables["runs"]
    comp = [r for r in tables["comparison"] if r.get("sigma_e_deg")]
    names = {r["scenario"]: runs[r["scenario"]]["label"] for r in tables["comparison"]}
    out: list[str] = []
    main = "paper"

    # 1. Ranking over the whole run vs the paper's.
    if comp:
        lines = ["**Ranking by sigma_e over the whole run (lower is better), per axis.**", ""]
        agree_first = 0
        same_order = 0
        for a in AXES:
            ours = {r["scenario"]: r["sigma_e_deg"][a] for r in comp}
            theirs = {r["scenario"]: r["paper"][a] for r in comp if r.get("paper")}
            ro, rp = _ranking(ours), _ranking(theirs)
            same_order += ro == rp
            agree_first += bool(ro and rp and ro[0] == rp[0])
            lines.append(f"- {a}: paper: {' < '.join(names[n] for n in rp)}; ours: {' < '.join(names[n] for n in ro)}.")
        main_best = sum(1 for a in AXES if _ranking({r['scenario']: r['sigma_e_deg'][a] for r in comp})[0] == main)
        paper_best = sum(1 for a in AXES if _ranking({r['scenario']: r['paper'][a] for r in comp if r.get('paper')})[0] == main)
        lines.append("")
        lines.append(f"The paper's method is best on {paper_best} of 3 axes in the paper's tables and on {main_best} of 3 in "
                     f"ours; the best method agrees on {agree_first} of 3 axes and the whole order on {same_order} of 3.")
        differs = []
        for a in AXES:
            by_sig = _ranking({r["scenario"]: r["sigma_e_deg"][a] for r in comp})
            by_rmse = _ranking({r["scenario"]: _sig(runs[r["scenario"]], "all", a, "rmse_deg") for r in comp})
            if by_sig != by_rmse:
                differs.append(f"{a}: {' < '.join(names[n] for n in by_rmse)}")
        if differs:
            lines.append("Eq. (41) measures the spread of |e|, not its size (an error that stays constant has sigma_e = 0); "
                         "ranked by RMSE over the whole run instead, the order changes on " + "; ".join(differs) + ".")
        ratios = [r["sigma_e_deg"][a] / r["paper"][a] for r in comp if r.get("paper") for a in ("roll", "pitch")]
        if ratios:
            lo, hi = min(ratios), max(ratios)
            unit = ("so the paper's values are degrees, as DESIGN suspected (in rad they would be about 57 times ours)"
                    if 0.5 < lo and hi < 2.0 else "which does not settle the paper's unit")
            lines.append(f"On roll and pitch our sigma_e in degrees is {fmt(lo, 3)} to {fmt(hi, 3)} times the paper's "
                         f"printed value, {unit}.")
        out.append("\n".join(lines))

        # 2. Why: the initial transient dominates.
        shares = []
        for r in comp:
            run = runs[r["scenario"]]
            s = run.get("samples", {})
            tr = run["tracking"]
            for a in ("roll", "pitch"):
                if "0-2" in tr and "all" in tr and s.get("0-2") and s.get("all"):
                    shares.append(s["0-2"] * tr["0-2"][a]["rmse_rad"] ** 2 / (s["all"] * tr["all"][a]["rmse_rad"] ** 2))
        spread = {a: (min(r["sigma_e_deg"][a] for r in comp), max(r["sigma_e_deg"][a] for r in comp)) for a in AXES}
        steady = {w: {r["scenario"]: max(_sig(runs[r["scenario"]], w, a, "rmse_deg") or 0.0 for a in AXES) for r in comp}
                  for w in ("2-40", "42-80")}
        e0 = _sig(runs[main], "0-2", "roll", "max_abs_deg")
        y0 = _sig(runs[main], "0-2", "yaw", "max_abs_deg")
        if shares:
            txt = (f"**Why the whole-run numbers barely separate the methods.** The first 2 s hold {_pct(min(shares))} to "
                   f"{_pct(max(shares))} of the squared roll and pitch error of the whole run for every controller: "
                   f"sigma_e over 0-80 s mostly measures how the initial error of {fmt(e0, 3)} deg decays, which the "
                   "backstepping gains k_Theta and k_Omega (shared by all five) set, not the estimator. ")
            rel = max((hi - lo) / lo for lo, hi in (spread["roll"], spread["pitch"]))
            txt += (f"Across the five controllers whole-run sigma_e differs by at most {_pct(rel)} on roll and pitch, "
                    "while in the steady windows the worst-axis RMSE spans ")
            for w in ("2-40", "42-80"):
                v = steady[w]
                txt += f"{fmt(min(v.values()), 3)} to {fmt(max(v.values()), 3)} deg ({w} s){'; ' if w == '2-40' else '. '}"
            best = _ranking({r["scenario"]: r["sigma_e_deg"]["roll"] for r in comp})[0]
            s02 = {r["scenario"]: _sig(runs[r["scenario"]], "0-2", "roll") for r in comp}
            if s02[best] == min(s02.values()):
                txt += (f"The smallest whole-run roll sigma_e ({names[best]}) goes with the smallest over 0-2 s "
                        f"({fmt(s02[best], 4)} deg against {fmt(min(v for k, v in s02.items() if k != best), 4)} deg for the "
                        "next), i.e. with the shape of the initial transient. ")
            txt += (f"Yaw starts only {fmt(y0, 3)} deg from its reference, so on yaw the whole-run numbers do reflect the "
                    "estimators, and the yaw ranking is the informative one.")
            out.append(txt)

        # 3. Steady windows: disturbance rejection.
        for w in ("2-40", "42-80"):
            v = steady[w]
            order = sorted(v, key=v.get)
            out.append(f"**Steady window {w} s (worst axis RMSE).** " + ", ".join(
                f"{names[n]} {fmt(v[n], 3)} deg" for n in order) + ".")
        if "paper_adaptive" in steady["2-40"] and main in steady["2-40"]:
            r1 = steady["2-40"]["paper_adaptive"] / max(steady["2-40"][main], 1e-300)
            r2 = steady["42-80"]["paper_adaptive"] / max(steady["42-80"][main], 1e-300)
            verdict = ("it cannot reject the disturbance D(t)" if min(r1, r2) >= 10.0 else
                       "less than the tenfold gap DESIGN expects")
            out.append(f"**Disturbance rejection.** Adaptive-only has no disturbance estimate: its steady RMSE is "
                       f"{fmt(r1, 3)} times (2-40 s) and {fmt(r2, 3)} times (42-80 s) that of adaptive + USDE; {verdict}. "
                       "The adaptive law alone only rescales the control effectiveness; the sinusoidal D(t) is left to "
                       "the feedback gains.")
        usde = runs.get("paper_usde", {})
        cand = [n for n in ("paper", "paper_gamma5", "paper_gamma15", "paper_theta_exact") if runs.get(n, {}).get("completed")]
        if usde.get("completed") and cand:
            rows, errs = [], []
            for n in cand:
                r = runs[n]
                th = r["estimation"].get("2-40", {}).get("theta_hat_end", {})
                meas = [(_sig(r, "2-40", a, "rmse_deg") or 0.0) / (_sig(usde, "2-40", a, "rmse_deg") or 1e-300) for a in AXES]
                pred = [1.0 + th.get(v, 0.0) for v in VEC]
                errs += [m / p for m, p in zip(meas, pred, strict=True)]
                rows.append([r["label"], *[th.get(v) for v in VEC], *pred, *meas])
            worse = [n for n in cand if max((_sig(runs[n], "2-40", a, "rmse_deg") or 0.0) for a in AXES) >
                     max((_sig(usde, "2-40", a, "rmse_deg") or 0.0) for a in AXES)]
            txt = ("**Why USDE only tracks better than the paper's method in the steady windows.** " if main in worse else
                   "**Adaptive + USDE against USDE only in the steady windows.** ")
            txt += ("Per axis, with the USDE in the loop the acceleration left uncompensated is about "
                    "k s/(k s + b/b_hat) times the lumped term, i.e. roughly k (b_hat/b) times its rate of change: the "
                    "residual error scales with the assumed control effectiveness b_hat = 1 + theta_hat. USDE only assumes "
                    "b_hat = 1; the adaptive-USDE controller assumes 1 + theta_hat, so the ratio of their steady errors "
                    "should be about 1 + theta_hat. Measured over 2-40 s (theta_hat at 40 s; "
                    "ratio = RMSE of the run / RMSE of USDE only, per axis):\n\n")
            txt += table(["run", "theta_hat_x", "theta_hat_y", "theta_hat_z", "predicted ratio x", "y", "z",
                          "measured ratio roll", "pitch", "yaw"], rows)
            lo, hi = min(errs), max(errs)
            txt += (f"\n\nMeasured over predicted ratio: {fmt(lo, 3)} to {fmt(hi, 3)}. ")
            if 0.67 < lo and hi < 1.5:
                txt += ("The scaling holds: the adaptive law makes the USDE's job harder in proportion to how much control "
                        "effectiveness it attributes to the plant, and a perfectly identified inertia (theta_hat = theta, "
                        "the last row if present) is worse still. USDE only, by assuming b_hat = 1, below the true 1/J, "
                        "runs its estimation loop at a gain b/b_hat > 1; that gain costs delay margin (see the "
                        "one-step-delay finding). The paper's claim that identifying theta relieves the USDE is not borne "
                        "out in this scenario.")
            else:
                txt += ("The scaling holds only roughly here; other effects (the coupling through R, the filters' initial "
                        "states) matter.")
            out.append(txt)

        # 4. Inertia switch.
        sw = {r["scenario"]: max(_sig(runs[r["scenario"]], "40-42", a, "max_abs_deg") or 0.0 for a in AXES) for r in comp}
        order = sorted(sw, key=sw.get)
        pre = {r["scenario"]: max(_sig(runs[r["scenario"]], "2-40", a, "max_abs_deg") or 0.0 for a in AXES) for r in comp}
        out.append("**The inertia switch at 40 s (largest |e| over 40-42 s, any axis; in brackets its ratio to the largest "
                   "|e| over 2-40 s).** " + ", ".join(
                       f"{names[n]} {fmt(sw[n], 3)} deg ({fmt(sw[n] / max(pre[n], 1e-300), 3)})" for n in order) +
                   ". A ratio near or below 1 means the switch is no larger than what the controller lets through anyway; "
                   "the paper's remark that the yaw error 'fluctuates a bit' at the switch is about this window.")

        # 5. Chattering.
        tv = {w: {r["scenario"]: runs[r["scenario"]]["effort"][w]["total"]["tv"] for r in comp
                  if w in runs[r["scenario"]].get("effort", {})} for w in ("0-2", "2-40", "42-80")}
        if tv["2-40"]:
            v = tv["2-40"]
            spread = (max(v.values()) - min(v.values())) / min(v.values())
            txt = "**Chattering (total variation TV of the torque, all axes).** "
            if spread < 0.05:
                txt += (f"In the steady windows no controller chatters: over 2-40 s the TV of every controller is within "
                        f"{_pct(spread)} of {fmt(min(v.values()), 4)} N.m, the variation of the smooth torque that follows "
                        "the reference and cancels D(t). ")
            else:
                order = sorted(v, key=v.get)
                txt += "Over 2-40 s: " + ", ".join(f"{names[n]} {fmt(v[n], 3)} N.m" for n in order) + ". "
            v = tv["0-2"]
            order = sorted(v, key=v.get)
            txt += ("The transient is where they differ (TV over 0-2 s): " +
                    ", ".join(f"{names[n]} {fmt(v[n], 3)} N.m" for n in order) +
                    ". The lumped estimators start from theta_hat = 0, so their first torque is the full backstepping command "
                    "(peak |tau| in the 0-2 s table), while the adaptive controllers divide it by 1 + theta_hat(0).")
            out.append(txt)

    # 6. Gamma study.
    gam = [n for n in tables.get("gamma_runs", []) if runs.get(n, {}).get("completed")]
    if gam:
        rows = []
        for n in gam:
            r = runs[n]
            e40 = r["estimation"].get("2-40", {})
            e80 = r["estimation"].get("42-80", {})
            rows.append([fmt(r["parameters"]["Gamma"]), *[e40.get("theta_hat_end", {}).get(v) for v in VEC],
                         *[e80.get("theta_hat_end", {}).get(v) for v in VEC],
                         r["effort"].get("all", {}).get("total", {}).get("tv"),
                         r["effort"].get("2-40", {}).get("total", {}).get("tv")])
        t40 = runs[gam[0]]["estimation"].get("2-40", {}).get("theta_true_end", {})
        t80 = runs[gam[0]]["estimation"].get("42-80", {}).get("theta_true_end", {})
        rows.append(["truth", *[t40.get(v) for v in VEC], *[t80.get(v) for v in VEC], "", ""])
        conv = []
        for n in gam:
            r = runs[n]
            for w in ("2-40", "42-80"):
                est = r["estimation"].get(w, {})
                for v in VEC:
                    th, tt = est.get("theta_hat_end", {}).get(v), est.get("theta_true_end", {}).get(v)
                    if th is not None and tt:
                        conv.append(abs(th - tt) / abs(tt))
        txt = ("**Does theta_hat converge to 1/J - 1?** End values of theta_hat at 40 s (end of 2-40 s) and 80 s, "
               "against the truth, and the torque's total variation:\n\n" + table(
                   ["Gamma", "theta_x at 40 s", "theta_y", "theta_z", "theta_x at 80 s", "theta_y", "theta_z",
                    "TV 0-80 s [N.m]", "TV 2-40 s [N.m]"], rows) + "\n\n")
        if conv:
            worst = max(conv)
            if worst > 0.2:
                txt += (f"It does not: the relative error of theta_hat at those instants reaches {_pct(worst)} "
                        f"(smallest {_pct(min(conv))}). ")
            else:
                txt += f"It does: every end value is within {_pct(worst)} of the truth. "
        chk = runs.get(main, {}).get("events", {}).get("G1_hat_rmse", {}).get("2-40")
        if chk:
            a = max(chk["vs_G1_plus_G2_mismatch"].values())
            b = min(chk["vs_G1"].values())
            if a < b:
                txt += (f"The USDE absorbs the mismatch first: over 2-40 s G1_hat follows G1 + R diag(theta - theta_hat) tau "
                        f"(RMSE at most {fmt(a, 3)} rad/s2 per axis) far more closely than the G1 it is meant to estimate "
                        f"(RMSE at least {fmt(b, 3)} rad/s2). With the mismatch compensated, e_Omega is small, and the "
                        "adaptive law, driven by sigma = phi^T e_Omega, has almost nothing left to learn from: theta_hat "
                        "stops wherever the transient left it. The paper's text and Figs. 5-7 say the estimates approach "
                        "the real values; ours do not.")
            else:
                txt += (f"G1_hat's RMSE against G1 + R diag(theta - theta_hat) tau ({fmt(a, 3)}) is not below its RMSE "
                        f"against G1 ({fmt(b, 3)}): the absorption explanation is not supported here.")
        for col, w in ((-2, "0-80 s"), (-1, "2-40 s")):
            tvs = [r[col] for r in rows[:-1]]
            if len(tvs) >= 2 and all(isinstance(x, float) for x in tvs):
                spread = (max(tvs) - min(tvs)) / min(tvs)
                rising = all(tvs[i] < tvs[i + 1] for i in range(len(tvs) - 1))
                how = (f"is the same for every Gamma (within {fmt(100.0 * spread, 2)} %)" if spread < 0.01 else
                       f"grows with Gamma, by {_pct(spread)} from the smallest to the largest" if rising else
                       "does not grow monotonically with Gamma")
                txt += f" The torque's total variation over {w} {how} (" + ", ".join(fmt(x, 4) for x in tvs) + " N.m)."
        txt += (" The paper's remark that a larger Gamma chatters more concerns the transient at most: in the steady "
                "windows theta_hat no longer moves, whatever Gamma.")
        out.append(txt)

    # 7. Paper-literal parameters.
    lit = [n for n in tables.get("literal_runs", []) if n in runs]
    if lit:
        items = []
        for n in lit:
            r = runs[n]
            ev = r.get("events", {})
            below = {v: t for v, t in (ev.get("theta_hat_below_minus1") or {}).items() if t is not None}
            gamma = fmt(r.get("parameters", {}).get("Gamma"))
            if "crash" in r:
                items.append(f"- Gamma = {gamma}: the run crashed ({r['crash']}).")
                continue
            s = f"- Gamma = {gamma}: {_outcome(r)}"
            if below:
                first = min(below, key=below.get)
                s += f"; theta_hat_{first} first reached -1 at t = {fmt(below[first])} s"
            else:
                mins = ev.get("theta_hat_min", {})
                s += "; theta_hat stayed above -1" + (f" (lowest {fmt(min(mins.values()), 3)})" if mins else "")
            if not r.get("completed"):
                s += f"; peak |tau| {fmt(max(ev.get('tau_peak', {0: 0.0}).values()), 3)} N.m. FMU log: `{_log_message(r)}`"
            else:
                s += f"; whole-run sigma_e roll {fmt(_sig(r, 'all', 'roll'), 4)} deg, steady RMSE (2-40 s, worst axis) " \
                     f"{fmt(max(_sig(r, '2-40', a, 'rmse_deg') or 0.0 for a in AXES), 3)} deg"
                twin = next((g for g in tables.get("gamma_runs", []) if runs.get(g, {}).get("completed") and
                             runs[g]["parameters"].get("Gamma") == r["parameters"].get("Gamma")), None)
                mins = ev.get("theta_hat_min", {})
                if twin and mins and min(mins.values()) > 0.0:
                    same = all(_sig(r, "all", a, "rmse_rad") == _sig(runs[twin], "all", a, "rmse_rad") for a in AXES)
                    s += (f"; theta_hat never went below 0, so theta_min = -5 never acted and the run is "
                          f"{'identical to' if same else 'not identical to'} the safeguarded one (`{twin}`)")
            items.append(s + ".")
        stopped = [n for n in lit if not runs[n].get("completed")]
        lead = ("**The paper-literal parameters (theta_min = -5).** With theta_min below -1 nothing keeps theta_hat "
                "from a zero or negative estimate of the inverse inertia 1 + theta = 1/J. ")
        if stopped:
            lead += ("Once theta_hat passes -1 the control law assumes the wrong sign of the control effectiveness, the "
                     "torque grows without bound and the attitude runs away until an FMU refuses to go on. The FMU log "
                     "below names which one: the matrix I + R diag(theta_hat) of the algebraic loop is exactly singular "
                     "only on a thin set of theta_hat, which the discrete update can step over, so the controller's "
                     "singularity check need not be the one that fires. This is why the FMUs' default is theta_min = 0.")
        else:
            lead += "In these runs none stopped."
        out.append(lead + "\n\n" + "\n".join(items))

    # 8. RBF network.
    rb = runs.get("paper_rbfnn", {})
    ev = rb.get("events", {}).get("rbf")
    if ev:
        p = rb.get("parameters", {})
        zmin = ev["zeta_min"].get("all")
        zmin2 = ev["zeta_min"].get("2-40")
        txt = "**The RBF network is one basis function.** "
        if ev["centres_all_equal"]:
            txt += ("All nine centres are the same (delta = [0, 0]) with the same width, so the nine basis functions "
                    "are identical, start with identical (zero) weights and receive identical updates: the network is "
                    f"one basis function with a {9}-fold adaptation rate. ")
        else:
            txt += "The centres in this run differ, so the nine basis functions are distinct. "
        if zmin is not None:
            txt += (f"With width b = {fmt(ev['b_rbf'])} and the torques and rates met here, zeta stays between "
                    f"{fmt(zmin, 6)} and 1 over the whole run ({fmt(zmin2, 6)} to 1 over 2-40 s): the estimate "
                    f"Dw_hat = sum(w) zeta is almost sum(w), which the weight law integrates from e_Omega with gain about "
                    f"L Gamma_w = {fmt(9 * p.get('Gamma_w', 10.0))} 1/s and leakage sigma_w = {fmt(p.get('sigma_w', 0.01))}. "
                    "It is effectively an integral action on e_Omega, not a function approximator.")
        out.append(txt)

    # 9. One step of delay.
    dc = tables.get("delay_check", {})
    jac = [e["scenario"] for e in tables["study"] if e["group"] == "jacobi"]
    if jac:
        rows = []
        for n in jac:
            r = runs[n]
            gs = {"jacobi_adaptive_usde": "paper", "jacobi_adaptive": "paper_adaptive", "jacobi_usde": "paper_usde",
                  "jacobi_eso": "paper_eso", "jacobi_rbfnn": "paper_rbfnn"}.get(n)
            rows.append([r["label"], _outcome(r),
                         max((_sig(r, "2-40", a, "rmse_deg") or 0.0) for a in AXES) if r.get("completed") else None,
                         max((_sig(runs[gs], "2-40", a, "rmse_deg") or 0.0) for a in AXES) if gs in runs else None,
                         max((_sig(r, "42-80", a, "rmse_deg") or 0.0) for a in AXES) if r.get("completed") else None,
                         max((_sig(runs[gs], "42-80", a, "rmse_deg") or 0.0) for a in AXES) if gs in runs else None])
        rel = [abs(r[2] / r[3] - 1.0) for r in rows if r[2] and r[3]] + [abs(r[4] / r[5] - 1.0) for r in rows if r[4] and r[5]]
        done = sum(1 for n in jac if runs[n].get("completed"))
        txt = (f"**One step of loop delay (Jacobi master, every default).** {done} of {len(jac)} controllers complete "
               "the paper scenario under Jacobi" + (f"; their steady RMSE is within {_pct(max(rel))} of Gauss-Seidel's"
                                                    if rel else "") + ".\n\n" + table(
            ["controller", "outcome", "RMSE 2-40 s worst axis, Jacobi [deg]", "Gauss-Seidel", "RMSE 42-80 s, Jacobi [deg]",
             "Gauss-Seidel"], rows))
        out.append(txt)
    lin = dc.get("linear")
    m05, jm05 = runs.get("theta_min_m05"), runs.get("jacobi_theta_min_m05")
    if lin and m05 and jm05:
        ce = lin["crossover_estimate"]
        est = ce["theta_min = -0.5"]
        est0 = ce["USDE only (theta_hat = 0)"]
        crit = lin["critical_theta_hat"]
        cr = lin["critical_ratio_roll_pitch"]
        scan = dc.get("scan", [])
        ev = m05.get("events", {}).get("theta_hat_at_min", {})
        reached = min((t for t in ev.values() if t is not None), default=None)
        txt = ("**Why theta_min = -0.5 diverges with one step of delay.** With the USDE the rate loop has loop gain about "
               "(b/b_hat - 1)/(k s + 1), where b/b_hat = (1 + theta)/(1 + theta_hat) is the ratio of true to assumed "
               "control effectiveness. ")
        if reached is not None:
            txt += f"The initial transient drives theta_hat to theta_min (in the Gauss-Seidel run at t = {fmt(reached, 3)} s). "
        txt += (f"With theta_min = -0.5 the ratio on roll and pitch is {fmt(lin['b_true_before_switch']['x'], 3)}/0.5 = "
                f"{fmt(est['rho'], 3)}: the loop crosses over near {fmt(est['crossover_rad_s'], 3)} rad/s, where the "
                f"filter lag takes {fmt(est['lag_phase_deg'], 3)} deg, one step of delay {fmt(est['delay_phase_deg'], 3)} deg "
                f"and the hold {fmt(est['hold_phase_deg'], 3)} deg: a margin of {fmt(est['margin_with_delay_deg'], 3)} deg "
                f"with the delay and {fmt(est['margin_without_delay_deg'], 3)} deg without. USDE only and theta_min = 0 "
                f"(ratio {fmt(est0['rho'], 3)}) cross over near {fmt(est0['crossover_rad_s'], 3)} rad/s with a margin of "
                f"{fmt(est0['margin_with_delay_deg'], 3)} deg even with the delay. ")
        txt += (f"The exact discrete-time linearisation of the in-process cores (Jacobian of one closed-loop step at rest, "
                f"theta_hat frozen) puts the stability limit at theta_hat = {fmt(crit.get('jacobi'), 3)} with one step of "
                f"delay (ratio {fmt(cr.get('jacobi'), 3)}) and at theta_hat = {fmt(crit.get('gauss-seidel'), 3)} without "
                f"(ratio {fmt(cr.get('gauss-seidel'), 3)}). ")
        consistent = (not jm05.get("completed") and m05.get("completed") and runs.get("jacobi_adaptive_usde", {}).get("completed")
                      and crit.get("jacobi") is not None and -0.5 < crit["jacobi"] < 0.0
                      and crit.get("gauss-seidel") is not None and crit["gauss-seidel"] < -0.5)
        txt += (f"Measured: under Gauss-Seidel theta_min = -0.5 {_outcome(m05)}; under Jacobi it {_outcome(jm05)}"
                f"{(' (FMU log: `' + _log_message(jm05) + '`)') if not jm05.get('completed') else ''}; the default "
                f"under Jacobi {_outcome(runs.get('jacobi_adaptive_usde', {}))}. ")
        txt += ("The measurements agree with the explanation." if consistent else
                "The measurements do not all agree with this explanation; see the table below.")
        if scan:
            srows = [["Jacobi" if s["delay_steps"] else "Gauss-Seidel", s["theta_min"], s["outcome"],
                      s["time_s"] if s["outcome"] != "stable" else None, s["theta_hat_reached_min_at_s"], s["reason"]]
                     for s in scan]

            def limit(s: dict) -> float:
                v = crit.get("jacobi" if s["delay_steps"] else "gauss-seidel")
                return -math.inf if v is None else v

            bad = [s for s in scan if (s["outcome"] == "stable") != (s["theta_min"] > limit(s))]
            txt += ("\n\nIn-process theta_min scan of the nonlinear loop (paper scenario, first "
                    f"{fmt(scan[0]['horizon_s'])} s; diverged = the plant or the controller stopped, as an FMU would, "
                    "or |tau| > 1e6 N.m):\n\n" +
                    table(["master", "theta_min", "outcome", "diverged at [s]", "theta_hat reached theta_min at [s]", "reason"],
                          srows))
            txt += ("\n\nEvery scanned value falls on the side of the linearised limit that its outcome says." if not bad else
                    f"\n\n{len(bad)} scanned value(s) fall on the other side of the linearised limit than their outcome "
                    "(close to the limit the growth is slow and theta_hat leaves theta_min before the loop diverges).")
        out.append(txt)

    # 10. Cost.
    costs = tables.get("costs", {}).get("controllers", {})
    if costs:
        rows = [[m, c["step_us"], c["estimator_us"]] for m, c in costs.items()]
        u, e, n = (costs.get(m, {}).get("estimator_us") for m in ("USDEController", "ESOController", "RBFNNController"))
        txt = (f"**Compute cost per step** ({tables['costs']['source']}):\n\n" +
               table(["controller", "whole control step [us]", "estimator alone [us]"], rows) + "\n\n")
        if None not in (u, e, n):
            claim = ("holds" if u < e and u < n else "holds against RBFNN but not ESO" if u < n else
                     "holds against ESO but not RBFNN" if u < e else "does not hold")
            txt += (f"The paper's claim that the USDE is cheaper than ESO and RBFNN {claim} here: estimator alone "
                    f"{fmt(u, 3)} us (USDE) vs {fmt(e, 3)} us (ESO) and {fmt(n, 3)} us (RBFNN). These are pure-Python "
                    "timings; the ordering follows the number of operations (first-order filters; a 2x2 exact update per "
                    "axis; nine exponentials and nine weights per axis). ")
            a = costs.get("AdaptiveUSDEController", {}).get("estimator_us")
            if a is not None:
                txt += (f"The paper's own estimator (USDE plus the adaptive law) costs {fmt(a, 3)} us, "
                        f"{'more' if a > e else 'less'} than the ESO. ")
            per_step = [r["wall_time_s"] / r["rows"] * 1e6 for r in (runs.get(x["scenario"], {}) for x in tables["comparison"])
                        if r.get("completed") and r.get("rows")]
            if per_step:
                txt += (f"In the co-simulation a whole step of the three FMUs took {fmt(min(per_step), 3)} to "
                        f"{fmt(max(per_step), 3)} us of wall time (on a shared machine): the estimator is a small part of it.")
        out.append(txt)
    return out


def sweeps_section(tables: dict, out_dir: Path) -> list[str]:
    sw = tables.get("sweeps") or []
    if not sw:
        return [f"No sweep results were found (no results/sweeps/*/summary.md). To produce them: `{SWEEP_HINT}`, then "
                "run `quadcosim reproduce` again (or pass `--sweeps DIR ...`)."]
    out = []
    for s in sw:
        d = Path(s["dir"])
        text = Path(s["summary_md"]).read_text(encoding="utf-8")
        text = re.sub(r"^(#{1,4}) ", lambda m: "#" * min(len(m.group(1)) + 2, 6) + " ", text, flags=re.M)

        def relink(m: re.Match, d: Path = d) -> str:
            target = m.group(2)
            if re.match(r"^[a-z]+:", target) or target.startswith("/"):
                return m.group(0)
            return f"{m.group(1)}({os.path.relpath(d / target, out_dir)})"

        text = re.sub(r"(!?\[[^\]]*\])\(([^)]+)\)", relink, text)
        out.append(f"### Sweep {d.name} (`{d}`)\n\n{text.strip()}")
    return out


def markdown(tables: dict, figs: dict[str, dict], out_dir: Path) -> str:
    runs = tables["runs"]
    comp_names = [r["scenario"] for r in tables["comparison"]]
    parts = ["# Reproduction study: adaptive control with a USDE for quadrotor attitude",
             f"Generated by `quadcosim reproduce` from {len(runs)} co-simulation runs of the FMUs "
             f"(wall time {fmt(tables.get('wall_time_s'), 3)} s). Every number below is in `tables.json`; the time series "
             "are in `runs/<scenario>/timeseries.csv`.",
             "## Assumptions and interpretations",
             "\n".join(f"- {a}" for a in assumptions(tables)),
             "## Main table: the paper's Tables 2 and 3 beside ours",
             "The paper's values as printed (labelled \"RMSE (rad)\"; eq. (41)'s sigma_e, apparently in degrees) and our "
             "sigma_e per eq. (41) over the whole run (0-80 s), in degrees and radians. Paper scenario, every FMU "
             "parameter at its default, Gauss-Seidel, reference 0.2 sin(0.5 t) rad assumed.",
             main_table(tables)]
    surprises = [n for n, r in runs.items() if r.get("surprise") or "crash" in r]
    if surprises:
        parts.append("**Unexpected outcomes:** " +
                     "; ".join(f"{runs[n]['label']} ({n}): {_outcome(runs[n])}" for n in surprises) + ".")
    parts.append("## Findings")
    parts.extend(findings(tables))
    parts.append("## Tables per window (paper scenario, defaults)")
    parts.extend(window_tables(tables, comp_names))
    parts.append("## Sweeps")
    parts.extend(sweeps_section(tables, out_dir))
    parts.append("## Figures")
    for key, f in figs.items():
        parts.append(f"![{key}]({f['file']})\n\n*{f['caption']}*")
    parts.append("## Runs")
    rows = []
    for n, r in runs.items():
        ov = ", ".join(f"{k} = {fmt(v)}" for k, v in r.get("overrides", {}).items()) or "defaults"
        rows.append([f"`{n}`", r["label"], r["controller"], r["algorithm"], ov, _outcome(r), r.get("rows"),
                     r.get("wall_time_s")])
    parts.append(table(["scenario", "what", "controller FMU", "master", "parameters", "outcome", "steps", "wall [s]"], rows))
    logs = [(n, r["fmu_log_errors"]) for n, r in runs.items() if r.get("fmu_log_errors")]
    if logs:
        parts.append("FMU error messages of the runs that stopped:\n\n" + "\n".join(
            f"- `{n}`: " + " | ".join(f"`{m}`" for m in msgs) for n, msgs in logs))
    return "\n\n".join(parts) + "\n"


# -- Markdown to HTML (the subset the report uses) -------------------------------------------------------------

def _inline(text: str) -> str:
    parts = re.split(r"(`[^`]*`)", text)
    out = []
    for p in parts:
        if p.startswith("`") and p.endswith("`") and len(p) >= 2:
            out.append(f"<code>{html.escape(p[1:-1])}</code>")
        else:
            s = html.escape(p, quote=False)
            s = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", s)
            s = re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<em>\1</em>", s)
            s = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', s)
            out.append(s)
    return "".join(out)


def _img(alt: str, src: str, base: Path) -> str:
    p = base / src
    if p.is_file():
        data = base64.b64encode(p.read_bytes()).decode()
        return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'
    return f'<img alt="{html.escape(alt)}" src="{html.escape(src)}">'


def to_html(md: str, base: Path, title: str = "Reproduction study") -> str:
    """HTML of the Markdown subset used here, images inlined as base64 PNG."""
    lines = md.split("\n")
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
            continue
        if line.startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            out.append("<pre>" + html.escape("\n".join(lines[i + 1:j])) + "</pre>")
            i = j + 1
            continue
        m = re.match(r"^(#{1,6}) (.*)$", line)
        if m:
            n = len(m.group(1))
            out.append(f"<h{n}>{_inline(m.group(2))}</h{n}>")
            i += 1
            continue
        m = re.match(r"^!\[([^\]]*)\]\(([^)]+)\)\s*$", line)
        if m:
            out.append(f"<figure>{_img(m.group(1), m.group(2), base)}</figure>")
            i += 1
            continue
        if line.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                row = lines[i].strip()[1:]
                row = row[:-1] if row.endswith("|") and not row.endswith("\\|") else row
                cells = re.split(r"(?<!\\)\|", row)
                rows.append([c.strip().replace("\\|", "|") for c in cells])
                i += 1
            head, body = rows[0], [r for r in rows[1:] if not all(re.fullmatch(r":?-+:?", c) for c in r)]
            out.append("<table><thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr></thead><tbody>" +
                       "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body) +
                       "</tbody></table>")
            continue
        if re.match(r"^\s*[-*] ", line):
            items = []
            while i < len(lines) and lines[i].strip():
                if re.match(r"^\s*[-*] ", lines[i]):
                    items.append(re.sub(r"^\s*[-*] ", "", lines[i]))
                else:
                    items[-1] += " " + lines[i].strip()
                i += 1
            out.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in items) + "</ul>")
            continue
        para = []
        while i < len(lines) and lines[i].strip() and not lines[i].startswith(("|", "#", "```")) \
                and not re.match(r"^\s*[-*] ", lines[i]) and not re.match(r"^!\[", lines[i]):
            para.append(lines[i])
            i += 1
        out.append("<p>" + _inline(" ".join(para)) + "</p>")
    style = ("body{font-family:sans-serif;max-width:78em;margin:2em auto;padding:0 1em;line-height:1.4}"
             "table{border-collapse:collapse;margin:0.8em 0;font-size:85%}td,th{border:1px solid #bbb;padding:2px 6px}"
             "th{background:#eee}img{max-width:100%}code{background:#f3f3f3}pre{background:#f6f6f6;padding:1em}")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{style}</style></head><body>\n" + "\n".join(out) + "\n</body></html>\n")


def write(out: Path, tables: dict, traces: dict[str, dict]) -> dict[str, dict]:
    """Figures into out/figures, then out/report.md and out/report.html; records the figures in `tables`."""
    figs = figures(out / "figures", tables, traces)
    tables["figures"] = figs
    md = markdown(tables, figs, out)
    atomic_write_bytes(out / "report.md", md.encode("utf-8"))
    atomic_write_bytes(out / "report.html", to_html(md, out).encode("utf-8"))
    return figs
