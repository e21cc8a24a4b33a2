"""Sweep files (TOML): validation and the plan of runs they define (controllers x grid x random draws).

A sweep is data, like a scenario. It names a base scenario and what varies around it:

    [sweep]
    name = "monte_carlo"                # results/sweeps/<name>/ (default: the file's stem)
    description = "..."
    base = "../paper.toml"              # relative to this file, else to the project, else the working folder
    controllers = ["AdaptiveUSDEController", "ESOController"]   # replace the base controller, at defaults
    stop = 80.0                         # s; optional override of the base scenario's stop time
    seed = 2024                         # required with [random]
    draws = 100                         # random draws (the same draws for every controller and grid point)
    timeout = 900.0                     # s per run; optional

    [parameters]                        # fixed overrides for every run: "instance.parameter" = value
    "plant.substeps" = 1

    [controller_parameters.ESOController]   # parameters of one controller model only
    omega0 = 100.0

    [grid]                              # the cartesian product of these lists
    "controller.Gamma" = [5, 15, 25]
    "controller.k" = [0.005, 0.01]

    [random]                            # one value per draw; uniform{low, high} or normal{mean, std[, low, high]}
    inertia_scale_x = { dist = "uniform", low = 0.7, high = 1.3 }   # multiplies the plant's J_x0 and J_x1
    "plant.dist_amp" = { dist = "normal", mean = 0.2, std = 0.05, low = 0.0 }

    [summary]
    metrics = ["tracking.2-40.roll.rmse_deg"]      # paths into a run's metrics.json
    divergence = { "tracking.42-80.roll.max_abs_deg" = 11.5 }   # a completed run above a bound diverged
    heatmap = ["controller.Gamma", "controller.k"]  # two grid keys (default: the first two)

Determinism: draw i of a random variable X is computed from sha256("<seed>/<X>/<i>/<attempt>") alone
(53 bits -> u in (0, 1); normal via the inverse CDF; a truncated normal redraws with the next attempt).
So the numbers depend on the sweep file only, never on the order of the runs, the machine, or the
Python/numpy version, and adding a variable or more draws leaves the existing draws unchanged. A run's
id is a hash of its complete resolved description (FMU models, every parameter, time grid, algorithm).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .cosim import metrics as M
from .cosim import scenario as S
from fmu_src.control.controllers import CONTROLLERS

from .errors import ScenarioError
from .cosim.scenario import ComponentDef, Scenario, read_toml

TOP_KEYS = ("sweep", "parameters", "controller_parameters", "grid", "random", "summary")
SWEEP_KEYS: dict[str, type] = {"name": str, "description": str, "base": str, "controllers": list, "stop": float,
                               "seed": int, "draws": int, "timeout": float}
SUMMARY_KEYS: dict[str, type] = {"metrics": list, "divergence": dict, "heatmap": list}
DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {  # name -> (required, optional)
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ("low", "high")),
}
SCALES = {f"inertia_scale_{a}": a for a in "xyz"}  # multiplies J_a0 and J_a1 of the plant
MAX_REDRAWS = 1000

METRIC_PARTS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {  # section -> (middle names, leaf names)
    "tracking": (M.AXES, ("sigma_e_rad", "sigma_e_deg", "rmse_rad", "rmse_deg", "iae", "itae", "max_abs_deg")),
    "effort": (("tau_x", "tau_y", "tau_z", "total"), ("effort", "peak", "tv")),
    "estimation": (("theta_rmse", "G1_rmse", "theta_hat_end", "theta_true_end"), M.VEC),
}
DEFAULT_METRICS = [f"tracking.{w}.{ax}.rmse_deg" for w in ("2-40", "42-80") for ax in M.AXES]


@dataclass(frozen=True)
class Distribution:
    kind: str
    args: dict[str, float]

    def value(self, u_of_attempt) -> float:
        """The draw for the uniform numbers u_of_attempt(0), u_of_attempt(1), ... (redraws only when truncated)."""
        a = self.args
        if self.kind == "uniform":
            return a["low"] + (a["high"] - a["low"]) * u_of_attempt(0)
        nd = statistics.NormalDist(a["mean"], a["std"])
        lo, hi = a.get("low", -math.inf), a.get("high", math.inf)
        for attempt in range(MAX_REDRAWS):
            u = u_of_attempt(attempt)
            x = nd.inv_cdf(u)
            if lo <= x <= hi:
                return x
        raise ValueError(f"no draw inside [{lo}, {hi}] after {MAX_REDRAWS} attempts")

    def describe(self) -> str:
        return f"{self.kind}(" + ", ".join(f"{k}={v:g}" for k, v in self.args.items()) + ")"


def uniform01(seed: int, name: str, index: int, attempt: int) -> float:
    """A number in (0, 1) that depends only on (seed, variable name, draw index, attempt)."""
    digest = hashlib.sha256(f"{seed}/{name}/{index}/{attempt}".encode()).digest()
    return ((int.from_bytes(digest[:8], "big") >> 11) + 0.5) / float(1 << 53)


def draw(seed: int, name: str, index: int, dist: Distribution) -> float:
    return dist.value(lambda attempt: uniform01(seed, name, index, attempt))


@dataclass
class RunSpec:
    """One run of a sweep: its id, what varies, and the complete scenario to run."""

    id: str
    controller: str
    draw: int | None
    values: dict[str, float]  # the varied quantities (grid and random keys) -> value
    scenario: Scenario

    def description(self) -> dict[str, Any]:
        return describe(self.scenario)


@dataclass
class SweepDef:
    name: str
    description: str
    source: Path
    base_path: Path
    base: Scenario
    controllers: list[str]
    fmu_dir: Path
    stop: float
    seed: int | None
    draws: int | None
    timeout: float | None
    parameters: dict[str, float]
    controller_parameters: dict[str, dict[str, float]]
    grid: dict[str, list[float]]
    random: dict[str, Distribution]
    metrics: list[str]
    divergence: dict[str, float]
    heatmap: list[str]
    keep_base_controller: bool = False  # no `controllers` list: run the base scenario's controller as configured
    _plan: list[RunSpec] | None = field(default=None, repr=False)

    @property
    def varied(self) -> list[str]:
        """Names of the varied quantities, grid keys first, in file order (the record's parameter columns)."""
        return [*self.grid, *self.random]

    @property
    def recorded_metrics(self) -> list[str]:
        """Metrics written to the record: the summarised ones, then any divergence bound not among them."""
        return [*self.metrics, *(m for m in self.divergence if m not in self.metrics)]

    def plan(self) -> list[RunSpec]:
        """Every run of the sweep, in a fixed order: controller, grid point (file order), draw."""
        if self._plan is None:
            self._plan = _plan(self)
        return self._plan

    def fmu_files(self) -> list[Path]:
        """Every distinct FMU file the runs use."""
        seen: dict[str, Path] = {}
        for r in self.plan():
            for c in r.scenario.components.values():
                seen.setdefault(str(c.fmu.resolve()), c.fmu.resolve())
        return list(seen.values())


def describe(sc: Scenario) -> dict[str, Any]:
    """The complete resolved description of a run, from which its id is hashed."""
    return {
        "start": sc.start, "stop": sc.stop, "step": sc.step, "algorithm": sc.algorithm,
        "components": {c.name: {"model": c.model, "role": c.role,
                                "parameters": {k: c.parameters[k] for k in sorted(c.parameters)}}
                       for c in sorted(sc.components.values(), key=lambda c: c.name)},
        "connections": [[c.src, c.dst] for c in sc.connections],
    }


def run_id(sc: Scenario) -> str:
    text = json.dumps(describe(sc), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------- loading


def _number(source: Path, key: str, value: Any) -> float:
    return S._expect(source, key, value, float)


def _integer(source: Path, key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(source, key, f"expected an integer, got {value!r}")
    return value


def _quoted(key: str) -> str:
    return f'"{key}"' if "." in key else key


def _project_dir(d: Path) -> Path:
    if d.name == "sweeps" and d.parent.name == "scenarios":
        return d.parent.parent
    if d.name == "scenarios":
        return d.parent
    return d


def _base_path(source: Path, base: str) -> Path:
    p = Path(base)
    if p.is_absolute():
        candidates = [p]
    else:
        here = source.resolve().parent
        candidates = list(dict.fromkeys([here / p, _project_dir(here) / p, Path.cwd() / p]))
    for c in candidates:
        if c.is_file():
            return c
    looked = ", ".join(str(c) for c in candidates)
    raise ScenarioError(source, "sweep.base", f"{base!r}: no such scenario file (looked for {looked})")


def _metric(source: Path, key: str, path: Any, windows: dict[str, tuple[float, float]]) -> str:
    if not isinstance(path, str):
        raise ScenarioError(source, key, f"expected a metric path string such as 'tracking.2-40.roll.rmse_deg', got {path!r}")
    parts = path.split(".")
    if len(parts) != 4 or parts[0] not in METRIC_PARTS:
        raise ScenarioError(source, key, f"{path!r}: expected SECTION.WINDOW.NAME.QUANTITY with SECTION one of "
                                         f"{', '.join(METRIC_PARTS)} (e.g. 'tracking.2-40.roll.rmse_deg')")
    section, window, middle, leaf = parts
    if window not in windows:
        a, b = windows["all"]
        raise ScenarioError(source, key, f"{path!r}: window {window!r} is not in this run of {a:g}-{b:g} s; "
                                         f"windows: {', '.join(windows)}")
    middles, leaves = METRIC_PARTS[section]
    if middle not in middles:
        raise ScenarioError(source, key, f"{path!r}: {middle!r} is not one of {', '.join(middles)}")
    if leaf not in leaves:
        raise ScenarioError(source, key, f"{path!r}: {leaf!r} is not one of {', '.join(leaves)}")
    return path


def _distribution(source: Path, key: str, raw: Any) -> Distribution:
    if not isinstance(raw, dict):
        raise ScenarioError(source, key, f"expected a table such as {{ dist = \"uniform\", low = 0.7, high = 1.3 }}, got {raw!r}")
    kind = raw.get("dist")
    if kind not in DISTRIBUTIONS:
        raise ScenarioError(source, f"{key}.dist", f"{kind!r}: must be one of {', '.join(DISTRIBUTIONS)}")
    required, optional = DISTRIBUTIONS[kind]
    S._unknown(source, f"{key}.", raw, {"dist", *required, *optional})
    args: dict[str, float] = {}
    for name in required:
        if name not in raw:
            raise ScenarioError(source, f"{key}.{name}", f"missing; a {kind} distribution needs {', '.join(required)}")
    for name in (*required, *optional):
        if name in raw:
            args[name] = _number(source, f"{key}.{name}", raw[name])
    if kind == "uniform" and not args["low"] < args["high"]:
        raise ScenarioError(source, f"{key}.high", f"{args['high']!r}: must be greater than low = {args['low']!r}")
    if kind == "normal":
        if not args["std"] > 0:
            raise ScenarioError(source, f"{key}.std", f"{args['std']!r}: must be > 0")
        lo, hi = args.get("low", -math.inf), args.get("high", math.inf)
        if not lo < hi:
            raise ScenarioError(source, f"{key}.high", f"{hi!r}: must be greater than low = {lo!r}")
        nd = statistics.NormalDist(args["mean"], args["std"])
        if nd.cdf(hi) - nd.cdf(lo) < 1e-3:
            raise ScenarioError(source, f"{key}.low", f"[{lo}, {hi}] holds less than 0.1 % of the normal distribution: widen it")
    return Distribution(kind, args)


def load(path: str | Path, fmu_dir: Path | None = None) -> SweepDef:
    """Read and validate a sweep file (and its base scenario); every mistake is one ScenarioError."""
    source = Path(path)
    return parse(read_toml(source), source, fmu_dir)


def parse(data: dict[str, Any], source: Path, fmu_dir: Path | None = None) -> SweepDef:
    S._unknown(source, "", data, TOP_KEYS)
    for table in TOP_KEYS:
        if table in data and not isinstance(data[table], dict):
            raise ScenarioError(source, table, f"expected a table [{table}], got {data[table]!r}")
    sw = data.get("sweep")
    if sw is None:
        raise ScenarioError(source, "sweep", "missing; a sweep file needs a [sweep] table with at least base = \"SCENARIO.toml\"")
    S._unknown(source, "sweep.", sw, SWEEP_KEYS)
    vals: dict[str, Any] = {}
    for k, v in sw.items():
        t = SWEEP_KEYS[k]
        vals[k] = _integer(source, f"sweep.{k}", v) if t is int else S._expect(source, f"sweep.{k}", v, t)
    if "base" not in vals:
        raise ScenarioError(source, "sweep.base", "missing; give the base scenario file, e.g. base = \"../paper.toml\"")
    base_path = _base_path(source, vals["base"])
    base = S.load(base_path, fmu_dir)
    if base.controller is None:
        raise ScenarioError(source, "sweep.base", f"{base_path} has no controller component to sweep")
    plant = base.role("plant")
    if plant is None:
        raise ScenarioError(source, "sweep.base", f"{base_path} has no plant component")
    ctrl_dir = fmu_dir or base.controller.fmu.parent

    controllers = vals.get("controllers")
    if controllers is None:
        controllers = [base.controller.model]
        keep_base_controller = True
    else:
        keep_base_controller = False
        if not controllers:
            raise ScenarioError(source, "sweep.controllers", "empty; list at least one of " + ", ".join(CONTROLLERS))
        for i, m in enumerate(controllers):
            if m not in CONTROLLERS:
                raise ScenarioError(source, f"sweep.controllers[{i}]", f"{m!r}: must be one of {', '.join(CONTROLLERS)}")
            if controllers.index(m) != i:
                raise ScenarioError(source, f"sweep.controllers[{i}]", f"{m!r} is listed twice")
            if not (ctrl_dir / f"{m}.fmu").is_file():
                raise ScenarioError(source, f"sweep.controllers[{i}]", f"{ctrl_dir / f'{m}.fmu'} not found; build the FMUs "
                                                                       "first: python build_fmu.py (or pass --fmu-dir)")

    stop = vals.get("stop", base.stop)
    if stop <= base.start:
        raise ScenarioError(source, "sweep.stop", f"{stop!r}: must be greater than the base scenario's start = {base.start!r}")
    n = round((stop - base.start) / base.step)
    if not math.isclose(n * base.step, stop - base.start, rel_tol=1e-9, abs_tol=1e-12):
        raise ScenarioError(source, "sweep.stop", f"{stop!r}: stop - start is not a whole number of steps of {base.step} s")
    if "timeout" in vals and not vals["timeout"] > 0:
        raise ScenarioError(source, "sweep.timeout", f"{vals['timeout']!r}: must be > 0 (seconds per run)")

    comps = base.components

    def check_key(key: str, where: str) -> None:
        if key in SCALES:
            return
        inst, _, pname = key.partition(".")
        if inst not in comps or not pname:
            raise ScenarioError(source, where, f"{key!r}: expected \"instance.parameter\" with instance one of "
                                               f"{', '.join(comps)}, or one of {', '.join(SCALES)}")

    parameters: dict[str, float] = {}
    for key, v in data.get("parameters", {}).items():
        where = f"parameters.{_quoted(key)}"
        check_key(key, where)
        if key in SCALES:
            raise ScenarioError(source, where, f"{key} is a scale: put it in [grid] or [random] (a fixed scale is a fixed J)")
        parameters[key] = v

    cparams: dict[str, dict[str, float]] = {}
    for model, table in data.get("controller_parameters", {}).items():
        where = f"controller_parameters.{model}"
        if model not in controllers:
            raise ScenarioError(source, where, f"{model!r} is not among this sweep's controllers ({', '.join(controllers)})")
        if not isinstance(table, dict):
            raise ScenarioError(source, where, f"expected a table of {model} parameters, got {table!r}")
        cparams[model] = dict(table)

    grid: dict[str, list[float]] = {}
    for key, values in data.get("grid", {}).items():
        where = f"grid.{_quoted(key)}"
        check_key(key, where)
        if not isinstance(values, list) or not values:
            raise ScenarioError(source, where, f"expected a non-empty list of values, got {values!r}")
        for i, v in enumerate(values):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(source, f"{where}[{i}]", f"expected a finite number, got {v!r}")
        if len(set(values)) != len(values):
            raise ScenarioError(source, where, f"{values!r} lists a value twice")
        if key in SCALES and any(v <= 0 for v in values):
            raise ScenarioError(source, where, f"{values!r}: a scale must be > 0")
        grid[key] = list(values)

    random: dict[str, Distribution] = {}
    for key, raw in data.get("random", {}).items():
        where = f"random.{_quoted(key)}"
        check_key(key, where)
        if key in grid:
            raise ScenarioError(source, where, f"{key!r} is in [grid] too; vary it one way")
        random[key] = _distribution(source, where, raw)
    for key in [*grid, *random]:
        if key in parameters:
            raise ScenarioError(source, f"parameters.{_quoted(key)}", f"{key!r} is varied in [grid] or [random] too")

    seed, draws = vals.get("seed"), vals.get("draws")
    if random:
        if seed is None:
            raise ScenarioError(source, "sweep.seed", "missing; [random] needs an integer seed so that the draws can be repeated")
        if draws is None:
            raise ScenarioError(source, "sweep.draws", "missing; [random] needs the number of draws")
    elif draws is not None or seed is not None:
        raise ScenarioError(source, "sweep.draws" if draws is not None else "sweep.seed",
                            "given without a [random] table; remove it or add random variables")
    if draws is not None and not 1 <= draws <= 1_000_000:
        raise ScenarioError(source, "sweep.draws", f"{draws!r}: must be between 1 and 1000000")

    summary = data.get("summary", {})
    S._unknown(source, "summary.", summary, SUMMARY_KEYS)
    windows = M.windows_for(base.start, stop)
    mlist = summary.get("metrics", DEFAULT_METRICS)
    if not isinstance(mlist, list) or not mlist:
        raise ScenarioError(source, "summary.metrics", f"expected a non-empty list of metric paths, got {mlist!r}")
    metrics_ = [_metric(source, f"summary.metrics[{i}]", m, windows) for i, m in enumerate(mlist)]
    if len(set(metrics_)) != len(metrics_):
        raise ScenarioError(source, "summary.metrics", "lists a metric twice")
    div_raw = summary.get("divergence", {})
    if not isinstance(div_raw, dict):
        raise ScenarioError(source, "summary.divergence", f"expected a table {{ \"METRIC\" = bound }}, got {div_raw!r}")
    divergence = {}
    for m, bound in div_raw.items():
        key = f"summary.divergence.{_quoted(m)}"
        divergence[_metric(source, key, m, windows)] = _number(source, key, bound)
    heat = summary.get("heatmap")
    if heat is None:
        heatmap = list(grid)[:2] if len(grid) >= 2 else []
    else:
        if not isinstance(heat, list) or len(heat) != 2 or heat[0] == heat[1]:
            raise ScenarioError(source, "summary.heatmap", f"expected two different [grid] keys, got {heat!r}")
        for i, k in enumerate(heat):
            if k not in grid:
                keys = ", ".join(grid) or "no grid"
                raise ScenarioError(source, f"summary.heatmap[{i}]", f"{k!r} is not a [grid] key ({keys})")
        heatmap = list(heat)

    name = vals.get("name") or source.stem
    if not name or any(ch in name for ch in "/\\") or name in (".", ".."):
        raise ScenarioError(source, "sweep.name", f"{name!r}: must be a plain folder name")
    sweep = SweepDef(name=name, description=vals.get("description", ""), source=source, base_path=base_path, base=base,
                     controllers=list(controllers), fmu_dir=ctrl_dir, stop=stop, seed=seed, draws=draws,
                     timeout=vals.get("timeout"), parameters=parameters, controller_parameters=cparams, grid=grid,
                     random=random, metrics=metrics_, divergence=divergence, heatmap=heatmap,
                     keep_base_controller=keep_base_controller)
    sweep.plan()  # validates every run's parameters now, so that a bad value is reported before anything runs
    return sweep


# ---------------------------------------------------------------------------------------------- planning


def _base_for(sweep: SweepDef, model: str) -> Scenario:
    sc = copy.deepcopy(sweep.base).with_settings(stop=sweep.stop)
    if not sweep.keep_base_controller:
        old = sc.controller
        sc.components[old.name] = ComponentDef(old.name, model, sweep.fmu_dir / f"{model}.fmu", "controller", {})
    return sc


def _apply(sweep: SweepDef, sc: Scenario, overrides: dict[str, float], where: str, model: str) -> Scenario:
    try:
        return sc.with_parameters(overrides, where=str(sweep.source))
    except ScenarioError as exc:
        raise ScenarioError(sweep.source, where, f"{exc.detail} (for {model})") from None


def _start_value(sc: Scenario, comp: ComponentDef, pname: str) -> float:
    if pname in comp.parameters:
        return float(comp.parameters[pname])
    v = S._variables(comp.fmu)[pname]
    return float(v.start)


def _plan(sweep: SweepDef) -> list[RunSpec]:
    plant = sweep.base.role("plant").name
    runs: list[RunSpec] = []
    grid_points = list(itertools.product(*sweep.grid.values())) if sweep.grid else [()]
    draws = range(sweep.draws) if sweep.random else [None]
    drawn: dict[tuple[str, int], float] = {}
    for key, dist in sweep.random.items():
        for i in draws:
            try:
                drawn[key, i] = draw(sweep.seed, key, i, dist)
            except ValueError as exc:
                raise ScenarioError(sweep.source, f"random.{_quoted(key)}", f"draw {i}: {exc}") from None
    for model in sweep.controllers:
        base = _base_for(sweep, model)
        for k, v in sweep.parameters.items():  # one key at a time, so that an error names the key
            base = _apply(sweep, base, {k: v}, f"parameters.{_quoted(k)}", model)
        ctrl = base.controller.name
        for k, v in sweep.controller_parameters.get(model, {}).items():
            base = _apply(sweep, base, {f"{ctrl}.{k}": v}, f"controller_parameters.{model}.{k}", model)
        for point in grid_points:
            gvals = dict(zip(sweep.grid, point, strict=True))
            sc_g = base
            plain = {k: v for k, v in gvals.items() if k not in SCALES}
            for k, v in plain.items():  # one key at a time, so that an error names the key
                sc_g = _apply(sweep, sc_g, {k: v}, f"grid.{_quoted(k)}", model)
            for i in draws:
                values = dict(gvals)
                sc = sc_g
                for key in sweep.random:
                    values[key] = drawn[key, i]
                    if key not in SCALES:
                        where = f"random.{_quoted(key)} (draw {i} = {drawn[key, i]!r})"
                        sc = _apply(sweep, sc, {key: drawn[key, i]}, where, model)
                scales = {k: v for k, v in values.items() if k in SCALES}
                if scales:
                    pc = sc.components[plant]
                    js = {}
                    for key, s in scales.items():
                        a = SCALES[key]
                        for phase in "01":
                            js[f"{plant}.J_{a}{phase}"] = s * _start_value(sc, pc, f"J_{a}{phase}")
                    where = "grid" if all(k in sweep.grid for k in scales) else "random"
                    sc = _apply(sweep, sc, js, f"{where} (inertia scales {scales})", model)
                runs.append(RunSpec(run_id(sc), model, i, values, sc))
    ids = [r.id for r in runs]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ScenarioError(sweep.source, "", f"two runs have the same parameters (id {dup}): a grid or random variable "
                                              "has no effect")
    return runs


def find(sweep: SweepDef, run_id_: str) -> RunSpec:
    for r in sweep.plan():
        if r.id == run_id_:
            return r
    raise KeyError(run_id_)


__all__ = ["SweepDef", "RunSpec", "Distribution", "load", "parse", "run_id", "describe", "draw", "uniform01", "find",
           "ScenarioError", "DEFAULT_METRICS"]
