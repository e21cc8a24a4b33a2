"""The comparison at matched robustness: each built-in controller's free gain tuned under one constraint, with one
robust objective, and the trade-off over the gain (Pareto fronts); the matched bandwidth of the USDE and the ESO.

- *Free gain* (the registry's `free_gain`, FREE_GAINS here): the one gain of each controller that sets its
  estimator's speed, on a grid around its default (k of the two USDE-based controllers, omega0 of the ESO, Gamma_w of
  the RBF network, Gamma of adaptive only).
- *Constraint*, the same for all: delay margin >= MIN_DELAY samples (2 ms at 1 ms: the loop at that delay tracks;
  robustness.py's criterion), every Monte Carlo draw completes and tracks, and the torque chatter at the mid noise
  level within the budget. The budget is the chatter of the paper's method at its defaults at that level
  (BUDGET_REFERENCE), measured in the same run set: no controller may chatter more than the published design.
- *Objective*: the worst steady RMSE over the Monte Carlo draws. The tuned gain is the eligible grid point with the
  smallest objective; when it lies on the grid's edge the grid is extended by EXTEND steps that way (at most
  MAX_EXTENSIONS times), and the report says so.
- *Pareto fronts*: per controller over its gain, (delay margin, nominal steady RMSE) and (chatter at mid noise, nominal
  steady RMSE); a point is on the front when no other point of the same controller is at least as good in both and
  better in one.
- *Matched bandwidth*: on the nominal plant the ESO with omega0 behaves like the USDE with k = 2/omega0, so the USDE
  at k = 2/100 s stands beside the ESO at its default omega0 = 100 rad/s.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Generator
from pathlib import Path
from typing import Any

from fmu_src.control.controllers import CONTROLLERS

from ..cosim.scenario import Scenario
from ..report.format import fmt
from ..sweeps.batch import Batches
from . import robustness as R

# Each controller's free gain and its grid, from its registry entry (ControllerKind.free_gain).
FREE_GAINS: dict[str, tuple[str, tuple[float, ...]]] = {m: (k.free_gain.name, k.free_gain.grid) for m, k in CONTROLLERS.items()}
VERSION = 1  # of this module's definitions (point, eligible, tuned, the extensions): part of the cache key
MIN_DELAY = 2  # samples
BUDGET_REFERENCE = "AdaptiveUSDEController"
MID = R.NOISE_LEVELS[1]
EXTEND = 2.0  # the factor of one grid extension
MAX_EXTENSIONS = 2
MATCHED_BANDWIDTH = (("USDEController", 2.0 / 100.0), ("ESOController", 100.0))

Batch = Generator[list[Scenario], list[dict[str, Any]], Any]


def point(subject: R.Subject, config: R.Config) -> Batch:
    """One grid point: the nominal run, the delay margin (bisection), the draws and the mid-level noise run."""
    (res,) = yield [R.loop(subject, config, name="nominal")]
    out: dict[str, Any] = {"nominal": R.outcome(res)}
    nominal = R.steady_rmse(res)
    if nominal is None or R.diverged(res):
        return out

    def noise() -> Batch:
        (r,) = yield [R.noise_run(subject, config, MID[0])]
        return R.outcome(r)

    parts = {"delay": R.delay_margin(subject, config, nominal), "mc": R.monte_carlo(subject, config, nominal), "noise": noise()}
    got = yield from R.lockstep(parts)
    out["delay_margin_samples"] = got["delay"]["samples"]
    out["delay_margin_ms"] = got["delay"]["ms"]
    out["monte_carlo"] = got["mc"]
    out["chatter_mid_Nm"] = got["noise"]["chatter_Nm"]
    return out


def eligible(p: dict[str, Any], budget: float | None) -> list[str]:
    """Why a grid point misses the constraint (empty: it meets it)."""
    mc = p.get("monte_carlo")
    if mc is None:
        return ["the nominal run fails"]
    why = []
    if p["delay_margin_samples"] < MIN_DELAY:
        why.append(f"delay margin {p['delay_margin_samples']} < {MIN_DELAY} samples")
    if mc["tracked"] < mc["draws"]:
        why.append(f"{mc['draws'] - mc['tracked']} of {mc['draws']} draws do not track")
    chatter = p.get("chatter_mid_Nm")
    if budget is not None and (chatter is None or chatter > budget):
        why.append(f"chatter {fmt(chatter)} N.m over the budget {fmt(budget)} N.m")
    return why


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points (x to maximise, y to minimise) that no other point dominates."""
    front = []
    for i, (x, y) in enumerate(points):
        if any((x2 >= x and y2 <= y) and (x2 > x or y2 < y) for j, (x2, y2) in enumerate(points) if j != i):
            continue
        front.append(i)
    return front


def controller(model: str, kind: str, config: R.Config, fmu_dir: Path | None = None) -> Batch:
    """The grid of one controller's free gain, every point in lockstep: {gain, points by value, extensions}."""
    name, grid = FREE_GAINS[model]
    got = yield from R.lockstep({str(v): _one(model, kind, config, name, v, fmu_dir) for v in grid})
    return {"gain": name, "points": {v: got[str(v)] for v in grid}, "extensions": []}


def tuned(entry: dict[str, Any], budget: float | None) -> dict[str, Any]:
    """The eligible point with the smallest worst-draw RMSE, whether it lies on the grid's edge, every point's reasons."""
    values = sorted(entry["points"])
    reasons = {v: eligible(entry["points"][v], budget) for v in values}
    ok = [v for v in values if not reasons[v]]
    best = min(ok, key=lambda v: entry["points"][v]["monte_carlo"]["worst_rmse_deg"]) if ok else None
    edge = best is not None and best in (values[0], values[-1]) and len(values) > 1
    return {"best": best, "at_edge": edge, "reasons": {str(v): r for v, r in reasons.items()}}


def run_matched(kind: str, config: R.Config, batches: Batches, fmu_dir: Path | None = None) -> dict[str, Any]:
    """Every controller's grid (in lockstep), the budget from the reference's default point, the tuned gains, the
    edge extensions, the Pareto fronts and the matched-bandwidth pair (the FMUs of `kind`, or from `fmu_dir`)."""
    return R.drive(matched(kind, config, fmu_dir), batches)


def matched(kind: str, config: R.Config, fmu_dir: Path | None = None) -> Batch:
    """run_matched as a coroutine of batches (robustness.battery's form), so that it can advance in lockstep with the
    batteries: the same runs, fewer rounds."""
    entries = yield from R.lockstep({m: controller(m, kind, config, fmu_dir) for m in FREE_GAINS})
    ref_name, _ = FREE_GAINS[BUDGET_REFERENCE]
    default = _default(BUDGET_REFERENCE, ref_name)
    budget = entries[BUDGET_REFERENCE]["points"].get(default, {}).get("chatter_mid_Nm")
    for _ in range(MAX_EXTENSIONS):
        grow = {}
        for m, e in entries.items():
            t = tuned(e, budget)
            if t["at_edge"]:
                vals = sorted(e["points"])
                new = t["best"] * (EXTEND if t["best"] == vals[-1] else 1.0 / EXTEND)
                grow[m] = new
        if not grow:
            break
        more = yield from R.lockstep({m: _one(m, kind, config, entries[m]["gain"], v, fmu_dir) for m, v in grow.items()})
        for m, v in grow.items():
            entries[m]["points"][v] = more[m]
            entries[m]["extensions"].append(v)
    out: dict[str, Any] = {"budget_Nm": budget, "budget_reference": BUDGET_REFERENCE, "min_delay_samples": MIN_DELAY}
    out["controllers"] = {}
    for m, e in entries.items():
        t = tuned(e, budget)
        vals = sorted(e["points"])
        pts = [e["points"][v] for v in vals]
        nominal = [(p.get("nominal") or {}).get("steady_rmse_deg") for p in pts]
        fronts = {}
        for key, xs in (
            ("delay", [p.get("delay_margin_ms") for p in pts]),
            ("chatter", [-(p.get("chatter_mid_Nm") or math.inf) for p in pts]),
        ):
            idx = [i for i in range(len(vals)) if xs[i] is not None and nominal[i] is not None]
            front = pareto([(xs[i], nominal[i]) for i in idx])
            fronts[key] = [vals[idx[i]] for i in front]
        out["controllers"][m] = {
            "gain": e["gain"],
            "points": {str(v): e["points"][v] for v in vals},
            "extensions": e["extensions"],
            "pareto": fronts,
            **t,
        }
    out["matched_bandwidth"] = [
        {"controller": m, "gain": FREE_GAINS[m][0], "value": v, **out["controllers"][m]["points"].get(str(v), {})}
        for m, v in MATCHED_BANDWIDTH
    ]
    return R.finite(out)


def identity(subjects: list[R.Subject], config: R.Config) -> str:
    """The cache key of a matched comparison: the five loops' battery keys (every FMU's sha256), the battery's
    configuration and every definition of this module."""
    h = hashlib.sha256()
    for s in subjects:
        h.update(s.identity(config).encode())
    definitions = [VERSION, FREE_GAINS, MIN_DELAY, BUDGET_REFERENCE, MID, EXTEND, MAX_EXTENSIONS, MATCHED_BANDWIDTH]
    h.update(json.dumps(definitions, sort_keys=True).encode())
    return "matched-" + h.hexdigest()[:32]


def _one(model: str, kind: str, config: R.Config, name: str, value: float, fmu_dir: Path | None = None) -> Batch:
    """One grid point of a built-in controller with its free gain at `value`."""
    sub = dataclasses.replace(R.builtin(model, kind, fmu_dir), parameters={name: value})
    return (yield from point(sub, config))


def _default(model: str, name: str) -> float:
    """The registry's default of a controller's parameter."""
    return CONTROLLERS[model].default(name)
