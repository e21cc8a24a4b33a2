"""The findings of the study report, one function per finding, each a Markdown paragraph (or none) from the numbers
of tables.json alone.

Every number in the text comes from the `tables` dictionary; the findings are phrased with conditionals on
those numbers, so the text stays true when a number changes. A finding's inputs are named in its signature:
the runs (`runs`, tables["runs"]), the comparison rows with a whole-run sigma_e (`comparison`), the runs'
labels, and the scenario names of the runs it is about.
"""

from __future__ import annotations

import math

from fmu_src.control.controllers import PAPER_METHOD, by_key

from ..cosim.metrics import AXES, VEC
from .format import count, fmt, log_message, outcome, pct, ranking, sig, table
from .runs import DELAY_RUNS, THETA_MIN_GS, THETA_MIN_JACOBI

Runs = dict[str, dict]
Labels = dict[str, str]
STEADY = ("2-40", "42-80")  # the steady windows, before and after the inertia switch


def findings(tables: dict) -> list[str]:
    """The findings, each a Markdown paragraph or list, in the report's order."""
    runs = tables["runs"]
    comparison = [r for r in tables["comparison"] if r.get("sigma_e_deg")]
    labels = {r["scenario"]: runs[r["scenario"]]["label"] for r in tables["comparison"]}
    by_model = {runs[r["scenario"]]["controller"]: r["scenario"] for r in tables["comparison"] if r["scenario"] in runs}
    main = by_model.get(PAPER_METHOD.model_name, "paper")
    n_all = len(tables["comparison"])
    out: list[str] = []
    if comparison:
        steady = steady_rmse(runs, comparison)
        out.append(ranking_against_paper(comparison, runs, labels, main))
        out += transient_dominates(comparison, runs, labels, main, steady, n_all)
        out += steady_windows(steady, labels)
        no_estimate = by_model.get(by_key("adaptive").model_name)
        out += disturbance_rejection(steady, main, no_estimate)
        out += usde_scaling(runs, by_model.get(by_key("usde").model_name), main, _paper_method_runs(tables))
        out.append(inertia_switch(comparison, runs, labels))
        out += chattering(comparison, runs, labels)
    out += gamma_study(runs, tables.get("gamma_runs", []), main)
    out += paper_literal(runs, tables.get("literal_runs", []), tables.get("gamma_runs", []))
    out += rbf_network(runs, [r["scenario"] for r in tables["comparison"]])
    out += jacobi_delay(runs, [e["scenario"] for e in tables["study"] if e["group"] == "jacobi"], by_model)
    out += delay_explanation(runs, tables.get("delay_check", {}), *DELAY_RUNS)
    out += compute_cost(tables.get("costs", {}), runs, [x["scenario"] for x in tables["comparison"]])
    return out


def _paper_method_runs(tables: dict) -> list[str]:
    """The paper's method with the safeguarded theta_min: its comparison run, the Gamma runs, theta_hat at the truth."""
    return [
        e["scenario"]
        for e in tables["study"]
        if tables["runs"].get(e["scenario"], {}).get("controller") == PAPER_METHOD.model_name
        and e["group"] in ("comparison", "gamma", "diagnostic")
    ]


def steady_rmse(runs: Runs, comparison: list[dict]) -> dict[str, dict[str, float]]:
    """Per steady window, the worst-axis RMSE [deg] of each comparison run."""
    return {
        w: {r["scenario"]: max(sig(runs[r["scenario"]], w, a, "rmse_deg") or 0.0 for a in AXES) for r in comparison}
        for w in STEADY
    }


# -- the five controllers against the paper's tables ---------------------------------------------------------


def ranking_against_paper(comparison: list[dict], runs: Runs, labels: Labels, main: str) -> str:
    """1. The ranking by whole-run sigma_e per axis, ours against the paper's; by RMSE; the paper's unit."""
    lines = ["**Ranking by sigma_e over the whole run (lower is better), per axis.**", ""]
    agree_first = 0
    same_order = 0
    for a in AXES:
        ours = {r["scenario"]: r["sigma_e_deg"][a] for r in comparison}
        theirs = {r["scenario"]: r["paper"][a] for r in comparison if r.get("paper")}
        ro, rp = ranking(ours), ranking(theirs)
        same_order += ro == rp
        agree_first += bool(ro and rp and ro[0] == rp[0])
        lines.append(f"- {a}: paper: {' < '.join(labels[n] for n in rp)}; ours: {' < '.join(labels[n] for n in ro)}.")
    main_best = sum(1 for a in AXES if ranking({r["scenario"]: r["sigma_e_deg"][a] for r in comparison})[0] == main)
    paper_best = sum(1 for a in AXES if ranking({r["scenario"]: r["paper"][a] for r in comparison if r.get("paper")})[0] == main)
    lines.append("")
    lines.append(
        f"The paper's method is best on {paper_best} of 3 axes in the paper's tables and on {main_best} of 3 in "
        f"ours; the best method agrees on {agree_first} of 3 axes and the whole order on {same_order} of 3."
    )
    differs = []
    for a in AXES:
        by_sig = ranking({r["scenario"]: r["sigma_e_deg"][a] for r in comparison})
        by_rmse = ranking({r["scenario"]: sig(runs[r["scenario"]], "all", a, "rmse_deg") for r in comparison})
        if by_sig != by_rmse:
            differs.append(f"{a}: {' < '.join(labels[n] for n in by_rmse)}")
    if differs:
        lines.append(
            "Eq. (41) measures the spread of |e|, not its size (an error that stays constant has sigma_e = 0); "
            "ranked by RMSE over the whole run instead, the order changes on " + "; ".join(differs) + "."
        )
    ratios = [r["sigma_e_deg"][a] / r["paper"][a] for r in comparison if r.get("paper") for a in ("roll", "pitch")]
    if ratios:
        lo, hi = min(ratios), max(ratios)
        unit = (
            "so the paper's values are degrees, as DESIGN suspected (in rad they would be about 57 times ours)"
            if 0.5 < lo and hi < 2.0
            else "which does not settle the paper's unit"
        )
        lines.append(
            f"On roll and pitch our sigma_e in degrees is {fmt(lo, 3)} to {fmt(hi, 3)} times the paper's printed value, {unit}."
        )
    return "\n".join(lines)


def transient_dominates(
    comparison: list[dict], runs: Runs, labels: Labels, main: str, steady: dict[str, dict[str, float]], n_all: int
) -> list[str]:
    """2. Why the whole-run numbers barely separate the methods: the first 2 s hold most of the squared error."""
    shares = []
    for r in comparison:
        run = runs[r["scenario"]]
        s = run.get("samples", {})
        tr = run["tracking"]
        for a in ("roll", "pitch"):
            if "0-2" in tr and "all" in tr and s.get("0-2") and s.get("all"):
                shares.append(s["0-2"] * tr["0-2"][a]["rmse_rad"] ** 2 / (s["all"] * tr["all"][a]["rmse_rad"] ** 2))
    if not shares:
        return []
    spread = {a: (min(r["sigma_e_deg"][a] for r in comparison), max(r["sigma_e_deg"][a] for r in comparison)) for a in AXES}
    e0 = sig(runs[main], "0-2", "roll", "max_abs_deg")
    y0 = sig(runs[main], "0-2", "yaw", "max_abs_deg")
    txt = (
        f"**Why the whole-run numbers barely separate the methods.** The first 2 s hold {pct(min(shares))} to "
        f"{pct(max(shares))} of the squared roll and pitch error of the whole run for every controller: "
        f"sigma_e over 0-80 s mostly measures how the initial error of {fmt(e0, 3)} deg decays, which the "
        f"backstepping gains k_Theta and k_Omega (shared by all {count(n_all)}) set, not the estimator. "
    )
    rel = max((hi - lo) / lo for lo, hi in (spread["roll"], spread["pitch"]))
    txt += (
        f"Across the {count(n_all)} controllers whole-run sigma_e differs by at most {pct(rel)} on roll and pitch, "
        "while in the steady windows the worst-axis RMSE spans "
    )
    for w in STEADY:
        v = steady[w]
        txt += f"{fmt(min(v.values()), 3)} to {fmt(max(v.values()), 3)} deg ({w} s){'; ' if w == '2-40' else '. '}"
    best = ranking({r["scenario"]: r["sigma_e_deg"]["roll"] for r in comparison})[0]
    s02 = {r["scenario"]: sig(runs[r["scenario"]], "0-2", "roll") for r in comparison}
    if s02[best] == min(s02.values()):
        txt += (
            f"The smallest whole-run roll sigma_e ({labels[best]}) goes with the smallest over 0-2 s "
            f"({fmt(s02[best], 4)} deg against {fmt(min(v for k, v in s02.items() if k != best), 4)} deg for the "
            "next), i.e. with the shape of the initial transient. "
        )
    txt += (
        f"Yaw starts only {fmt(y0, 3)} deg from its reference, so on yaw the whole-run numbers do reflect the "
        "estimators, and the yaw ranking is the informative one."
    )
    return [txt]


def steady_windows(steady: dict[str, dict[str, float]], labels: Labels) -> list[str]:
    """3. The controllers ordered by their worst-axis RMSE in each steady window."""
    out = []
    for w in STEADY:
        v = steady[w]
        order = sorted(v, key=v.get)
        out.append(
            f"**Steady window {w} s (worst axis RMSE).** " + ", ".join(f"{labels[n]} {fmt(v[n], 3)} deg" for n in order) + "."
        )
    return out


def disturbance_rejection(steady: dict[str, dict[str, float]], main: str, no_estimate: str | None) -> list[str]:
    """3b. The controller with no disturbance estimate (`no_estimate`, adaptive only) against the paper's method."""
    if no_estimate not in steady["2-40"] or main not in steady["2-40"]:
        return []
    r1 = steady["2-40"][no_estimate] / max(steady["2-40"][main], 1e-300)
    r2 = steady["42-80"][no_estimate] / max(steady["42-80"][main], 1e-300)
    verdict = "it cannot reject the disturbance D(t)" if min(r1, r2) >= 10.0 else "less than the tenfold gap DESIGN expects"
    return [
        f"**Disturbance rejection.** Adaptive-only has no disturbance estimate: its steady RMSE is "
        f"{fmt(r1, 3)} times (2-40 s) and {fmt(r2, 3)} times (42-80 s) that of adaptive + USDE; {verdict}. "
        "The adaptive law alone only rescales the control effectiveness; the sinusoidal D(t) is left to "
        "the feedback gains."
    ]


def usde_scaling(runs: Runs, usde_only: str | None, main: str, candidates: list[str]) -> list[str]:
    """3c. The steady error of the adaptive-USDE runs (`candidates`) over USDE only's, against 1 + theta_hat."""
    usde = runs.get(usde_only, {})
    cand = [n for n in candidates if runs.get(n, {}).get("completed")]
    if not (usde.get("completed") and cand):
        return []
    rows, errs = [], []
    for n in cand:
        r = runs[n]
        th = r["estimation"].get("2-40", {}).get("theta_hat_end", {})
        meas = [(sig(r, "2-40", a, "rmse_deg") or 0.0) / (sig(usde, "2-40", a, "rmse_deg") or 1e-300) for a in AXES]
        pred = [1.0 + th.get(v, 0.0) for v in VEC]
        errs += [m / p for m, p in zip(meas, pred, strict=True)]
        rows.append([r["label"], *[th.get(v) for v in VEC], *pred, *meas])
    usde_worst = max((sig(usde, "2-40", a, "rmse_deg") or 0.0) for a in AXES)
    worse = [n for n in cand if max((sig(runs[n], "2-40", a, "rmse_deg") or 0.0) for a in AXES) > usde_worst]
    txt = (
        "**Why USDE only tracks better than the paper's method in the steady windows.** "
        if main in worse
        else "**Adaptive + USDE against USDE only in the steady windows.** "
    )
    txt += (
        "Per axis, with the USDE in the loop the acceleration left uncompensated is about "
        "k s/(k s + b/b_hat) times the lumped term, i.e. roughly k (b_hat/b) times its rate of change: the "
        "residual error scales with the assumed control effectiveness b_hat = 1 + theta_hat. USDE only assumes "
        "b_hat = 1; the adaptive-USDE controller assumes 1 + theta_hat, so the ratio of their steady errors "
        "should be about 1 + theta_hat. Measured over 2-40 s (theta_hat at 40 s; "
        "ratio = RMSE of the run / RMSE of USDE only, per axis):\n\n"
    )
    txt += table(
        [
            "run",
            "theta_hat_x",
            "theta_hat_y",
            "theta_hat_z",
            "predicted ratio x",
            "y",
            "z",
            "measured ratio roll",
            "pitch",
            "yaw",
        ],
        rows,
    )
    lo, hi = min(errs), max(errs)
    txt += f"\n\nMeasured over predicted ratio: {fmt(lo, 3)} to {fmt(hi, 3)}. "
    if 0.67 < lo and hi < 1.5:
        txt += (
            "The scaling holds: the adaptive law makes the USDE's job harder in proportion to how much control "
            "effectiveness it attributes to the plant, and a perfectly identified inertia (theta_hat = theta, "
            "the last row if present) is worse still. USDE only, by assuming b_hat = 1, below the true 1/J, "
            "runs its estimation loop at a gain b/b_hat > 1; that gain costs delay margin (see the "
            "one-step-delay finding). The paper's claim that identifying theta relieves the USDE is not borne "
            "out in this scenario."
        )
    else:
        txt += "The scaling holds only roughly here; other effects (the coupling through R, the filters' initial states) matter."
    return [txt]


def inertia_switch(comparison: list[dict], runs: Runs, labels: Labels) -> str:
    """4. The largest error over 40-42 s against the largest over 2-40 s, per controller."""
    sw = {r["scenario"]: max(sig(runs[r["scenario"]], "40-42", a, "max_abs_deg") or 0.0 for a in AXES) for r in comparison}
    order = sorted(sw, key=sw.get)
    pre = {r["scenario"]: max(sig(runs[r["scenario"]], "2-40", a, "max_abs_deg") or 0.0 for a in AXES) for r in comparison}
    return (
        "**The inertia switch at 40 s (largest |e| over 40-42 s, any axis; in brackets its ratio to the largest "
        "|e| over 2-40 s).** "
        + ", ".join(f"{labels[n]} {fmt(sw[n], 3)} deg ({fmt(sw[n] / max(pre[n], 1e-300), 3)})" for n in order)
        + ". A ratio near or below 1 means the switch is no larger than what the controller lets through anyway; "
        "the paper's remark that the yaw error 'fluctuates a bit' at the switch is about this window."
    )


def chattering(comparison: list[dict], runs: Runs, labels: Labels) -> list[str]:
    """5. The torque's total variation in the steady window and in the transient."""
    tv = {
        w: {
            r["scenario"]: runs[r["scenario"]]["effort"][w]["total"]["tv"]
            for r in comparison
            if w in runs[r["scenario"]].get("effort", {})
        }
        for w in ("0-2", "2-40", "42-80")
    }
    if not tv["2-40"]:
        return []
    v = tv["2-40"]
    spread = (max(v.values()) - min(v.values())) / min(v.values())
    txt = "**Chattering (total variation TV of the torque, all axes).** "
    if spread < 0.05:
        txt += (
            f"In the steady windows no controller chatters: over 2-40 s the TV of every controller is within "
            f"{pct(spread)} of {fmt(min(v.values()), 4)} N.m, the variation of the smooth torque that follows "
            "the reference and cancels D(t). "
        )
    else:
        order = sorted(v, key=v.get)
        txt += "Over 2-40 s: " + ", ".join(f"{labels[n]} {fmt(v[n], 3)} N.m" for n in order) + ". "
    v = tv["0-2"]
    order = sorted(v, key=v.get)
    txt += (
        "The transient is where they differ (TV over 0-2 s): "
        + ", ".join(f"{labels[n]} {fmt(v[n], 3)} N.m" for n in order)
        + ". The lumped estimators start from theta_hat = 0, so their first torque is the full backstepping command "
        "(peak |tau| in the 0-2 s table), while the adaptive controllers divide it by 1 + theta_hat(0)."
    )
    return [txt]


# -- the paper's method: adaptation gain, paper-literal parameters -------------------------------------------


def gamma_study(runs: Runs, gamma_runs: list[str], main: str) -> list[str]:
    """6. Does theta_hat converge (Gamma = 5, 15, 25), why not, and does a larger Gamma chatter more."""
    gam = [n for n in gamma_runs if runs.get(n, {}).get("completed")]
    if not gam:
        return []
    rows = []
    for n in gam:
        r = runs[n]
        e40 = r["estimation"].get("2-40", {})
        e80 = r["estimation"].get("42-80", {})
        rows.append(
            [
                fmt(r["parameters"]["Gamma"]),
                *[e40.get("theta_hat_end", {}).get(v) for v in VEC],
                *[e80.get("theta_hat_end", {}).get(v) for v in VEC],
                r["effort"].get("all", {}).get("total", {}).get("tv"),
                r["effort"].get("2-40", {}).get("total", {}).get("tv"),
            ]
        )
    t40 = runs[gam[0]]["estimation"].get("2-40", {}).get("theta_true_end", {})
    t80 = runs[gam[0]]["estimation"].get("42-80", {}).get("theta_true_end", {})
    rows.append(["truth", *[t40.get(v) for v in VEC], *[t80.get(v) for v in VEC], "", ""])
    txt = (
        "**Does theta_hat converge to 1/J - 1?** End values of theta_hat at 40 s (end of 2-40 s) and 80 s, "
        "against the truth, and the torque's total variation:\n\n"
        + table(
            [
                "Gamma",
                "theta_x at 40 s",
                "theta_y",
                "theta_z",
                "theta_x at 80 s",
                "theta_y",
                "theta_z",
                "TV 0-80 s [N.m]",
                "TV 2-40 s [N.m]",
            ],
            rows,
        )
        + "\n\n"
    )
    txt += _convergence(runs, gam)
    txt += _absorption(runs.get(main, {}).get("events", {}).get("G1_hat_rmse", {}).get("2-40"))
    for col, w in ((-2, "0-80 s"), (-1, "2-40 s")):
        tvs = [r[col] for r in rows[:-1]]
        if len(tvs) >= 2 and all(isinstance(x, float) for x in tvs):
            spread = (max(tvs) - min(tvs)) / min(tvs)
            rising = all(tvs[i] < tvs[i + 1] for i in range(len(tvs) - 1))
            how = (
                f"is the same for every Gamma (within {fmt(100.0 * spread, 2)} %)"
                if spread < 0.01
                else f"grows with Gamma, by {pct(spread)} from the smallest to the largest"
                if rising
                else "does not grow monotonically with Gamma"
            )
            txt += f" The torque's total variation over {w} {how} (" + ", ".join(fmt(x, 4) for x in tvs) + " N.m)."
    txt += (
        " The paper's remark that a larger Gamma chatters more concerns the transient at most: in the steady "
        "windows theta_hat no longer moves, whatever Gamma."
    )
    return [txt]


def _convergence(runs: Runs, gam: list[str]) -> str:
    """The relative error of theta_hat at 40 s and 80 s over the Gamma runs."""
    conv = []
    for n in gam:
        for w in STEADY:
            est = runs[n]["estimation"].get(w, {})
            for v in VEC:
                th, tt = est.get("theta_hat_end", {}).get(v), est.get("theta_true_end", {}).get(v)
                if th is not None and tt:
                    conv.append(abs(th - tt) / abs(tt))
    if not conv:
        return ""
    worst = max(conv)
    if worst > 0.2:
        return (
            f"It does not: the relative error of theta_hat at those instants reaches {pct(worst)} (smallest {pct(min(conv))}). "
        )
    return f"It does: every end value is within {pct(worst)} of the truth. "


def _absorption(chk: dict | None) -> str:
    """Whether G1_hat follows G1 + R diag(theta - theta_hat) tau more closely than G1 (the paper's method, 2-40 s)."""
    if not chk:
        return ""
    a = max(chk["vs_G1_plus_G2_mismatch"].values())
    b = min(chk["vs_G1"].values())
    if a < b:
        return (
            f"The USDE absorbs the mismatch first: over 2-40 s G1_hat follows G1 + R diag(theta - theta_hat) tau "
            f"(RMSE at most {fmt(a, 3)} rad/s2 per axis) far more closely than the G1 it is meant to estimate "
            f"(RMSE at least {fmt(b, 3)} rad/s2). With the mismatch compensated, e_Omega is small, and the "
            "adaptive law, driven by sigma = phi^T e_Omega, has almost nothing left to learn from: theta_hat "
            "stops wherever the transient left it. The paper's text and Figs. 5-7 say the estimates approach "
            "the real values; ours do not."
        )
    return (
        f"G1_hat's RMSE against G1 + R diag(theta - theta_hat) tau ({fmt(a, 3)}) is not below its RMSE "
        f"against G1 ({fmt(b, 3)}): the absorption explanation is not supported here."
    )


def paper_literal(runs: Runs, literal_runs: list[str], gamma_runs: list[str]) -> list[str]:
    """7. The paper-literal parameters (theta_min = -5): what each run did, and why one stops."""
    lit = [n for n in literal_runs if n in runs]
    if not lit:
        return []
    items = [_literal_item(runs, runs[n], gamma_runs) for n in lit]
    stopped = [n for n in lit if not runs[n].get("completed")]
    lead = (
        "**The paper-literal parameters (theta_min = -5).** With theta_min below -1 nothing keeps theta_hat "
        "from a zero or negative estimate of the inverse inertia 1 + theta = 1/J. "
    )
    if stopped:
        lead += (
            "Once theta_hat passes -1 the control law assumes the wrong sign of the control effectiveness, the "
            "torque grows without bound and the attitude runs away until an FMU refuses to go on. The FMU log "
            "below names which one: the matrix I + R diag(theta_hat) of the algebraic loop is exactly singular "
            "only on a thin set of theta_hat, which the discrete update can step over, so the controller's "
            "singularity check need not be the one that fires. This is why the FMUs' default is theta_min = 0."
        )
    else:
        lead += "In these runs none stopped."
    return [lead + "\n\n" + "\n".join(items)]


def _literal_item(runs: Runs, r: dict, gamma_runs: list[str]) -> str:
    """One paper-literal run as a list item: outcome, theta_hat against -1, and its safeguarded twin."""
    ev = r.get("events", {})
    below = {v: t for v, t in (ev.get("theta_hat_below_minus1") or {}).items() if t is not None}
    gamma = fmt(r.get("parameters", {}).get("Gamma"))
    if "crash" in r:
        return f"- Gamma = {gamma}: the run crashed ({r['crash']})."
    s = f"- Gamma = {gamma}: {outcome(r)}"
    if below:
        first = min(below, key=below.get)
        s += f"; theta_hat_{first} first reached -1 at t = {fmt(below[first])} s"
    else:
        mins = ev.get("theta_hat_min", {})
        s += "; theta_hat stayed above -1" + (f" (lowest {fmt(min(mins.values()), 3)})" if mins else "")
    if not r.get("completed"):
        return s + f"; peak |tau| {fmt(max(ev.get('tau_peak', {0: 0.0}).values()), 3)} N.m. FMU log: `{log_message(r)}`."
    s += (
        f"; whole-run sigma_e roll {fmt(sig(r, 'all', 'roll'), 4)} deg, steady RMSE (2-40 s, worst axis) "
        f"{fmt(max(sig(r, '2-40', a, 'rmse_deg') or 0.0 for a in AXES), 3)} deg"
    )
    twin = next(
        (
            g
            for g in gamma_runs
            if runs.get(g, {}).get("completed") and runs[g]["parameters"].get("Gamma") == r["parameters"].get("Gamma")
        ),
        None,
    )
    mins = ev.get("theta_hat_min", {})
    if twin and mins and min(mins.values()) > 0.0:
        same = all(sig(r, "all", a, "rmse_rad") == sig(runs[twin], "all", a, "rmse_rad") for a in AXES)
        s += (
            f"; theta_hat never went below 0, so theta_min = -5 never acted and the run is "
            f"{'identical to' if same else 'not identical to'} the safeguarded one (`{twin}`)"
        )
    return s + "."


# -- single comparators and the one-step delay ---------------------------------------------------------------


def rbf_network(runs: Runs, comparison_runs: list[str]) -> list[str]:
    """8. The RBF network's nine identical basis functions and the range of zeta (the run with RBF events)."""
    rb = next((runs[n] for n in comparison_runs if runs.get(n, {}).get("events", {}).get("rbf")), {})
    ev = rb.get("events", {}).get("rbf")
    if not ev:
        return []
    p = rb.get("parameters", {})
    zmin = ev["zeta_min"].get("all")
    zmin2 = ev["zeta_min"].get("2-40")
    txt = "**The RBF network is one basis function.** "
    if ev["centres_all_equal"]:
        txt += (
            "All nine centres are the same (delta = [0, 0]) with the same width, so the nine basis functions "
            "are identical, start with identical (zero) weights and receive identical updates: the network is "
            f"one basis function with a {9}-fold adaptation rate. "
        )
    else:
        txt += "The centres in this run differ, so the nine basis functions are distinct. "
    if zmin is not None:
        txt += (
            f"With width b = {fmt(ev['b_rbf'])} and the torques and rates met here, zeta stays between "
            f"{fmt(zmin, 6)} and 1 over the whole run ({fmt(zmin2, 6)} to 1 over 2-40 s): the estimate "
            f"Dw_hat = sum(w) zeta is almost sum(w), which the weight law integrates from e_Omega with gain about "
            f"L Gamma_w = {fmt(9 * p.get('Gamma_w', 10.0))} 1/s and leakage sigma_w = {fmt(p.get('sigma_w', 0.01))}. "
            "It is effectively an integral action on e_Omega, not a function approximator."
        )
    return [txt]


def jacobi_delay(runs: Runs, jacobi_runs: list[str], by_model: dict[str, str]) -> list[str]:
    """9. Every controller under the Jacobi master against its Gauss-Seidel run (`by_model`: model -> that run)."""
    if not jacobi_runs:
        return []

    def worst(run: dict, w: str) -> float:
        return max((sig(run, w, a, "rmse_deg") or 0.0) for a in AXES)

    rows = []
    for n in jacobi_runs:
        r = runs[n]
        gs = by_model.get(r.get("controller"))
        done = r.get("completed")
        rows.append(
            [
                r["label"],
                outcome(r),
                worst(r, "2-40") if done else None,
                worst(runs[gs], "2-40") if gs in runs else None,
                worst(r, "42-80") if done else None,
                worst(runs[gs], "42-80") if gs in runs else None,
            ]
        )
    rel = [abs(r[2] / r[3] - 1.0) for r in rows if r[2] and r[3]] + [abs(r[4] / r[5] - 1.0) for r in rows if r[4] and r[5]]
    done = sum(1 for n in jacobi_runs if runs[n].get("completed"))
    return [
        (
            f"**One step of loop delay (Jacobi master, every default).** {done} of {len(jacobi_runs)} controllers complete "
            "the paper scenario under Jacobi"
            + (f"; their steady RMSE is within {pct(max(rel))} of Gauss-Seidel's" if rel else "")
            + ".\n\n"
            + table(
                [
                    "controller",
                    "outcome",
                    "RMSE 2-40 s worst axis, Jacobi [deg]",
                    "Gauss-Seidel",
                    "RMSE 42-80 s, Jacobi [deg]",
                    "Gauss-Seidel",
                ],
                rows,
            )
        )
    ]


def delay_explanation(
    runs: Runs, delay_check: dict, gs_run: str = THETA_MIN_GS, jacobi_run: str = THETA_MIN_JACOBI, default_jacobi: str = ""
) -> list[str]:
    """9b. Why theta_min = -0.5 diverges with one step of delay (`jacobi_run`) and not without (`gs_run`): the loop
    gain estimate, the exact linearisation, the measurements (`default_jacobi`: the paper's method under Jacobi)."""
    lin = delay_check.get("linear")
    m05, jm05 = runs.get(gs_run), runs.get(jacobi_run)
    if not (lin and m05 and jm05):
        return []
    est = lin["crossover_estimate"]["theta_min = -0.5"]
    est0 = lin["crossover_estimate"]["USDE only (theta_hat = 0)"]
    crit = lin["critical_theta_hat"]
    cr = lin["critical_ratio_roll_pitch"]
    ev = m05.get("events", {}).get("theta_hat_at_min", {})
    reached = min((t for t in ev.values() if t is not None), default=None)
    txt = (
        "**Why theta_min = -0.5 diverges with one step of delay.** With the USDE the rate loop has loop gain about "
        "(b/b_hat - 1)/(k s + 1), where b/b_hat = (1 + theta)/(1 + theta_hat) is the ratio of true to assumed "
        "control effectiveness. "
    )
    if reached is not None:
        txt += f"The initial transient drives theta_hat to theta_min (in the Gauss-Seidel run at t = {fmt(reached, 3)} s). "
    txt += (
        f"With theta_min = -0.5 the ratio on roll and pitch is {fmt(lin['b_true_before_switch']['x'], 3)}/0.5 = "
        f"{fmt(est['rho'], 3)}: the loop crosses over near {fmt(est['crossover_rad_s'], 3)} rad/s, where the "
        f"filter lag takes {fmt(est['lag_phase_deg'], 3)} deg, one step of delay {fmt(est['delay_phase_deg'], 3)} deg "
        f"and the hold {fmt(est['hold_phase_deg'], 3)} deg: a margin of {fmt(est['margin_with_delay_deg'], 3)} deg "
        f"with the delay and {fmt(est['margin_without_delay_deg'], 3)} deg without. USDE only and theta_min = 0 "
        f"(ratio {fmt(est0['rho'], 3)}) cross over near {fmt(est0['crossover_rad_s'], 3)} rad/s with a margin of "
        f"{fmt(est0['margin_with_delay_deg'], 3)} deg even with the delay. "
    )
    txt += (
        f"The exact discrete-time linearisation of the in-process cores (Jacobian of one closed-loop step at rest, "
        f"theta_hat frozen) puts the stability limit at theta_hat = {fmt(crit.get('jacobi'), 3)} with one step of "
        f"delay (ratio {fmt(cr.get('jacobi'), 3)}) and at theta_hat = {fmt(crit.get('gauss-seidel'), 3)} without "
        f"(ratio {fmt(cr.get('gauss-seidel'), 3)}). "
    )
    default = runs.get(default_jacobi, {})
    consistent = (
        not jm05.get("completed")
        and m05.get("completed")
        and default.get("completed")
        and crit.get("jacobi") is not None
        and -0.5 < crit["jacobi"] < 0.0
        and crit.get("gauss-seidel") is not None
        and crit["gauss-seidel"] < -0.5
    )
    txt += (
        f"Measured: under Gauss-Seidel theta_min = -0.5 {outcome(m05)}; under Jacobi it {outcome(jm05)}"
        f"{(' (FMU log: `' + log_message(jm05) + '`)') if not jm05.get('completed') else ''}; the default "
        f"under Jacobi {outcome(default)}. "
    )
    txt += (
        "The measurements agree with the explanation."
        if consistent
        else "The measurements do not all agree with this explanation; see the table below."
    )
    return [txt + _scan_table(delay_check.get("scan", []), crit)]


def _scan_table(scan: list[dict], crit: dict) -> str:
    """The in-process theta_min scan, and whether each outcome sits on the side of the linearised limit it should."""
    if not scan:
        return ""
    srows = [
        [
            "Jacobi" if s["delay_steps"] else "Gauss-Seidel",
            s["theta_min"],
            s["outcome"],
            s["time_s"] if s["outcome"] != "stable" else None,
            s["theta_hat_reached_min_at_s"],
            s["reason"],
        ]
        for s in scan
    ]

    def limit(s: dict) -> float:
        v = crit.get("jacobi" if s["delay_steps"] else "gauss-seidel")
        return -math.inf if v is None else v

    bad = [s for s in scan if (s["outcome"] == "stable") != (s["theta_min"] > limit(s))]
    txt = (
        "\n\nIn-process theta_min scan of the nonlinear loop (paper scenario, first "
        f"{fmt(scan[0]['horizon_s'])} s; diverged = the plant or the controller stopped, as an FMU would, "
        "or |tau| > 1e6 N.m):\n\n"
        + table(["master", "theta_min", "outcome", "diverged at [s]", "theta_hat reached theta_min at [s]", "reason"], srows)
    )
    return txt + (
        "\n\nEvery scanned value falls on the side of the linearised limit that its outcome says."
        if not bad
        else f"\n\n{len(bad)} scanned value(s) fall on the other side of the linearised limit than their outcome "
        "(close to the limit the growth is slow and theta_hat leaves theta_min before the loop diverges)."
    )


# The paper claims that its USDE is cheaper to compute than the ESO and the RBF network.
COST_CLAIM = ("usde", ("eso", "rbfnn"))


def compute_cost(costs: dict, runs: Runs, comparison_runs: list[str]) -> list[str]:
    """10. The per-step compute cost of every controller and the paper's claim that the USDE is the cheapest."""
    per_model = costs.get("controllers", {})
    if not per_model:
        return []
    rows = [[m, c["step_us"], c["estimator_us"]] for m, c in per_model.items()]
    usde, (eso, rbf) = by_key(COST_CLAIM[0]), (by_key(k) for k in COST_CLAIM[1])
    u, e, n = (per_model.get(k.model_name, {}).get("estimator_us") for k in (usde, eso, rbf))
    txt = (
        f"**Compute cost per step** ({costs['source']}):\n\n"
        + table(["controller", "whole control step [us]", "estimator alone [us]"], rows)
        + "\n\n"
    )
    if None in (u, e, n):
        return [txt]
    claim = (
        "holds"
        if u < e and u < n
        else f"holds against {rbf.estimator} but not {eso.estimator}"
        if u < n
        else f"holds against {eso.estimator} but not {rbf.estimator}"
        if u < e
        else "does not hold"
    )
    txt += (
        f"The paper's claim that the {usde.estimator} is cheaper than {eso.estimator} and {rbf.estimator} {claim} here: "
        f"estimator alone {fmt(u, 3)} us ({usde.estimator}) vs {fmt(e, 3)} us ({eso.estimator}) and {fmt(n, 3)} us "
        f"({rbf.estimator}). These are pure-Python timings; the ordering follows the number of operations "
        "(first-order filters; a 2x2 exact update per axis; nine exponentials and nine weights per axis). "
    )
    a = per_model.get(PAPER_METHOD.model_name, {}).get("estimator_us")
    if a is not None:
        txt += (
            f"The paper's own estimator ({PAPER_METHOD.estimator}) costs {fmt(a, 3)} us, "
            f"{'more' if a > e else 'less'} than the {eso.estimator}. "
        )
    per_step = [
        r["wall_time_s"] / r["rows"] * 1e6
        for r in (runs.get(x, {}) for x in comparison_runs)
        if r.get("completed") and r.get("rows")
    ]
    if per_step:
        txt += (
            f"In the co-simulation a whole step of the three FMUs took {fmt(min(per_step), 3)} to "
            f"{fmt(max(per_step), 3)} us of wall time (on a shared machine): the estimator is a small part of it."
        )
    return [txt]
