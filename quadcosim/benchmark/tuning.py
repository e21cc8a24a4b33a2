"""Continuous tuning of the built-in controllers under one constraint (docs/benchmark.md, "Tuning").

- *Gains*: each controller's free gain of its registry entry (`free_gain`), for the paper's method its three
  (k, Gamma and the lower projection bound theta_min, one value on all three axes), and for the controllers that fly
  a pair (the free gain and a second gain over 1/8 to 8x its default): TUNED_GAINS.
- *Constraints* (CONSTRAINTS): `flight`, the default, a flight-control engineer's: on the nominal plant and on every
  Monte Carlo draw, at both inertias and on every axis (loop at a time), the continuous delay margin >= 2 ms, the gain
  margin >= 6 dB, the phase margin >= 45 deg and the disk margin >= 0.67 (+-6 dB together with +-36.9 deg), every
  draw tracking (relative and absolute criteria); `delay-samples`, today's: a delay margin of at least 2 whole samples
  on the nominal plant (the loop tracks at 1 and 2 samples), every draw tracks, and the mean chatter at the mid noise
  level over the seeds within the budget (the paper's method's at its defaults).
- *Objective*: the worst steady RMSE over the draws (`objective_deg`).
- *One gain*: the objective improves towards the constraint's boundary (the assumption of docs/design.md, checked on
  every evaluated point and reported): from the default, the direction that improves is found, the gain is doubled
  (or halved) that way until the constraint fails (the bracket), then the bracket is bisected on a log scale until
  its ends are within TOLERANCE (0.5 %); the tuned gain is the best feasible point evaluated (the boundary's side).
- *Several gains*: scipy's COBYQA (derivative-free, bounds and a nonlinear constraint) on the gains scaled to
  [0, 1] (log scale for the positive ones) from the defaults, minimising log10 of the objective subject to the
  constraint's smallest slack >= 0; the best feasible point it evaluated is the tuned one, with its record. From
  defaults whose nominal run fails (no slack to follow) it starts from a walk of the free gain (`start`).
- *Budget*: every controller gets at most BUDGET evaluations of (constraint, objective), each the same set of runs;
  a bisection stops at its tolerance first.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Generator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmu_src.control.controllers import CONTROLLERS, PAPER_METHOD

from ..cosim.scenario import Scenario
from . import margins as MG
from . import robustness as R

# Of this module's definitions: part of the cache key (2: the bisection keeps to the gain's range; 3: from an infeasible
# default it walks towards the neighbour nearer to feasibility; 4: the flying controllers' pairs by the optimiser, which
# starts from a walk of the free gain when the defaults' nominal run fails; 5: the margins less an unexcited reference
# run's spectra, benchmark/margins.py; 6: the classical margins from the response densified where they cross)
VERSION = 6
BUDGET = 24  # evaluations per controller
TOLERANCE = 0.005  # the bracket's relative width at the end of a bisection
MAX_DOUBLINGS = 6  # a bracket is looked for up to a factor 2^6 from the default
MID = R.NOISE_LEVELS[1]
BUDGET_REFERENCE = PAPER_METHOD.model_name

Probe = Generator[list[Scenario], list[dict[str, Any]], Any]


@dataclass(frozen=True)
class Constraint:
    """One constraint for all controllers (module docstring)."""

    name: str
    min_delay_ms: float = 2.0
    min_gain_db: float = 6.0
    min_phase_deg: float = 45.0
    min_disk: float = 0.67
    min_delay_samples: int = 2

    def describe(self) -> str:
        """The constraint in one sentence."""
        if self.name == "delay-samples":
            return (
                f"delay margin >= {self.min_delay_samples} whole samples on the nominal plant, every Monte Carlo draw "
                f"tracks, mean chatter at the {MID[0]} noise level within the budget"
            )
        return (
            f"on the nominal plant and every Monte Carlo draw, both inertias, every axis: continuous delay margin >= "
            f"{self.min_delay_ms:g} ms, gain margin >= {self.min_gain_db:g} dB, phase margin >= {self.min_phase_deg:g} "
            f"deg, disk margin >= {self.min_disk:g}; every draw tracks (relative and absolute criteria)"
        )


CONSTRAINTS = {"flight": Constraint("flight"), "delay-samples": Constraint("delay-samples")}


def constraint_of(tuned: dict[str, Any]) -> Constraint:
    """The constraint a set of tuning records was made under (their `bounds`)."""
    for rec in tuned.values():
        if isinstance(rec, dict) and rec.get("bounds"):
            return Constraint(**rec["bounds"])
    name = next((r["constraint"] for r in tuned.values() if isinstance(r, dict) and "constraint" in r), "flight")
    return CONSTRAINTS[name]


@dataclass(frozen=True)
class Gain:
    """A tuned gain: its name, its range, whether on a log scale; `theta_min` sets theta_min_x, _y and _z."""

    name: str
    lo: float
    hi: float
    log: bool = True

    def parameters(self, value: float) -> dict[str, float]:
        """The controller parameters this gain's value sets."""
        if self.name == "theta_min":
            return {f"theta_min_{a}": value for a in "xyz"}
        return {self.name: value}

    def scaled(self, value: float) -> float:
        """The value in [0, 1]."""
        if self.log:
            return math.log(value / self.lo) / math.log(self.hi / self.lo)
        return (value - self.lo) / (self.hi - self.lo)

    def unscaled(self, x: float) -> float:
        """The value of x in [0, 1]."""
        x = min(max(x, 0.0), 1.0)
        return self.lo * (self.hi / self.lo) ** x if self.log else self.lo + x * (self.hi - self.lo)


def _one(model: str) -> tuple[Gain, ...]:
    g = CONTROLLERS[model].free_gain
    return (Gain(g.name, g.grid[0] / 8.0, g.grid[-1] * 8.0),)


def _pair(model: str, other: str) -> tuple[Gain, ...]:
    """The registry's free gain on its one-gain range and a second gain over 1/8 to 8 times its default (log scale)."""
    d = CONTROLLERS[model].default(other)
    return (*_one(model), Gain(other, d / 8.0, d * 8.0))


TUNED_GAINS: dict[str, tuple[Gain, ...]] = {m: _one(m) for m in CONTROLLERS}
TUNED_GAINS[PAPER_METHOD.model_name] = (
    Gain("k", 0.0025 / 8, 0.04 * 8),
    Gain("Gamma", 1.0, 800.0),
    Gain("theta_min", 0.0, 1.0, False),
)
# The controllers that fly, over the pairs of issue 26 (docs/benchmark.md, "Continuous tuning"): the cascade's rate and
# attitude P scales, INDI's filter cutoff and attitude gain, the geometric law's k_R and k_Omega (`k_W`).
TUNED_GAINS["CascadePIDController"] = _pair("CascadePIDController", "att_p_scale")
TUNED_GAINS["INDIController"] = _pair("INDIController", "k_att")
TUNED_GAINS["GeometricController"] = _pair("GeometricController", "k_W")


def default(model: str, gain: Gain) -> float:
    """The registry's default of a tuned gain."""
    return CONTROLLERS[model].default("theta_min_x" if gain.name == "theta_min" else gain.name)


# ------------------------------------------------------------------------------------------------ one evaluation


def evaluate(subject: R.Subject, config: R.Config, constraint: Constraint, budget: float | None) -> Probe:
    """One point: the nominal run, the Monte Carlo draws, and the constraint's runs; {feasible, why, slack,
    objective_deg, margins (flight), ...}."""
    (res,) = yield [R.loop(subject, config, name="nominal")]
    nominal = R.steady_rmse(res)
    if nominal is None or R.diverged(res):
        # slack by part, as every other point's: the optimiser's constraint and `binding` read it so
        return {"feasible": False, "why": ["the nominal run fails"], "slack": {"nominal": -1.0}, "objective_deg": None}
    parts: dict[str, Probe] = {"mc": R.monte_carlo(subject, config, nominal)}
    if constraint.name == "flight":
        parts["margins"] = draw_margins(subject, config)
    else:
        parts["delay"] = _delays(subject, config, nominal, constraint.min_delay_samples)
        parts["noise"] = R.noise(subject, config, levels=(MID,))
    got = yield from R.lockstep(parts)
    out = {"nominal_rmse_deg": nominal, "monte_carlo": got["mc"], "objective_deg": got["mc"]["worst_rmse_deg"]}
    if constraint.name == "flight":
        out["margins"] = got["margins"]
        why, slack = judge_flight(out, constraint)
    else:
        out["delay_tracks"] = got["delay"]
        out["chatter_mid"] = got["noise"]["levels"][0]["chatter"]
        why, slack = judge_samples(out, constraint, budget)
    return {**out, "feasible": not why, "why": why, "slack": slack}


def _delays(subject: R.Subject, config: R.Config, nominal: float, n: int) -> Probe:
    results = yield [R.loop(subject, config, actuator={"delay": d}, name="delay") for d in range(1, n + 1)]
    return [R.tracks(r, nominal) for r in results]


def draw_margins(subject: R.Subject, config: R.Config, multiloop: bool = False) -> Probe:
    """The margins on the nominal plant and on every draw: {"nominal": margins, "draws": [margins, ...]} (the multi-loop
    disk margin only with `multiloop`: the constraint is loop at a time)."""
    plants = [None] + [R.mc_plant(subject, i) for i in range(config.draws)]
    got = yield from R.lockstep(
        {str(i): MG.measure(subject, config, plant, multiloop=multiloop) for i, plant in enumerate(plants)}
    )
    return {"nominal": got["0"], "draws": [got[str(i)] for i in range(1, len(plants))]}


FLIGHT_PARTS = (
    ("delay_margin_ms", "min_delay_ms", "delay margin", "ms"),
    ("gain_margin_db", "min_gain_db", "gain margin", "dB"),
    ("phase_margin_deg", "min_phase_deg", "phase margin", "deg"),
    ("disk_margin", "min_disk", "disk margin", ""),
)


def worst_margins(m: dict[str, Any]) -> dict[str, Any]:
    """Each margin at the worst of the nominal plant and the draws (both inertias, every axis), with where."""
    out: dict[str, Any] = {}
    cases = [("nominal", m["nominal"])] + [(f"draw {i}", d) for i, d in enumerate(m["draws"])]
    for field, *_ in FLIGHT_PARTS:
        best = None
        for where, one in cases:
            if one.get("error"):
                continue
            v = MG.worst(one, field)
            if v is not None and (best is None or v < best[0]):
                best = (v, where)
        out[field] = {"value": best[0], "at": best[1]} if best else {"value": None, "at": None}
    out["failed"] = [where for where, one in cases if one.get("error")]
    return out


def judge_flight(p: dict[str, Any], c: Constraint) -> tuple[list[str], dict[str, float]]:
    """Why a point misses the flight constraint, and each part's relative slack (>= 0: met)."""
    why, slack = [], {}
    w = worst_margins(p["margins"])
    p["worst_margins"] = w
    if w["failed"]:
        why.append(f"no margins for {', '.join(w['failed'])} (a run failed)")
        slack["runs"] = -1.0
    for field, bound, label, unit in FLIGHT_PARTS:
        v, need = w[field]["value"], getattr(c, bound)
        if v is None:
            if field != "gain_margin_db":  # no -180 deg crossing with |L| < 1 in the band: no finite upper gain margin
                why.append(f"no {label} measured")
                slack[label] = -1.0
            continue
        slack[label] = v / need - 1.0
        if v < need:
            why.append(f"{label} {v:.3g} {unit} < {need:g} {unit} at {w[field]['at']}".replace("  ", " "))
    mc = p["monte_carlo"]
    slack["draws track"] = 1.0 if mc["tracked_abs"] == mc["draws"] else mc["tracked_abs"] / mc["draws"] - 1.0
    if mc["tracked_abs"] < mc["draws"]:
        why.append(f"{mc['draws'] - mc['tracked_abs']} of {mc['draws']} draws do not track")
    return why, slack


def judge_samples(p: dict[str, Any], c: Constraint, budget: float | None) -> tuple[list[str], dict[str, float]]:
    """Why a point misses today's constraint, and each part's slack (>= 0: met; the chatter's relative headroom)."""
    why, slack = [], {}
    # pass/fail parts: a met one has slack 1 (it binds only by failing), a missed one the fraction it misses by
    slack["delay margin"] = 1.0 if all(p["delay_tracks"]) else -sum(not t for t in p["delay_tracks"]) / len(p["delay_tracks"])
    if not all(p["delay_tracks"]):
        why.append(f"delay margin < {c.min_delay_samples} samples")
    mc = p["monte_carlo"]
    slack["draws track"] = 1.0 if mc["tracked"] == mc["draws"] else mc["tracked"] / mc["draws"] - 1.0
    if mc["tracked"] < mc["draws"]:
        why.append(f"{mc['draws'] - mc['tracked']} of {mc['draws']} draws do not track")
    mean = (p.get("chatter_mid") or {}).get("mean")
    if budget is not None:
        slack["chatter budget"] = budget / mean - 1.0 if mean else -1.0
        if mean is None or mean > budget:
            why.append(f"mean chatter {mean if mean is None else f'{mean:.3g}'} N.m over the budget {budget:.3g} N.m")
    return why, slack


def binding(p: dict[str, Any], beyond: dict[str, Any] | None = None) -> str | None:
    """The part of the constraint that binds at the tuned point `p`: the parts the point just beyond the boundary
    misses (`beyond`, a bisection's failing end), else the part with the least slack at `p`."""
    if beyond is not None:
        missed = [k for k, v in (beyond.get("slack") or {}).items() if v < 0]
        if missed:
            return ", ".join(missed)
    slack = p.get("slack") or {}
    return min(slack, key=lambda k: slack[k]) if slack else None


# ---------------------------------------------------------------------------------------------------- the search


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-12)


@dataclass
class Search:
    """One controller's tuning: the subject at its defaults, the gains, and every point evaluated."""

    model: str
    base: R.Subject
    gains: tuple[Gain, ...]
    config: R.Config
    constraint: Constraint
    batches: Any
    budget: float | None
    points: list[dict[str, Any]] = dataclasses.field(default_factory=list)

    def at(self, values: dict[str, float]) -> dict[str, Any]:
        """The evaluation at these gains (from the record when evaluated before, to the last bits of a rescaling)."""
        for p in self.points:
            if p["gains"].keys() == values.keys() and all(_same(p["gains"][k], v) for k, v in values.items()):
                return p
        if len(self.points) >= BUDGET:  # the optimiser asks for its constraint beyond the budget: not evaluated
            return {
                "gains": dict(values),
                "n": None,
                "feasible": False,
                "why": ["beyond the budget"],
                "slack": {"budget": -1.0},
                "objective_deg": None,
            }
        params = {k: v for g in self.gains for k, v in g.parameters(values[g.name]).items()}
        sub = dataclasses.replace(self.base, parameters={**self.base.parameters, **params})
        p = R.drive(evaluate(sub, self.config, self.constraint, self.budget), self.batches)
        p = {"gains": dict(values), "n": len(self.points) + 1, **p}
        self.points.append(p)
        return p

    def best(self) -> dict[str, Any] | None:
        """The feasible point with the smallest objective."""
        ok = [p for p in self.points if p["feasible"] and p["objective_deg"] is not None]
        return min(ok, key=lambda p: p["objective_deg"]) if ok else None


def _score(p: dict[str, Any]) -> float:
    """The objective, feasible or not (which way the objective improves), inf without one."""
    return p["objective_deg"] if p["objective_deg"] is not None else math.inf


def _nearer(p: dict[str, Any]) -> tuple[bool, bool]:
    """How near a point is to feasibility: feasible, else its nominal run completes (a draw or a margin fails)."""
    return bool(p["feasible"]), p.get("nominal_rmse_deg") is not None


def bisection(s: Search) -> dict[str, Any]:
    """One gain to its constraint's boundary (module docstring), within the gain's range: {bracket, direction,
    monotone, edge (no boundary inside the range: the bracket's failing end is None)}."""
    (g,) = s.gains
    g0 = default(s.model, g)
    here, up, down = (s.at({g.name: v}) for v in (g0, min(g0 * 2.0, g.hi), max(g0 / 2.0, g.lo)))
    factor = 2.0 if _score(up) <= _score(down) else 0.5
    if not here["feasible"] and _nearer(up) != _nearer(down):
        # From an infeasible default the walk goes against `factor`: towards the neighbour nearer to feasibility (a
        # neighbour whose nominal run fails has no objective to say which way the objective improves).
        factor = 0.5 if _nearer(up) > _nearer(down) else 2.0
    ok, bad = (g0, None) if here["feasible"] else (None, g0)
    v = g0
    for _ in range(MAX_DOUBLINGS):
        if len(s.points) >= BUDGET or (ok is not None and bad is not None):
            break
        step = factor if ok is not None else 1.0 / factor
        if not g.lo <= v * step <= g.hi:
            break
        v *= step
        if s.at({g.name: v})["feasible"]:
            ok = v
        else:
            bad = v
    while ok is not None and bad is not None and abs(math.log(bad / ok)) > math.log1p(TOLERANCE) and len(s.points) < BUDGET:
        mid = math.sqrt(ok * bad)
        if s.at({g.name: mid})["feasible"]:
            ok = mid
        else:
            bad = mid
    return {
        "method": "bracket and bisection (log scale)",
        "direction": "up" if factor > 1 else "down",
        "bracket": [ok, bad],
        "edge": bad is None or ok is None,
        "range": [g.lo, g.hi],
        "monotone": monotone(s, g.name),
    }


def monotone(s: Search, name: str) -> bool:
    """Whether the feasible points' objective improves towards the boundary (sorted along the gain, it changes one
    way only)."""
    pts = sorted((p["gains"][name], p["objective_deg"]) for p in s.points if p["feasible"] and p["objective_deg"])
    diffs = [b[1] - a[1] for a, b in zip(pts, pts[1:], strict=False)]
    return all(d <= 0 for d in diffs) or all(d >= 0 for d in diffs)


def _slack(p: dict[str, Any]) -> float:
    """A point's smallest slack (its constraint's value for the optimiser)."""
    return float(min(p["slack"].values(), default=-1.0))


def _nearness(p: dict[str, Any]) -> tuple[bool, bool, float]:
    """How near a point is to feasibility, to choose the optimiser's start: feasible, its nominal run completes, and
    its smallest slack clipped at -1 (a negative phase margin of -177 deg is as far as "no margin measured")."""
    return bool(p["feasible"]), p.get("nominal_rmse_deg") is not None, max(_slack(p), -1.0)


def start(s: Search) -> tuple[dict[str, float], dict[str, Any] | None]:
    """The optimiser's start: the defaults, unless their nominal run fails (every slack then is -1 and tells the
    optimiser nothing); then a walk of the registry's free gain, the others at their defaults, from the default by
    doubling (or halving, when that neighbour is nearer to feasibility) until a point meets the constraint or the walk
    leaves the range (at most MAX_DOUBLINGS steps); the start is its point nearest to feasibility (`_nearness`). The
    walk's record, or None."""
    x = {g.name: default(s.model, g) for g in s.gains}
    if "nominal" not in s.at(x)["slack"]:
        return x, None
    g = next(g for g in s.gains if g.name == CONTROLLERS[s.model].free_gain.name)
    up, down = (s.at({**x, g.name: min(max(x[g.name] * f, g.lo), g.hi)}) for f in (2.0, 0.5))
    factor = 0.5 if _nearer(down) > _nearer(up) else 2.0
    v = x[g.name]
    for _ in range(MAX_DOUBLINGS):
        if not g.lo <= v * factor <= g.hi or len(s.points) >= BUDGET:
            break
        v *= factor
        if s.at({**x, g.name: v})["feasible"]:
            break
    walked = [p for p in s.points if all(p["gains"][k] == x[k] for k in x if k != g.name)]
    best = max(walked, key=_nearness)
    rec = {"gain": g.name, "direction": "up" if factor > 1 else "down", "points": [p["n"] for p in walked]}
    return dict(best["gains"]), {**rec, "from": best["n"]}


def optimiser(s: Search) -> dict[str, Any]:
    """Several gains by scipy's COBYQA within the budget (module docstring): its record."""
    import numpy as np
    from scipy.optimize import NonlinearConstraint, minimize

    def values(x: Any) -> dict[str, float]:
        return {g.name: g.unscaled(float(xi)) for g, xi in zip(s.gains, x, strict=True)}

    def f(x: Any) -> float:
        p = s.at(values(x))
        return math.log10(p["objective_deg"]) if p["objective_deg"] else 3.0

    def c(x: Any) -> float:
        return _slack(s.at(values(x)))

    first, walk = start(s)
    x0 = np.array([g.scaled(first[g.name]) for g in s.gains])
    # the start is evaluated already after a walk: COBYQA's first call reads it from the record
    maxfev = BUDGET if walk is None else BUDGET - len(s.points) + 1
    res = minimize(
        f,
        x0,
        method="COBYQA",
        bounds=[(0.0, 1.0)] * len(s.gains),
        constraints=[NonlinearConstraint(c, 0.0, np.inf)],
        options={"maxfev": maxfev, "initial_tr_radius": 0.15, "final_tr_radius": 1e-3},
    )
    logs = " and ".join(g.name for g in s.gains if g.log)
    origin = (
        "the defaults" if walk is None else f"point {walk['from']} of a walk of {walk['gain']} (the defaults' nominal run fails)"
    )
    return {
        "method": f"scipy.optimize.minimize(method='COBYQA'), gains scaled to [0, 1] (log for {logs}), from {origin}",
        "budget": BUDGET,
        "evaluations": len(s.points),
        "message": str(res.message),
        "ranges": {g.name: [g.lo, g.hi, "log" if g.log else "linear"] for g in s.gains},
        "start": first,
        "walk": walk,
    }


def tune(
    model: str,
    kind: str,
    config: R.Config,
    constraint: Constraint,
    batches: Any,
    budget: float | None,
    fmu_dir: Path | None = None,
) -> dict[str, Any]:
    """One controller tuned: its record for robustness.json's matched.<Model>."""
    s = Search(model, R.builtin(model, kind, fmu_dir), TUNED_GAINS[model], config, constraint, batches, budget)
    how = bisection(s) if len(s.gains) == 1 else optimiser(s)
    best = s.best()
    out: dict[str, Any] = {"constraint": constraint.name, "bounds": dataclasses.asdict(constraint), "how": how}
    out |= {"points": s.points, "evaluations": len(s.points)}
    if best is None:
        return {**out, "gains": None, "objective_deg": None, "binding": None}
    beyond = None
    if how.get("edge"):
        out["binding"] = "none inside the gain's range (the tuned gain is at its edge)"
    if "bracket" in how:
        out["bracket"] = how["bracket"]
        if how["bracket"][1] is not None and how["bracket"][0] is not None:
            beyond = s.at({s.gains[0].name: how["bracket"][1]})
    out |= {"gains": best["gains"], "objective_deg": best["objective_deg"], "tuned_point": best["n"]}
    out["at_edge"] = at_edge(s.gains, best["gains"])
    out.setdefault("binding", binding(best, beyond))
    return out


def at_edge(gains: tuple[Gain, ...], values: dict[str, float]) -> list[str]:
    """The gains whose tuned value lies within TOLERANCE of an end of its range (scaled): the optimum may lie beyond."""
    return [g.name for g in gains if min(g.scaled(values[g.name]), 1.0 - g.scaled(values[g.name])) <= TOLERANCE]


# ------------------------------------------------------------------------------------------- at the tuned gains


def at_tuned(subject: R.Subject, config: R.Config) -> Probe:
    """Every margin at the tuned gains: the frequency-domain ones (multi-loop too) on the nominal plant and every
    draw, each at its worst draw with both inertias; the time-domain delay margins (actuator and sensor side) on the
    nominal plant and on the draw with the smallest continuous delay margin."""
    m = yield from draw_margins(subject, config, multiloop=True)
    w = worst_margins(m)
    w["multiloop_disk_margin"] = _worst_multiloop(m)
    at = w["delay_margin_ms"]["at"]
    plant = R.mc_plant(subject, int(at.split()[1])) if at and at.startswith("draw") else None
    (res,) = yield [R.loop(subject, config, plant=plant, name="nominal")]
    ref = R.steady_rmse(res)
    time_domain: dict[str, Any] = {"plant": at or "nominal"}
    if ref is not None and not R.diverged(res):
        got = yield from R.lockstep({side: _delay_on(subject, config, ref, side, plant) for side in ("actuator", "sensor")})
        time_domain |= {side: {k: got[side][k] for k in ("samples", "ms", "first_failing", "feed")} for side in got}
    worst_phases = {f: _phases(m, w[f]["at"], f) for f, *_ in FLIGHT_PARTS}
    return {"worst": w, "at_worst_draw": worst_phases, "time_domain": time_domain, "feed": MG.FEED}


def _delay_on(subject: R.Subject, config: R.Config, nominal: float, side: str, plant: dict | None) -> Probe:
    """The delay margin of one side on the given plant (the battery's bisection and relative criterion)."""
    grid = [float(n) for n in range(config.max_delay + 1)]

    def make(n: float) -> Scenario:
        return R.loop(subject, config, plant=plant, **{side: {"delay": int(n)}}, name=f"{side}_delay")

    out = yield from R.bisect(grid, make, nominal, unit="samples")
    return {
        "samples": int(out["value"]),
        "ms": out["value"] * config.step * 1000.0,
        "first_failing": out["first_failing"],
        "feed": MG.FEED,
    }


def _phases(m: dict[str, Any], at: str | None, field: str) -> dict[str, Any] | None:
    """The margin `field`, per inertia phase and axis, at the case `at` ("nominal" or "draw i")."""
    if at is None:
        return None
    one = m["nominal"] if at == "nominal" else m["draws"][int(at.split()[1])]
    return {"at": at, **{i["inertia"]: {a: v.get(field) for a, v in i["axes"].items()} for i in one["inertias"]}}


def _worst_multiloop(m: dict[str, Any]) -> dict[str, Any]:
    cases = [("nominal", m["nominal"])] + [(f"draw {i}", d) for i, d in enumerate(m["draws"])]
    vals = [(MG.worst_multiloop(one), where) for where, one in cases if not one.get("error")]
    vals = [v for v in vals if v[0] is not None]
    return {"value": min(vals)[0], "at": min(vals)[1]} if vals else {"value": None, "at": None}


def reference_budget(kind: str, config: R.Config, batches: Any, fmu_dir: Path | None = None) -> float | None:
    """The chatter budget of `delay-samples`: the paper's method's mean chatter at its defaults at the mid level."""
    sub = R.builtin(BUDGET_REFERENCE, kind, fmu_dir)
    got = R.drive(R.noise(sub, config, levels=(MID,)), batches)
    return got["levels"][0]["chatter"]["mean"]


def run_tuning(
    kind: str,
    config: R.Config,
    constraint: Constraint,
    batches: Any,
    fmu_dir: Path | None = None,
    models: list[str] | None = None,
    budget: float | None = None,
) -> dict[str, Any]:
    """Every built-in controller (or `models`) tuned under `constraint`, each with every margin at its tuned gains:
    {Model: {gains, bracket | how, objective_deg, constraint, binding, margins, points, ...}}. The chatter budget of
    delay-samples is measured when not given."""
    if budget is None and constraint.name == "delay-samples":
        budget = reference_budget(kind, config, batches, fmu_dir)
    out: dict[str, Any] = {}
    for model in models or list(CONTROLLERS):
        rec = tune(model, kind, config, constraint, batches, budget, fmu_dir)
        rec["budget_Nm"] = budget
        if rec["gains"] is not None:
            params = {k: v for g in TUNED_GAINS[model] for k, v in g.parameters(rec["gains"][g.name]).items()}
            sub = dataclasses.replace(R.builtin(model, kind, fmu_dir), parameters=params)
            rec["margins"] = R.drive(at_tuned(sub, config), batches)
        out[model] = R.finite(rec)
    return out
