"""The report of `quadcosim compare`: its figures (one function each) and its Markdown, summary first; the HTML is
study.render.to_html of the Markdown, as for `reproduce`."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..report import figures as F
from ..report.format import fmt, table
from . import robustness as R

Results = list[dict[str, Any]]


# --------------------------------------------------------------------------------------------------- figures


def figures(fig_dir: Path, ranked: Results, previews: dict[str, bytes]) -> dict[str, dict]:
    """Every figure of the report into fig_dir (PNG and SVG); {key: {file, caption}} in the report's order."""
    plt = F.pyplot()
    fig_dir.mkdir(parents=True, exist_ok=True)
    out: dict[str, dict] = {}
    for key, draw, caption in (
        ("margins", margins, "Delay margin, gain margin (range of the inertia scale) and smallest torque limit that tracks."),
        ("noise", noise, "Steady RMSE and torque chatter against the measurement noise level."),
        ("monte_carlo", monte_carlo, "Steady RMSE: nominal, median and worst over the Monte Carlo draws."),
        ("transient", transient, "Peak torque over 0-2 s and the time from which every axis stays within 1 deg."),
    ):
        fig = draw(plt, ranked)
        name = f"{key}.png"
        previews[f"figures/{name}"] = F.save(fig, fig_dir / name)
        out[key] = {"file": f"figures/{name}", "caption": caption}
    return out


def _labels(ranked: Results) -> list[str]:
    return [r["label"] for r in ranked]


def _value(x: Any) -> float:
    return float(x) if isinstance(x, (int, float)) and x is not None and math.isfinite(x) else math.nan


MINE, OTHERS = "C3", "0.3"  # the compared controller's colour, the built-ins'


def _colour(r: dict[str, Any]) -> str:
    return OTHERS if r.get("builtin") else MINE


def _controller_axis(ax, ranked: Results, labels: bool) -> None:
    """One row per controller, best first (the axes of a figure share their y axis: the first one names the rows);
    the compared controller's label in its colour and bold."""
    if labels:
        ax.set_yticks(range(len(ranked)))
        ax.set_yticklabels([r["label"] for r in ranked])
        for tick, r in zip(ax.get_yticklabels(), ranked, strict=True):
            tick.set_color(_colour(r))
            tick.set_fontweight("normal" if r.get("builtin") else "bold")
        ax.set_ylim(len(ranked) - 0.5, -0.5)
    ax.grid(True, axis="x", alpha=0.3)


def _point(ax, x: float, y: int, r: dict[str, Any], beyond: str = "") -> None:
    """A value as a point; at a grid's end an arrow head pointing where the true value lies ('>' or '<')."""
    if math.isfinite(x):
        ax.plot([x], [y], beyond or "o", color=_colour(r), ms=8 if beyond else 6)


def _from_zero(ax, values: list[float]) -> None:
    """A linear axis from 0 to a little past the largest value (a point at the largest stays inside)."""
    top = max([v for v in values if math.isfinite(v)], default=0.0)
    ax.set_xlim(0.0, 1.12 * top if top > 0 else 1.0)


def _powers_of_two(ax, lo: float, hi: float) -> None:
    """A log2 axis from lo to hi with one labelled tick per octave (1/8, 1/4, 1/2, 1, 2, ...) and no minor labels."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    ax.set_xscale("log", base=2)
    ticks = [2.0**k for k in range(math.floor(math.log2(lo)), math.ceil(math.log2(hi)) + 1)]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}" if v >= 1 else f"1/{1 / v:g}"))
    ax.set_xlim(ticks[0] / 1.3, ticks[-1] * 1.3)


def margins(plt, ranked: Results):
    """The three margins as points and intervals (not bars from an arbitrary origin): an arrow head where the grid
    ends before the margin does; the compared controller in its own colour."""
    fig, axs = plt.subplots(1, 3, figsize=(13, 0.9 + 0.42 * len(ranked) + 1.2), sharey=True)
    lo_all, hi_all = 1.0, 1.0
    for i, r in enumerate(ranked):
        dm = r.get("delay_margin") or {}
        _point(axs[0], _value(dm.get("ms")), i, r, ">" if dm.get("beyond_grid") else "")
        gm = r.get("gain_margin") or {}
        lo, hi = _value(gm.get("scale_min")), _value(gm.get("scale_max"))
        if math.isfinite(lo) and math.isfinite(hi):
            axs[1].plot([lo, hi], [i, i], "-", color=_colour(r), lw=2.5)
            _point(axs[1], lo, i, r, "<" if (gm.get("down") or {}).get("beyond_grid") else "|")
            _point(axs[1], hi, i, r, ">" if (gm.get("up") or {}).get("beyond_grid") else "|")
            lo_all, hi_all = min(lo_all, lo), max(hi_all, hi)
        tl = r.get("torque_limit") or {}
        _point(axs[2], _value(tl.get("tau_max_Nm")), i, r, "<" if tl.get("beyond_grid") else "")
    _from_zero(axs[0], [_value((r.get("delay_margin") or {}).get("ms")) for r in ranked])
    axs[0].set_xlabel("delay margin, larger is better [ms]")
    axs[1].axvline(1.0, color="k", lw=0.8)
    _powers_of_two(axs[1], lo_all, hi_all)
    axs[1].set_xlabel("inertia scale that tracks, a wider range is better [-]")
    axs[2].set_xscale("log")
    axs[2].set_xlabel("smallest torque limit that tracks, smaller is better [N.m]")
    for ax in axs:
        _controller_axis(ax, ranked, ax is axs[0])
    fig.text(0.01, 0.01, "> or <: the grid ends there; the margin is at least (at most) that", fontsize=8, color="0.3")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


def noise(plt, ranked: Results):
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2))
    imu = False
    for r in ranked:
        levels = (r.get("noise") or {}).get("levels") or []
        imu = imu or any("gyro_noise" in lv for lv in levels)  # the realistic loop's levels: IMU presets
        x = [lv.get("angle_std_rad", lv.get("gyro_noise")) for lv in levels]
        axs[0].plot(x, [_value(lv["steady_rmse_deg"]) for lv in levels], "o-", label=r["label"])
        axs[1].plot(x, [_value(lv["chatter_Nm"]) for lv in levels], "o-", label=r["label"])
    for ax, ylabel in zip(axs, ("steady RMSE [deg]", "torque chatter: RMS of the increment [N.m]"), strict=True):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("gyro noise density of the IMU [rad/s0.5]" if imu else "attitude noise std, rate noise 4x in rad/s [rad]")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
    axs[0].legend(fontsize=9)
    fig.tight_layout()
    return fig


def monte_carlo(plt, ranked: Results):
    fig, ax = plt.subplots(figsize=(9, 4.2))
    y = list(range(len(ranked)))
    for i, r in enumerate(ranked):
        mc = r.get("monte_carlo") or {}
        nominal = _value((r.get("nominal") or {}).get("steady_rmse_deg"))
        ax.plot([_value(mc.get("median_rmse_deg"))], [i], "s", color="C0", label="median" if i == 0 else None)
        ax.plot([_value(mc.get("worst_rmse_deg"))], [i], "v", color="C3", label="worst" if i == 0 else None)
        ax.plot([nominal], [i], "o", color="k", mfc="none", label="nominal" if i == 0 else None)
    ax.set_yticks(y)
    ax.set_yticklabels(_labels(ranked))
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("steady RMSE, worst axis [deg]")
    ax.grid(True, which="both", axis="x", alpha=0.3)
    ax.legend(fontsize=9)
    fig.tight_layout()
    return fig


def transient(plt, ranked: Results):
    """Peak torque and the time to stay within 1 deg, as points on axes that start where the data does; the compared
    controller in its own colour."""
    fig, axs = plt.subplots(1, 2, figsize=(12, 0.9 + 0.42 * len(ranked) + 1.0), sharey=True)
    for i, r in enumerate(ranked):
        tr = r.get("transient") or {}
        _point(axs[0], _value(tr.get("peak_torque_Nm")), i, r)
        _point(axs[1], _value(tr.get("band_entry_s")), i, r)
    axs[0].set_xscale("log")
    axs[0].set_xlabel("peak |tau| over 0-2 s, smaller is gentler [N.m]")
    _from_zero(axs[1], [_value((r.get("transient") or {}).get("band_entry_s")) for r in ranked])
    axs[1].set_xlabel("time to stay within 1 deg, smaller is faster [s]")
    for ax in axs:
        _controller_axis(ax, ranked, ax is axs[0])
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------------------------- Markdown


def _status(r: dict[str, Any]) -> str:
    nom = r.get("nominal") or {}
    if nom.get("status") != "ok":
        what = (
            "stalled" if "timeout" in str(nom.get("error")) else ("crashed" if "signal" in str(nom.get("error")) else "stopped")
        )
        at = f" at {fmt(nom['fail_time_s'])} s" if nom.get("fail_time_s") is not None else ""
        return f"{what}{at}: {nom.get('error')}"
    if nom.get("diverged"):
        return "diverged (nominal)"
    return "complete" if r.get("complete") else "incomplete"


# ------------------------------------------------------------------------------ the ranking, explained


def delay_text(r: dict[str, Any]) -> str:
    """The delay margin in samples and ms, '>= ' when every point of the grid tracks (the margin is past its end)."""
    dm = r.get("delay_margin") or {}
    if not dm:
        return "-"
    n = dm.get("samples", "-")
    text = f"{n} sample{'' if n == 1 else 's'} ({fmt(dm.get('ms'))} ms)"
    return f">= {text}" if dm.get("beyond_grid") else text


def inertia_text(r: dict[str, Any]) -> str:
    """The range of the inertia scale that tracks, each end marked '<= ' or '>= ' when it is the grid's own end."""
    gm = r.get("gain_margin") or {}
    if not gm:
        return "-"
    lo = ("<= " if (gm.get("down") or {}).get("beyond_grid") else "") + fmt(gm.get("scale_min"))
    hi = (">= " if (gm.get("up") or {}).get("beyond_grid") else "") + fmt(gm.get("scale_max"))
    return f"{lo} to {hi}"


def torque_text(r: dict[str, Any]) -> str:
    """The smallest torque limit that tracks, '<= ' when the grid's lowest point still tracks."""
    tl = r.get("torque_limit") or {}
    if not tl:
        return "-"
    if tl.get("tau_max_Nm") is None:
        return "no limit tracks only"
    return ("<= " if tl.get("beyond_grid") else "") + f"{fmt(tl['tau_max_Nm'])} N.m"


def constraint_text(r: dict[str, Any]) -> str:
    """'yes', or 'no: ' and what of the constraint the controller misses (compare.missed)."""
    missed = r.get("constraint_missed") or []
    return "yes" if not missed else "no: " + "; ".join(missed)


RANKING_HEADER = ["rank", "controller", "meets the constraint", "worst draw [deg]", "nominal [deg]"]


def ranking_rows(ranked: Results, bold: bool = True) -> list[list[Any]]:
    """The ranking's own columns, in its order: the constraint first, then the worst draw, then the nominal RMSE."""
    return [
        [
            r.get("rank"),
            f"**{r['label']}**" if bold and not r.get("builtin") else r["label"],
            constraint_text(r),
            (r.get("monte_carlo") or {}).get("worst_rmse_deg"),
            (r.get("nominal") or {}).get("steady_rmse_deg"),
        ]
        for r in ranked
    ]


def _deg(x: Any) -> str:
    return f"{fmt(x)} deg"


def ranking_sentence(ranked: Results) -> str:
    """One sentence: why the compared controller ranks where it does (the constraint, then the worst draw), and where
    the nominal steady RMSE alone would put it."""
    mine = next(r for r in ranked if not r.get("builtin"))
    n, k = len(ranked), mine["rank"]
    head = f"{mine['label']} ranks {k} of {n}"
    meeting = [r for r in ranked if not r.get("constraint_missed")]
    if not mine.get("complete"):
        return f"{head}: its nominal run did not complete and track ({_status(mine)}), so it has no other figure."
    nominal = (mine.get("nominal") or {}).get("steady_rmse_deg")
    by_nominal = 1 + sum(
        1
        for r in ranked
        if (r.get("nominal") or {}).get("steady_rmse_deg") is not None
        and r is not mine
        and r["nominal"]["steady_rmse_deg"] < nominal
    )
    alone = f"; by its nominal steady RMSE alone ({_deg(nominal)}) it would rank {by_nominal}" if by_nominal != k else ""
    if mine.get("constraint_missed"):
        why = "; ".join(mine["constraint_missed"])
        return f"{head}: it misses the constraint ({why}), so it comes after the {len(meeting)} that meet it{alone}."
    worst = (mine.get("monte_carlo") or {}).get("worst_rmse_deg")
    ahead = [r for r in meeting if r["rank"] < k]
    if len(meeting) == 1:
        where = f"is the only one that does (its worst draw: {_deg(worst)})"
    elif not ahead:
        where = f"its worst draw, {_deg(worst)}, is the smallest of the {len(meeting)} that meet it"
    else:
        better = ", ".join(f"{r['label']} {_deg((r.get('monte_carlo') or {}).get('worst_rmse_deg'))}" for r in ahead[:3])
        where = f"its worst draw, {_deg(worst)}, comes after {better}{' and others' if len(ahead) > 3 else ''}"
    return f"{head}: it meets the constraint and {where}{alone}."


def console_table(header: list[str], rows: list[list[Any]]) -> list[str]:
    """A plain-text table for the terminal: columns padded to their widest cell, numbers through fmt()."""
    cells = [[fmt(c) if not isinstance(c, str) else c for c in row] for row in [header, *rows]]
    widths = [max(len(row[i]) for row in cells) for i in range(len(header))]
    return ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in cells]


SUMMARY_HEADER = [
    "rank",
    "controller",
    "meets the constraint",
    "worst draw [deg]",
    "nominal steady RMSE [deg]",
    "draws tracked",
    "delay margin",
    "inertia scale",
    "torque limit",
    "status",
]


def noise_table(ranked: Results) -> str:
    """Steady RMSE and torque chatter of every controller at each noise level."""
    rows = []
    imu = False
    for r in ranked:
        for lv in (r.get("noise") or {}).get("levels") or []:
            if "gyro_noise" in lv:  # the realistic loop's: an IMU preset, its densities times a factor
                imu = True
                noise = [f"{lv['imu']} x {lv['factor']:g}", lv["gyro_noise"]]
            else:
                noise = [lv["angle_std_rad"], lv["rate_std_rad_s"]]
            rows.append([r["label"], lv["level"], *noise, lv["steady_rmse_deg"], lv["chatter_Nm"]])
    head = ["IMU", "gyro noise density [rad/s0.5]"] if imu else ["attitude std [rad]", "rate std [rad/s]"]
    return table(["controller", "level", *head, "steady RMSE [deg]", "chatter [N.m]"], rows)


def _shown(x: Any) -> str:
    return x if isinstance(x, str) else fmt(x)


def varying_table(header: list[str], rows: list[list[Any]], keep: int = 1) -> str:
    """A table without the columns (after the first `keep`) that hold one value in every row: that value is said once
    below it instead ("nominal chatter [N.m]: 0.012 for every controller")."""
    same = [i for i in range(keep, len(header)) if len(rows) > 1 and len({_shown(r[i]) for r in rows}) == 1]
    kept = [i for i in range(len(header)) if i not in same]
    text = table([header[i] for i in kept], [[r[i] for i in kept] for r in rows])
    notes = [f"{header[i]}: {_shown(rows[0][i])} for every controller" for i in same]
    return text + ("\n\n" + "; ".join(notes) + "." if notes else "")


def transient_table(ranked: Results) -> str:
    """Peak torque over the first 2 s, the time from which every axis stays within 1 deg, the nominal chatter (a column
    the same for every controller said once instead)."""
    return varying_table(
        ["controller", "peak torque 0-2 s [N.m]", "within 1 deg from [s]", "nominal chatter [N.m]"],
        [
            [
                r["label"],
                (r.get("transient") or {}).get("peak_torque_Nm"),
                (r.get("transient") or {}).get("band_entry_s"),
                (r.get("nominal") or {}).get("chatter_Nm"),
            ]
            for r in ranked
        ],
    )


def summary_rows(ranked: Results) -> list[list[Any]]:
    rows = []
    for r in ranked:
        mc = r.get("monte_carlo") or {}
        rows.append(
            [
                *ranking_rows([r])[0],
                f"{mc.get('tracked', '-')}/{mc.get('draws', '-')}",
                delay_text(r),
                inertia_text(r),
                torque_text(r),
                _status(r),
            ]
        )
    return rows


def markdown(ranked: Results, info: dict[str, Any], figs: dict[str, dict]) -> str:
    """The report: summary (ranking) first, then each figure with its table, the definitions and provenance."""
    cfg = info["config"]
    mine = next(r for r in ranked if not r.get("builtin"))
    parts = [f"# Controller comparison: {info['compared']}"]
    parts.append("## Summary")
    parts.append(
        f"{info['compared']} ranks **{mine['rank']} of {len(ranked)}** on the {info['battery']} battery "
        f"({fmt(cfg['stop'])} s runs of the paper scenario at {fmt(cfg['step'] * 1000)} ms, {cfg['draws']} Monte Carlo draws). "
        f"Ranking: {info['rule']}. Its status: {_status(mine)}."
    )
    parts.append(table(SUMMARY_HEADER, summary_rows(ranked)))
    parts.append(ranking_sentence(ranked))
    if info.get("mapping"):
        pairs = ", ".join(f"{k} = {v}" for k, v in info["mapping"].items())
        parts.append(f"{info['compared']} entered with a variable map (the interface's name = the FMU's): {pairs}.")
    if info["unchecked_units"]:
        parts.append(
            f"{info['compared']} declares no unit for {', '.join(info['unchecked_units'])}: taken as the interface's units."
        )
    parts.append("## Noise sensitivity")
    parts.append(noise_table(ranked))
    parts.append("## Transient")
    parts.append(transient_table(ranked))
    parts.extend(figure_lines(figs))
    parts.append("## How each figure is found")
    parts.append(definitions(cfg))
    parts.append("## Probes")
    parts.append(probes_section(ranked))
    parts.append("## Provenance")
    parts.append(
        table(
            ["controller", "FMU", "sha256", "cache key"],
            [[r["label"], f"`{r.get('fmu')}`", f"`{r.get('sha256', '')[:16]}`", f"`{r.get('identity')}`"] for r in ranked],
        )
    )
    parts.append(
        f"FMUs of the loop: {info['fmus']}. {info['cached']} batteries came from the cache; {info['runs']} runs were made "
        f"in {fmt(info['wall_s'])} s of wall time."
    )
    return "\n\n".join(parts) + "\n"


def figure_lines(figs: dict[str, dict], level: int = 2, title: str = "Figures") -> list[str]:
    """The figures section: a heading of this level, then each figure with its caption."""
    return ["#" * level + " " + title, *(f"![{f['caption']}]({f['file']})\n\n*{f['caption']}*" for f in figs.values())]


def definitions(cfg: dict[str, Any], probes: str = "below") -> str:
    """How each figure is found, as a list; `probes`: where the report lists every probe."""
    per = cfg["octave_steps"]
    return "\n".join(
        [
            f"- *Steady RMSE*: the largest RMSE of roll, pitch and yaw (true attitude minus reference) over the steady "
            f"windows 2-40 s and 42-80 s, as far as the {fmt(cfg['stop'])} s run reaches.",
            f"- *Tracks*: the run completes, the attitude error stays below {fmt(R.DIVERGED_DEG)} deg in the steady windows, "
            f"and the steady RMSE is at most {fmt(cfg['factor'])} x the nominal one.",
            f"- *Delay margin*: the largest ActuatorModel delay (whole samples; the estimators fed the commanded torque) that "
            f"tracks, by bisection on 0 to {cfg['max_delay']} samples.",
            f"- *Inertia scale* (gain margin on the control effectiveness 1/J): the largest and smallest common scale of the six "
            f"true inertias that tracks, by bisection on 2^(i/{per}) up to {fmt(cfg['max_scale'])}x either way.",
            f"- *Torque limit*: the smallest symmetric saturation that tracks, by bisection on {fmt(R.TORQUE_TOP)} N.m x "
            f"2^(-i/{per}) down to {fmt(cfg['min_torque'])} N.m.",
            "- *Noise*: white SensorModel noise (seed 1) at three levels; *chatter* is the largest over the steady windows "
            "and axes of the RMS of the commanded torque's increment.",
            "- *Transient*: peak |tau| over 0-2 s and the time from which every axis stays within 1 deg (nominal run).",
            "- *Monte Carlo*: the draws of scenarios/sweeps/monte_carlo.toml (inertia +-30 % per axis, disturbance amplitude "
            "0.1-0.4 N.m and frequency 0.5-2 rad/s).",
            f"- A bisection assumes tracking is monotone along its grid; every probe is listed {probes}.",
        ]
    )


def probes_section(ranked: Results) -> str:
    rows = []
    for r in ranked:
        for name, part in (
            ("delay", r.get("delay_margin")),
            ("inertia up", (r.get("gain_margin") or {}).get("up")),
            ("inertia down", (r.get("gain_margin") or {}).get("down")),
            ("torque limit", r.get("torque_limit")),
        ):
            for p in (part or {}).get("probes", []):
                outcome = "tracks" if p["tracks"] else (p["status"] if p["status"] != "ok" else "does not track")
                rows.append([r["label"], name, p["value"], outcome, p["steady_rmse_deg"], p.get("fail_time_s")])
    return table(["controller", "figure", "grid value", "outcome", "steady RMSE [deg]", "stopped at [s]"], rows)
