"""The runs a sweep defines: controllers x grid points x random draws, each a complete scenario with its id.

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
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..cosim import scenario as S
from ..cosim.scenario import ComponentDef, Scenario
from ..errors import ScenarioError

SCALES = {f"inertia_scale_{a}": a for a in "xyz"}  # multiplies J_a0 and J_a1 of the plant
MAX_REDRAWS = 1000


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
        "start": sc.start,
        "stop": sc.stop,
        "step": sc.step,
        "algorithm": sc.algorithm,
        "components": {
            c.name: {"model": c.model, "role": c.role, "parameters": {k: c.parameters[k] for k in sorted(c.parameters)}}
            | ({"step": c.step} if c.step is not None else {})  # a multi-rate run's only: single-rate ids unchanged
            for c in sorted(sc.components.values(), key=lambda c: c.name)
        },
        "connections": [[c.src, c.dst] for c in sc.connections],
    }


def run_id(sc: Scenario) -> str:
    text = json.dumps(describe(sc), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def quoted(key: str) -> str:
    """A table key as the sweep file spells it (quoted when it holds a dot)."""
    return f'"{key}"' if "." in key else key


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
    v = S.fmu_variables(comp.fmu)[pname]
    return float(v.start)


def _plan(sweep: SweepDef) -> list[RunSpec]:
    runs = list(iter_plan(sweep))
    ids = [r.id for r in runs]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ScenarioError(
            sweep.source, "", f"two runs have the same parameters (id {dup}): a grid or random variable has no effect"
        )
    return runs


def iter_plan(sweep: SweepDef) -> Iterator[RunSpec]:
    """The runs of `sweep` one by one, in plan order (a dry run lists the first ones without building them all)."""
    plant = sweep.base.role("plant").name
    grid_points = list(itertools.product(*sweep.grid.values())) if sweep.grid else [()]
    draws = range(sweep.draws) if sweep.random else [None]
    drawn: dict[tuple[str, int], float] = {}
    for key, dist in sweep.random.items():
        for i in draws:
            try:
                drawn[key, i] = draw(sweep.seed, key, i, dist)
            except ValueError as exc:
                raise ScenarioError(sweep.source, f"random.{quoted(key)}", f"draw {i}: {exc}") from None
    for model in sweep.controllers:
        base = _base_for(sweep, model)
        for k, v in sweep.parameters.items():  # one key at a time, so that an error names the key
            base = _apply(sweep, base, {k: v}, f"parameters.{quoted(k)}", model)
        ctrl = base.controller.name
        for k, v in sweep.controller_parameters.get(model, {}).items():
            base = _apply(sweep, base, {f"{ctrl}.{k}": v}, f"controller_parameters.{model}.{k}", model)
        for point in grid_points:
            gvals = dict(zip(sweep.grid, point, strict=True))
            sc_g = base
            plain = {k: v for k, v in gvals.items() if k not in SCALES}
            for k, v in plain.items():  # one key at a time, so that an error names the key
                sc_g = _apply(sweep, sc_g, {k: v}, f"grid.{quoted(k)}", model)
            for i in draws:
                values = dict(gvals)
                sc = sc_g
                for key in sweep.random:
                    values[key] = drawn[key, i]
                    if key not in SCALES:
                        where = f"random.{quoted(key)} (draw {i} = {drawn[key, i]!r})"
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
                yield RunSpec(run_id(sc), model, i, values, sc)


def find(sweep: SweepDef, run_id_: str) -> RunSpec:
    for r in sweep.plan():
        if r.id == run_id_:
            return r
    raise KeyError(run_id_)
