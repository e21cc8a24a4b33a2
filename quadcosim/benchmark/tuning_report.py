"""The report's sections of the continuous tuning (benchmark.tuning): the three rankings side by side (the grid's, the
continuous tuning under today's constraint, under the flight constraint) with every ordering that changes, each
controller's tuned gains with the bracket or the optimiser's record and what binds, every margin at the worst draw,
the noise intervals and their ties, and the Pareto fronts over each search."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fmu_src.control.controllers import CONTROLLERS

from ..report import figures as F
from ..report.format import fmt, table
from . import robustness as R
from . import tuning as T
from .matched_report import _worst

TIE = 0.01  # two objectives within 1 % of each other are a tie (the study's rule)


def grid_objectives(grid: dict[str, Any]) -> dict[str, float]:
    """The grid comparison's objective per controller (the worst draw at its tuned grid point)."""
    out = {}
    for m, c in grid.get("controllers", {}).items():
        w = _worst(c, c.get("best"))
        if w != float("inf"):
            out[m] = w
    return out


def tuned_objectives(tuned: dict[str, Any]) -> dict[str, float]:
    """The continuous tuning's objective per controller (None-free)."""
    return {m: r["objective_deg"] for m, r in tuned.items() if isinstance(r, dict) and r.get("objective_deg") is not None}


def ranked(values: dict[str, float]) -> str:
    """Best first, ties within TIE joined by "="."""
    order = sorted(values, key=lambda m: values[m])
    if not order:
        return "none"
    text = CONTROLLERS[order[0]].label
    for prev, m in zip(order, order[1:], strict=False):
        tie = abs(values[m] - values[prev]) <= TIE * min(values[m], values[prev])
        text += (" = " if tie else ", ") + CONTROLLERS[m].label
    return text


def _relation(a: float, b: float) -> str:
    if abs(a - b) <= TIE * min(a, b):
        return "tied with"
    return "ahead of" if a < b else "behind"


def changes(before: dict[str, float], after: dict[str, float]) -> list[str]:
    """Every pairwise ordering that differs between two rankings, as sentences."""
    both = [m for m in CONTROLLERS if m in before and m in after]
    out = []
    for i, a in enumerate(both):
        for b in both[i + 1 :]:
            x, y = _relation(before[a], before[b]), _relation(after[a], after[b])
            if x != y:
                out.append(f"{CONTROLLERS[a].label} was {x} {CONTROLLERS[b].label}, now {y} it")
    return out


def rankings(grid: dict[str, Any], tuned: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The three rankings (objective per controller) and the orderings that change from one to the next."""
    steps = [("grid (today's: free gain on a factor-2 grid, delay-samples)", grid_objectives(grid))]
    for name in ("delay-samples", "flight"):
        if name in tuned:
            steps.append((f"continuous tuning, {name} constraint", tuned_objectives(tuned[name])))
    out = {"rankings": [{"name": n, "objectives": v, "order": ranked(v)} for n, v in steps], "changes": []}
    for (n1, v1), (n2, v2) in zip(steps, steps[1:], strict=False):
        out["changes"].append({"from": n1, "to": n2, "changed": changes(v1, v2)})
    return out


def rankings_section(grid: dict[str, Any], tuned: dict[str, dict[str, Any]]) -> list[str]:
    """The Markdown of the three rankings side by side."""
    r = rankings(grid, tuned)
    names = [x["name"] for x in r["rankings"]]
    rows = []
    for m in CONTROLLERS:
        row: list[Any] = [CONTROLLERS[m].label]
        for x in r["rankings"]:
            v = x["objectives"].get(m)
            place = sorted(x["objectives"].values()).index(v) + 1 if v is not None else None
            row.append(f"{fmt(v)} ({place})" if v is not None else "none eligible")
        rows.append(row)
    parts = [
        "The objective (worst steady RMSE over the Monte Carlo draws, deg) and the place of each controller under each "
        f"tuning (ties: within {fmt(100 * TIE)} %):",
        table(["controller", *[f"{n} [deg]" for n in names]], rows),
    ]
    parts += [f"- {x['name']}: {x['order']}" for x in r["rankings"]]
    for c in r["changes"]:
        said = "; ".join(c["changed"]) if c["changed"] else "no ordering changes"
        parts.append(f"From the {c['from']} to the {c['to']}: {said}.")
    return parts


def _how(rec: dict[str, Any]) -> str:
    how = rec.get("how") or {}
    if "bracket" in how:
        lo, hi = how["bracket"]
        return f"bisection, bracket [{fmt(lo)}, {fmt(hi)}], {rec['evaluations']} evaluations" + (
            "" if how.get("monotone") else " (objective not monotone over the points)"
        )
    walk = how.get("walk")
    start = f", from point {walk['from']} of a walk of {walk['gain']}" if walk else ""
    edge = f"; at its range's edge: {', '.join(rec['at_edge'])}" if rec.get("at_edge") else ""
    return f"COBYQA, {rec.get('evaluations')} of {how.get('budget')} evaluations{start} ({how.get('message', '')}){edge}"


def tuned_section(tuned: dict[str, Any], constraint: T.Constraint) -> list[str]:
    """One controller per row: the tuned gains, how they were found, the objective, what binds, the margins at the
    worst draw."""
    rows = []
    for m, rec in tuned.items():
        w = (rec.get("margins") or {}).get("worst") or {}
        td = (rec.get("margins") or {}).get("time_domain") or {}
        gains = ", ".join(f"{k} = {fmt(v)}" for k, v in (rec.get("gains") or {}).items()) or "none feasible"
        rows.append(
            [
                CONTROLLERS[m].label,
                gains,
                _how(rec),
                rec.get("objective_deg"),
                rec.get("binding"),
                (w.get("delay_margin_ms") or {}).get("value"),
                (w.get("gain_margin_db") or {}).get("value"),
                (w.get("phase_margin_deg") or {}).get("value"),
                (w.get("disk_margin") or {}).get("value"),
                (w.get("multiloop_disk_margin") or {}).get("value"),
                f"{(td.get('actuator') or {}).get('samples')} / {(td.get('sensor') or {}).get('samples')}",
            ]
        )
    header = [
        "controller",
        "tuned gains",
        "how",
        "objective [deg]",
        "binds",
        "delay margin [ms]",
        "gain margin [dB]",
        "phase margin [deg]",
        "disk margin",
        "multi-loop disk margin",
        "delay margin actuator / sensor [samples]",
    ]
    each = "draws and their margins" if constraint.name == "flight" else "draws, delays and noise seeds"
    return [
        f"Constraint `{constraint.name}`: {constraint.describe()}. Budget: at most {T.BUDGET} evaluations per controller "
        f"(each: the nominal run, the {each}).",
        "Margins at the tuned gains, each the worst over the nominal plant and the draws, both inertias, every axis "
        "(the frequency-domain ones loop at a time, and the multi-loop disk margin); the time-domain delay margins on the "
        "draw with the smallest continuous one; the estimators fed the commanded torque in every number.",
        table(header, rows),
    ]


def noise_section(batteries: list[dict[str, Any]]) -> list[str]:
    """Chatter and noisy RMSE per level as mean [95 % interval] over the seeds, and the pairs that tie (intervals
    overlap)."""
    parts = []
    for n, (lvl, _, _) in enumerate(R.NOISE_LEVELS):
        rows, ivs = [], {}
        for b in batteries:
            levels = (b.get("noise") or {}).get("levels") or []
            if len(levels) <= n or "chatter" not in levels[n]:
                continue
            e = levels[n]
            ivs[b["label"]] = e["chatter"]
            rows.append([b["label"], _iv(e["rmse"]), _iv(e["chatter"])])
        if not rows:
            continue
        labels = list(ivs)
        ties = [f"{a} and {c}" for i, a in enumerate(labels) for c in labels[i + 1 :] if R.overlap(ivs[a], ivs[c])]
        imu = f" (the IMU {e['imu']} x {fmt(e['factor'])})" if "imu" in e else ""
        parts.append(f"**{lvl} noise**{imu}, {R.NOISE_SEEDS} seeds: mean [95 % interval]")
        parts.append(table(["controller", "steady RMSE [deg]", "chatter [N.m]"], rows))
        parts.append("Chatter ties (intervals overlap): " + ("; ".join(ties) if ties else "none") + ".")
    return parts


def _iv(x: dict[str, Any]) -> str:
    if not x or x.get("mean") is None:
        return "-"
    lo, hi = x["ci95"]
    return f"{fmt(x['mean'])} [{fmt(lo)}, {fmt(hi)}]"


def pareto_points(rec: dict[str, Any]) -> list[tuple[float, float, float, bool]]:
    """(delay margin ms, disk margin, objective deg, feasible) of every flight evaluation of a search, by gain."""
    out = []
    for p in sorted(rec.get("points") or [], key=lambda p: tuple(p["gains"].values())):
        w = p.get("worst_margins") or {}
        dm, disk = (w.get("delay_margin_ms") or {}).get("value"), (w.get("disk_margin") or {}).get("value")
        if dm is not None and disk is not None and p.get("objective_deg") is not None:
            out.append((dm, disk, p["objective_deg"], bool(p["feasible"])))
    return out


def pareto_figure(fig_dir: Path, tuned: dict[str, Any], constraint: T.Constraint, previews: dict[str, bytes]) -> dict:
    """Objective against the worst delay margin and against the worst disk margin over every point of each
    controller's search (flight), the front of the undominated points drawn as a line, the tuned point circled."""
    from .matched import pareto

    plt = F.pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.4))
    for n, (m, rec) in enumerate(tuned.items()):
        pts = pareto_points(rec)
        for ax, i, bound in ((axs[0], 0, constraint.min_delay_ms), (axs[1], 1, constraint.min_disk)):
            if not pts:
                continue
            xs, ys = [p[i] for p in pts], [p[2] for p in pts]
            ax.plot(xs, ys, ".", color=f"C{n}", alpha=0.4)
            front = sorted(pareto([(x, y) for x, y in zip(xs, ys, strict=True)]), key=lambda j: xs[j])
            ax.plot([xs[j] for j in front], [ys[j] for j in front], "-", color=f"C{n}", label=CONTROLLERS[m].label)
            best = next((p for p in rec["points"] if p["n"] == rec.get("tuned_point")), None)
            if best is not None:
                bp = pareto_points({"points": [best]})
                if bp:
                    ax.plot([bp[0][i]], [bp[0][2]], "o", ms=12, mfc="none", color=f"C{n}")
            ax.axvline(bound, color="k", lw=0.8, ls="--")
    axs[0].set_xlabel("delay margin, worst draw [ms]")
    axs[1].set_xlabel("disk margin, worst draw")
    for ax in axs:
        ax.set_yscale("log")
        ax.set_ylabel("worst-draw steady RMSE [deg]")
        ax.grid(True, which="both", alpha=0.3)
    axs[0].legend(fontsize=9)
    fig.tight_layout()
    previews["figures/pareto_tuned.png"] = F.save(fig, fig_dir / "pareto_tuned.png")
    caption = (
        "Every point of each controller's search under the flight constraint: objective against the worst continuous delay "
        "margin and the worst disk margin; the line joins the undominated points; circled: the tuned point; dashed: the "
        "constraint's bound."
    )
    return {"pareto_tuned": {"file": "figures/pareto_tuned.png", "caption": caption}}


def _sensor_side(dm: dict[str, Any], key: str) -> Any:
    """A sensor-side delay margin [samples], or "n/a: <reason>" where the loop has none (the realistic loop)."""
    why = (dm.get("not_applicable") or {}).get(key)
    return f"n/a: {why}" if why else (dm.get(key) or {}).get("samples")


def battery_section(batteries: list[dict[str, Any]]) -> list[str]:
    """The battery's delay margins on both sides under both criteria, and the transient three ways."""
    rows, trans = [], []
    for b in batteries:
        dm = b.get("delay_margins") or {}
        rel = (b.get("delay_margin") or {}).get("samples")
        rows.append(
            [
                b["label"],
                (b.get("nominal") or {}).get("steady_rmse_deg"),
                rel,
                (dm.get("actuator_abs") or {}).get("samples"),
                _sensor_side(dm, "sensor"),
                _sensor_side(dm, "sensor_abs"),
            ]
        )
        t = b.get("transient") or {}
        trans.append([b["label"], t.get("peak_torque_Nm"), t.get("peak_after_10ms_Nm"), t.get("torque_sq_integral_N2m2s")])
    feed = next((b["delay_margin"].get("feed") for b in batteries if b.get("delay_margin")), "commanded")
    side = " (the actuator side: the RotorMixer's motor commands)" if feed == "delivered" else ""
    return [
        f"Delay margins at the defaults [samples]{side}, the estimators fed the {feed} torque; relative: tracks within "
        f"{fmt(R.FACTOR)}x the nominal steady RMSE; absolute: and at most {fmt(R.ABS_DEG)} deg:",
        table(
            ["controller", "nominal [deg]", "actuator, relative", "actuator, absolute", "sensor, relative", "sensor, absolute"],
            rows,
        ),
        "The transient (nominal run, 0-2 s): the raw peak is the one-sample torque at t = 0; the peak after 10 ms and the "
        "integral of ||tau||^2 say how hard the controller works through the transient:",
        table(["controller", "peak |tau| [N.m]", "peak after 10 ms [N.m]", "integral of tau^2 [N^2 m^2 s]"], trans),
    ]
