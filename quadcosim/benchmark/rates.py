"""The controller's sampling rate as a dimension of the robustness battery (issue 27, item 6).

Flight controllers run their attitude loop at 250 Hz to 1 kHz. The battery runs each controller with its own
communication step 1/rate (cosim.master's multi-rate loop: the controller steps at its instants with that step,
on measurements sampled there, and the plant holds its torque in between), while the plant, the reference, the
sensor and the actuator keep the battery's step (1 ms). Every figure keeps its definition: a delay is counted in
the actuator's or sensor's samples (1 ms), the chatter is the RMS of the torque's increment per 1 ms row (a
controller at 250 Hz changes its torque every fourth row). At the plant's rate the battery is the single-rate one,
bit for bit, with the same cache keys.

`rankings_at` reads the rankings of one rate from its batteries (at the defaults, compare.RULE), its grid comparison
(benchmark.matched) and its continuous tunings (benchmark.tuning, when run); `summary` sets them side by side over
the rates with each controller's place and every pairwise ordering that changes from one rate to the next.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from fmu_src.control.controllers import CONTROLLERS

from ..cosim.master import period
from ..errors import UsageError
from ..report.format import fmt, table
from . import robustness as R
from .compare import rank_key
from .tuning_report import TIE, grid_objectives, tuned_objectives

RATES_DEFAULT = (1000.0, 500.0, 250.0)  # Hz: `quadcosim robustness --controller-rates 1000,500,250`
TITLES = {
    "defaults": "at the defaults (the constraint met first, then the worst draw's steady RMSE)",
    "grid": "matched robustness on the grid (worst draw at the tuned grid point)",
    "delay-samples": "continuous tuning, delay-samples constraint",
    "flight": "continuous tuning, flight constraint",
}

Key = tuple[int, float]  # (0 when the controller meets the ranking's constraint, else 1; its figure, lower is better)


def parse_rates(text: str, config: R.Config, option: str = "--controller-rates") -> tuple[float, ...]:
    """Comma-separated rates in Hz, fastest first after sorting, each one whose period is a whole multiple of the
    battery's step dividing its runs (else one UsageError naming the option and the rate)."""
    rates = []
    for item in (x.strip() for x in text.split(",")):
        try:
            hz = float(item)
        except ValueError:
            raise UsageError(f"{option} {text}: {item!r} is not a rate in Hz (e.g. 1000,500,250)") from None
        if not (math.isfinite(hz) and hz > 0):
            raise UsageError(f"{option} {text}: {item!r}: a rate must be > 0 Hz")
        try:
            period(1.0 / hz, config.step, config.stop)
        except ValueError as exc:
            raise UsageError(f"{option} {text}: {item} Hz, a controller step of {exc}") from None
        rates.append(hz)
    if len(set(rates)) != len(rates):
        raise UsageError(f"{option} {text}: a rate is given twice")
    return tuple(sorted(rates, reverse=True))


def at_rate(config: R.Config, hz: float) -> R.Config:
    """The battery's configuration with the controller at `hz` (the single-rate one at the plant's rate)."""
    own = 1.0 / hz
    same = period(own, config.step, config.stop) == 1
    return dataclasses.replace(config, controller_step=None if same else own)


def rankings_at(batteries: list[dict[str, Any]], matched: dict[str, Any], tuned: dict[str, Any] | None) -> dict[str, dict]:
    """The rankings of one rate, each {model: Key}: at the defaults (compare.rank_key), on the grid, and under each
    continuous tuning in `tuned`; a controller without a figure (no eligible gain) is left out."""
    out: dict[str, dict[str, Key]] = {"defaults": {}}
    for b in batteries:
        group, worst, _ = rank_key(b)
        out["defaults"][b["model"]] = (group, worst)
    out["grid"] = {m: (0, v) for m, v in grid_objectives(matched).items()}
    for name in ("delay-samples", "flight"):
        if tuned and name in tuned:
            out[name] = {m: (0, v) for m, v in tuned_objectives(tuned[name]).items()}
    return out


def tuned_gains(matched: dict[str, Any], tuned: dict[str, Any] | None) -> dict[str, dict[str, dict[str, float]]]:
    """The gains each matched ranking tuned at one rate: {"grid": {model: {gain: value}}, "delay-samples": ...,
    "flight": ...}; a controller without an eligible point has none."""
    out: dict[str, dict[str, dict[str, float]]] = {"grid": {}}
    for m, c in matched.get("controllers", {}).items():
        if c.get("best") is not None:
            out["grid"][m] = {c["gain"]: float(c["best"])}
    for name in ("delay-samples", "flight"):
        if tuned and name in tuned:
            out[name] = {m: dict(r["gains"]) for m, r in tuned[name].items() if isinstance(r, dict) and r.get("gains")}
    return out


def _relation(a: Key, b: Key) -> str:
    """ "ahead of", "behind" or "tied with": by the group first, then the figure within TIE."""
    if a[0] != b[0]:
        return "ahead of" if a[0] < b[0] else "behind"
    x, y = a[1], b[1]
    if x == y or (math.isfinite(x) and math.isfinite(y) and abs(x - y) <= TIE * min(x, y)):
        return "tied with"
    return "ahead of" if x < y else "behind"


def places(keys: dict[str, Key]) -> dict[str, int]:
    """Each controller's place: 1 + how many are strictly ahead of it."""
    return {m: 1 + sum(_relation(keys[o], k) == "ahead of" for o in keys if o != m) for m, k in keys.items()}


def order(keys: dict[str, Key]) -> str:
    """The ranking in words, best first, ties joined by "=", the controllers that miss the constraint after "|"."""
    ms = sorted(keys, key=lambda m: (keys[m][0], keys[m][1]))
    text = ""
    for i, m in enumerate(ms):
        if i:
            prev = keys[ms[i - 1]]
            text += " = " if _relation(keys[m], prev) == "tied with" else (" | " if keys[m][0] != prev[0] else ", ")
        text += CONTROLLERS[m].label
    return text or "none"


def moves(before: dict[str, Key], after: dict[str, Key]) -> list[str]:
    """Every pairwise ordering that differs between two rates' rankings, and who drops out or comes in, as sentences."""
    out = []
    both = [m for m in CONTROLLERS if m in before and m in after]
    for i, a in enumerate(both):
        for b in both[i + 1 :]:
            x, y = _relation(before[a], before[b]), _relation(after[a], after[b])
            if x != y:
                out.append(f"{CONTROLLERS[a].label} was {x} {CONTROLLERS[b].label}, now {y} it")
    out += [f"{CONTROLLERS[m].label} has no figure any more" for m in CONTROLLERS if m in before and m not in after]
    out += [f"{CONTROLLERS[m].label} has a figure now" for m in CONTROLLERS if m in after and m not in before]
    return out


def summary(by_rate: dict[float, dict[str, dict[str, Key]]], gains: dict[float, dict] | None = None) -> dict[str, Any]:
    """The rankings side by side over the rates (fastest first): per ranking, per rate its order, each controller's
    place and figure, the gains it was tuned to (`gains` by rate: tuned_gains); and the orderings that change from
    each rate to the next (robustness.json's `rates`)."""
    rates = sorted(by_rate, reverse=True)
    names = [n for n in TITLES if all(n in by_rate[r] for r in rates)]
    out: dict[str, Any] = {"rates_hz": rates, "rankings": []}
    gains = gains or {}
    for name in names:
        per = {r: by_rate[r][name] for r in rates}
        entry = {"name": name, "title": TITLES[name], "by_rate": {}, "moves": []}
        for r in rates:
            keys = per[r]
            figures = {m: {"value": None if math.isinf(k[1]) else k[1], "meets": k[0] == 0} for m, k in keys.items()}
            entry["by_rate"][f"{r:g}"] = {"order": order(keys), "places": places(keys), "figures": figures}
            if name in gains.get(r, {}):
                entry["by_rate"][f"{r:g}"]["gains"] = gains[r][name]
        for r1, r2 in zip(rates, rates[1:], strict=False):
            entry["moves"].append({"from_hz": r1, "to_hz": r2, "changed": moves(per[r1], per[r2])})
        out["rankings"].append(entry)
    return out


def section(s: dict[str, Any]) -> list[str]:
    """The Markdown of `summary`: per ranking, a table of each controller's figure and place at every rate, the
    orders, and the orderings that move from one rate to the next."""
    rates = [f"{r:g}" for r in s["rates_hz"]]
    parts = [
        f"The battery with the controller at {', '.join(rates)} Hz (its own communication step, holding its torque "
        "between its instants), the plant, reference, sensor and actuator at 1 kHz. Figures: worst steady RMSE over "
        f"the draws, deg (place; * misses the constraint, - no figure: a run failed or diverged; ties within {fmt(100 * TIE)} %)."
    ]
    for entry in s["rankings"]:
        rows = []
        for m in CONTROLLERS:
            row: list[Any] = [CONTROLLERS[m].label]
            for r in rates:
                at = entry["by_rate"][r]
                f = at["figures"].get(m)
                row.append("none eligible" if f is None else f"{fmt(f['value'])}{'' if f['meets'] else '*'} ({at['places'][m]})")
            rows.append(row)
        parts += [f"### Ranking {entry['title']}", table(["controller", *[f"{r} Hz" for r in rates]], rows)]
        parts += [f"- {r} Hz: {entry['by_rate'][r]['order']}" for r in rates]
        parts += _gains_lines(entry, rates)
        for mv in entry["moves"]:
            said = "; ".join(mv["changed"]) if mv["changed"] else "no ordering changes"
            parts.append(f"From {fmt(mv['from_hz'])} Hz to {fmt(mv['to_hz'])} Hz: {said}.")
    return parts


def _gains_lines(entry: dict[str, Any], rates: list[str]) -> list[str]:
    """The tuned gains of a matched ranking, one line per controller over the rates (none for the defaults)."""
    if not any("gains" in entry["by_rate"][r] for r in rates):
        return []

    def text(g: dict[str, float] | None) -> str:
        return ", ".join(f"{k} = {fmt(v)}" for k, v in g.items()) if g else "none eligible"

    lines = []
    for m in CONTROLLERS:
        at = [f"{r} Hz: {text(entry['by_rate'][r].get('gains', {}).get(m))}" for r in rates]
        lines.append(f"Tuned gains of {CONTROLLERS[m].label}: " + "; ".join(at) + ".")
    return lines
