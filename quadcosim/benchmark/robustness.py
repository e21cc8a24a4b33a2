"""The robustness battery: what one controller FMU survives on the nonlinear paper loop, measured by simulation.

Every figure is defined once, here and in docs/benchmark.md (docs/design.md section 9 gives the decisions):

- *steady RMSE*: the worst-axis steady RMSE, the largest RMSE of roll, pitch and yaw (true attitude minus
  reference, deg) over the steady windows 2-40 s and 42-80 s (as far as the run reaches);
- *tracks*: a run tracks when it completes, its attitude error stays below DIVERGED_DEG in the steady windows, and
  its steady RMSE is at most FACTOR times the controller's nominal steady RMSE (the same loop with nothing added);
- *tracks (absolute)*: tracks, and the steady RMSE is at most ABS_DEG (an error a user would call tracking), so that a
  poor nominal tracker earns no margin by the relative bound alone;
- *delay margin*: the largest loop delay, in whole samples of an ActuatorModel's `delay` (the estimator fed the
  commanded torque), for which the loop tracks; found by bisection on the grid 0 .. max_delay samples; beside it the
  same with the absolute criterion, and the *sensor-side delay margin* (the SensorModel's `delay`: every measurement
  that many samples old, the estimator still fed the commanded torque), with both criteria;
- *gain margin*: the largest and the smallest common scale of the plant's six true inertias (all axes, before and
  after the switch) that still tracks, on the grid 2^(i/4); the control effectiveness 1/J scales by its inverse;
- *torque limit*: the smallest symmetric saturation of an ActuatorModel (`tau_max_x/y/z`) that still tracks, on the
  grid 2^(i/4) N.m below TORQUE_TOP;
- *noise sensitivity*: steady RMSE and *torque chatter* (the largest over the steady windows and axes of the RMS of
  the commanded torque's increment tau_k+1 - tau_k, N.m) with white SensorModel noise at three levels, each with
  NOISE_SEEDS seeds: the mean and its 95 % interval (Student's t over the seeds); seed 1's values as before;
- *transient*: the peak |tau| over 0-2 s, the peak after its first 10 ms, the integral of ||tau||^2 over 0-2 s and the
  time from which every axis stays inside 1 deg (nominal run);
- *Monte Carlo*: the draws of scenarios/sweeps/monte_carlo.toml (inertia +-30 % per axis, disturbance amplitude and
  frequency), how many complete and track, and the worst and median steady RMSE over them.

A bisection assumes that tracking is monotone along its grid (a longer delay, a heavier or lighter plant, a tighter
limit never helps); every probe is recorded, so a reader can see the bracket: the margin passes, the next grid point
fails. The probes of all controllers and figures advance in lockstep, one batch per round, through
`quadcosim.sweeps.batch` (the sweep machinery on Dask), so that a round keeps every worker busy.
"""

from __future__ import annotations

import hashlib
import json
import math
import statistics
from collections.abc import Callable, Generator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from fmu_src.control.controllers import CONTROLLERS

from ..cosim import metrics as M
from ..cosim import scenario as S
from ..cosim.scenario import Scenario
from ..errors import UsageError
from ..fmus.built import file_sha256
from ..fmus.catalog import ACTUATOR, PLANT, REFERENCE, SENSOR
from ..sweeps.batch import Batches
from ..sweeps.plan import Distribution, draw
from . import loops as L
from .interface import INPUTS, OUTPUTS

VERSION = 2  # of the battery's definitions: part of every cache key (2: seeds, absolute criterion, sensor delay)
AXES = ("roll", "pitch", "yaw")
FACTOR = 10.0  # a run tracks when its steady RMSE is at most FACTOR x the nominal one
DIVERGED_DEG = 11.46  # attitude error bound of the steady windows (the reference's amplitude, 0.2 rad)
TORQUE_TOP = 64.0  # N.m: the torque-limit grid starts here (above every controller's transient peak)
INERTIAS = tuple(f"J_{a}{phase}" for a in "xyz" for phase in "01")
MC_SEED = 20250601  # scenarios/sweeps/monte_carlo.toml's seed and distributions: the same draws
MC_RANDOM: dict[str, Distribution] = {
    "inertia_scale_x": Distribution("uniform", {"low": 0.7, "high": 1.3}),
    "inertia_scale_y": Distribution("uniform", {"low": 0.7, "high": 1.3}),
    "inertia_scale_z": Distribution("uniform", {"low": 0.7, "high": 1.3}),
    "plant.dist_amp": Distribution("uniform", {"low": 0.1, "high": 0.4}),
    "plant.dist_freq": Distribution("uniform", {"low": 0.5, "high": 2.0}),
}
# White measurement noise: (name, angle std [rad], rate std [rad/s]); "mid" is scenarios/sensing/noise.toml.
NOISE_LEVELS: tuple[tuple[str, float, float], ...] = (("low", 1e-4, 4e-4), ("mid", 5e-4, 2e-3), ("high", 2e-3, 8e-3))
NOISE_SEED = 1
NOISE_SEEDS = 8  # seeds 1 .. NOISE_SEEDS per noise level (the intervals of docs/benchmark.md)
ABS_DEG = 1.0  # deg: the absolute bound of "tracks (absolute)" on the steady RMSE
T95 = {2: 12.706, 3: 4.303, 4: 3.182, 5: 2.776, 6: 2.571, 7: 2.447, 8: 2.365, 9: 2.306, 10: 2.262}  # t_0.975, n - 1 dof


@dataclass(frozen=True)
class Config:
    """How much of the battery to run: the full one (the defaults) or the quick look (`QUICK`)."""

    stop: float = 80.0  # s, the paper scenario
    step: float = 0.001
    draws: int = 20
    max_delay: int = 64  # samples: the delay grid is 0 .. max_delay
    octave_steps: int = 4  # grid points per factor 2 of the inertia scale and the torque limit
    max_scale: float = 16.0  # inertia scales 1/max_scale .. max_scale
    min_torque: float = 1.0 / 16.0  # N.m, the torque-limit grid's lowest point
    timeout: float = 900.0  # s of wall time per run; a run past it is stopped and recorded as stalled
    # s: the controller's own communication step (the rate dimension, benchmark/rates.py); None: `step`, as the plant
    controller_step: float | None = None
    loop: str = L.IDEAL  # the ideal loop of the paper or the realistic loop (benchmark/loops.py)

    def key(self) -> dict[str, Any]:
        """What determines the battery's numbers (the cache key's part; the timeout decides only whether a run is
        waited for). The ideal loop's key is what it was before the loop was a choice (its cached batteries stay),
        and so is a battery's with the controller on the plant's step."""
        fields = {
            k: v for k, v in asdict(self).items() if k not in ("timeout", "loop") and not (k == "controller_step" and v is None)
        }
        out = {
            "version": VERSION,
            **fields,
            "factor": FACTOR,
            "abs_deg": ABS_DEG,
            "noise": NOISE_LEVELS,
            "noise_seeds": NOISE_SEEDS,
            "mc_seed": MC_SEED,
        }
        if self.loop != L.IDEAL:
            out |= {"loop": self.loop, "vehicle": L.VEHICLE, "imu": L.IMU, "imu_levels": L.IMU_LEVELS}
        return out


QUICK = Config(stop=3.0, draws=2, max_delay=16, octave_steps=1, max_scale=8.0, min_torque=0.25, timeout=60.0)


@dataclass
class Subject:
    """A controller under test: its FMU file, its label, and the FMUs of the loop around it."""

    label: str
    controller: Path
    plant: Path
    reference: Path
    sensor: Path
    actuator: Path
    parameters: dict[str, float] = field(default_factory=dict)
    realistic: dict[str, Path] = field(default_factory=dict)  # role -> FMU of the realistic loop's four (loops.py)
    mapping: dict[str, str] = field(default_factory=dict)  # the interface's names -> the controller FMU's (--map)

    def identity(self, config: Config) -> str:
        """The cache key: sha256 of every FMU file of the loop, the controller's parameters and variable map and the
        battery's config."""
        h = hashlib.sha256()
        if config.loop == L.REALISTIC:
            files = [self.controller, self.reference, *(self.realistic[r] for r in sorted(self.realistic))]
        else:  # the order of before the loop was a choice: the ideal loop's keys stay
            files = [self.controller, self.plant, self.reference, self.sensor, self.actuator]
        for p in files:
            h.update(sha256_file(p).encode())
        what = [sorted(self.parameters.items()), config.key()] + ([sorted(self.mapping.items())] if self.mapping else [])
        h.update(json.dumps(what, sort_keys=True).encode())
        return h.hexdigest()[:32]


def loop_fmus(kind: str, fmu_dir: Path | None = None) -> dict[str, Path]:
    """The plant, reference, sensor and actuator FMUs of implementation `kind` (cosim.scenario's folders); the Python
    form of a model that has no FMU of that kind yet. With `fmu_dir`, every one from that folder (UsageError naming
    the model it lacks)."""
    out: dict[str, Any] = {}
    for role, model in (("plant", PLANT), ("reference", REFERENCE), ("sensor", SENSOR), ("actuator", ACTUATOR)):
        out[role] = _fmu(model, kind, fmu_dir)
    out["realistic"] = {role: _fmu(model, kind, fmu_dir, required=False) for role, model in L.REALISTIC_MODELS.items()}
    return out


def builtin(model: str, kind: str, fmu_dir: Path | None = None) -> Subject:
    """A registered controller (fmu_src/control/controllers.py) at its defaults, in implementation `kind` (or from
    `fmu_dir`, with the loop's FMUs)."""
    return Subject(CONTROLLERS[model].label, _fmu(model, kind, fmu_dir), **loop_fmus(kind, fmu_dir))


def _fmu(model: str, kind: str, fmu_dir: Path | None, required: bool = True) -> Path:
    if fmu_dir is not None:
        path = Path(fmu_dir) / f"{model}.fmu"
        if not path.is_file() and required:
            raise UsageError(
                f"{fmu_dir}: no {model}.fmu (the robustness battery needs every controller and the plant, reference, "
                f"sensor and actuator FMUs; python build_fmu.py --out {fmu_dir} builds them all)"
            )
        return path
    path = S.fmu_dir_default(kind) / f"{model}.fmu"
    return path if path.is_file() or model in CONTROLLERS else S.fmu_dir_default("python") / f"{model}.fmu"


sha256_file = file_sha256  # the sha256 of a file's bytes (fmus/built.py)


# ------------------------------------------------------------------------------------------- the loop in code

REQUIRED_INPUTS = tuple(INPUTS)  # the interface of benchmark.interface


def loop(
    subject: Subject,
    config: Config,
    *,
    plant: dict[str, float] | None = None,
    sensor: dict[str, float] | None = None,
    actuator: dict[str, float] | None = None,
    name: str = "battery",
    realistic: dict[str, dict] | None = None,
) -> Scenario:
    """The paper scenario around the subject (Gauss-Seidel), with a SensorModel / ActuatorModel of these parameters
    when given; validated like a scenario file (cosim.scenario.parse). The subject's variable map renames what this
    loop connects of it. On the realistic loop (config.loop) the paper scenario of scenarios/realistic/, `realistic` the
    overrides by role (mixer, imu, estimator) and `plant` the plant's; it has no SensorModel and no ActuatorModel."""
    if config.loop == L.REALISTIC:
        if sensor is not None or actuator is not None:
            raise ValueError("the realistic loop has no SensorModel or ActuatorModel: give its overrides by role")
        return _realistic(subject, config, {"plant": dict(plant or {}), **(realistic or {})}, name)
    wired = {*REQUIRED_INPUTS, *OUTPUTS, *({f"tau_applied_{a}" for a in "xyz"} if actuator is not None else ())}
    comps: dict[str, Any] = {
        "plant": {"fmu": str(subject.plant), "role": "plant", "parameters": dict(plant or {})},
        "reference": {"fmu": str(subject.reference), "role": "reference"},
        "controller": {
            "fmu": str(subject.controller),
            "role": "controller",
            "parameters": dict(subject.parameters),
            "map": {k: v for k, v in subject.mapping.items() if k in wired},
            **({"step": config.controller_step} if config.controller_step is not None else {}),
        },
    }
    if sensor is not None:
        comps["sensor"] = {"fmu": str(subject.sensor), "role": "sensor", "parameters": dict(sensor)}
    if actuator is not None:
        comps["actuator"] = {"fmu": str(subject.actuator), "role": "actuator", "parameters": dict(actuator)}
    inputs = {n for n, v in S.fmu_variables(subject.controller).items() if v.causality == "input"}
    fed = set(REQUIRED_INPUTS) | ({f"tau_applied_{a}" for a in "xyz"} if actuator is not None else set())
    fed = {subject.mapping.get(n, n) for n in fed}
    data = {
        "scenario": {
            "name": name,
            "stop": config.stop,
            "step": config.step,
            "algorithm": "gauss-seidel",
            "unconnected": sorted(f"controller.{n}" for n in inputs - fed),
        },
        "components": comps,
    }
    # Every FMU is a file: the folder of the controller's stands for the scenario's folder, so that no default kind is
    # resolved (which would warn of a missing native build that this loop does not use).
    return S.parse(data, f"<robustness battery: {subject.label}>", fmu_dir=Path(subject.controller).parent)


def _realistic(subject: Subject, config: Config, params: dict[str, dict], name: str) -> Scenario:
    """The realistic loop around the subject (benchmark/loops.py); UsageError naming a realistic FMU not built."""
    missing = [str(p) for p in subject.realistic.values() if not Path(p).is_file()]
    if missing or len(subject.realistic) < len(L.REALISTIC_MODELS):
        raise UsageError(f"the realistic loop needs {', '.join(L.REALISTIC_MODELS.values())}: not built: {', '.join(missing)}")
    params = {**params, "controller": dict(subject.parameters)}
    comps = L.realistic_components(subject.realistic, subject.controller, subject.reference, params)
    fed = set(REQUIRED_INPUTS) | {f"tau_applied_{a}" for a in "xyz"}
    comps["controller"]["map"] = {k: v for k, v in subject.mapping.items() if k in fed | set(OUTPUTS)}
    if config.controller_step is not None:
        comps["controller"]["step"] = config.controller_step
    inputs = {n for n, v in S.fmu_variables(subject.controller).items() if v.causality == "input"}
    fed = {subject.mapping.get(n, n) for n in fed}
    data = {
        "scenario": {
            "name": name,
            "stop": config.stop,
            "step": config.step,
            "algorithm": "gauss-seidel",
            "unconnected": sorted(f"controller.{n}" for n in inputs - fed),
        },
        "components": comps,
    }
    return S.parse(data, f"<robustness battery, realistic loop: {subject.label}>", fmu_dir=Path(subject.controller).parent)


def _variant(loop_name: str, overrides: dict[str, dict]) -> dict[str, Any]:
    """loop()'s keyword arguments for overrides by role (loops.py): plant, sensor, actuator or the realistic roles."""
    if loop_name != L.REALISTIC:
        return {k: v for k, v in overrides.items() if k in ("plant", "sensor", "actuator")}
    return {"plant": overrides.get("plant"), "realistic": {k: v for k, v in overrides.items() if k != "plant"}}


def inertias(subject: Subject, scales: dict[str, float]) -> dict[str, float]:
    """The plant's J_a0, J_a1 times the scale of axis a (scales keyed "x", "y", "z"; the two plants share the
    defaults)."""
    variables = S.fmu_variables(subject.plant)
    return {j: scales[j[2]] * float(variables[j].start) for j in INERTIAS}


# ------------------------------------------------------------------------------------------------- reading a run


def steady_rmse(res: dict[str, Any]) -> float | None:
    """The worst-axis steady RMSE [deg] of a run's result, None if it did not complete."""
    windows = _steady(res)
    if windows is None:
        return None
    return max(res["metrics"]["tracking"][w][a]["rmse_deg"] for w in windows for a in AXES)


def steady_windows(metrics: dict[str, Any]) -> list[str]:
    """The names of the run's steady windows: those from 2 s on, except the one the inertia switch opens (40-42 s),
    by the names the metrics give them (a 3 s run has "2-3")."""
    switch = M.WINDOWS["40-42"][0]
    return [n for n in M.steady_windows(metrics.get("windows", {})) if metrics["windows"][n][0] != switch]


def _steady(res: dict[str, Any]) -> list[str] | None:
    if res.get("status") != "ok" or not res.get("metrics"):
        return None
    names = [n for n in steady_windows(res["metrics"]) if n in res["metrics"].get("tracking", {})]
    return names or None


def diverged(res: dict[str, Any]) -> bool:
    windows = _steady(res)
    return windows is not None and any(
        res["metrics"]["tracking"][w][a]["max_abs_deg"] > DIVERGED_DEG for w in windows for a in AXES
    )


def chatter(res: dict[str, Any]) -> float | None:
    """The torque chatter [N.m]: the largest over the steady windows and axes of the RMS torque increment."""
    windows = _steady(res)
    if windows is None:
        return None
    return max(res["metrics"]["effort"][w]["total"]["dtau_rms"] for w in windows)


def tracks(res: dict[str, Any], nominal: float) -> bool:
    """The criterion of every margin (module docstring)."""
    e = steady_rmse(res)
    return e is not None and not diverged(res) and e <= FACTOR * nominal


def tracks_abs(res: dict[str, Any], nominal: float) -> bool:
    """The absolute criterion: tracks, and a steady RMSE of at most ABS_DEG."""
    e = steady_rmse(res)
    return tracks(res, nominal) and e is not None and e <= ABS_DEG


def outcome(res: dict[str, Any]) -> dict[str, Any]:
    """What the report keeps of one run."""
    return {
        "status": res.get("status"),
        "error": res.get("error"),
        "fail_time_s": res.get("fail_time_s"),
        "steady_rmse_deg": steady_rmse(res),
        "diverged": diverged(res),
        "chatter_Nm": chatter(res),
    }


# -------------------------------------------------------------------------------------------------- the figures

Probe = Generator[list[Scenario], list[dict[str, Any]], dict[str, Any]]


def bisect(
    grid: list[float],
    make: Callable[[float], Scenario],
    nominal: float,
    *,
    unit: str,
    criterion: Callable[[dict[str, Any], float], bool] = tracks,
) -> Probe:
    """The last grid index that meets `criterion` (tracks), grid[0] being the nominal loop (which tracks by
    definition): the last point is tried first (margin beyond the grid), then the bracket halves. Returns the margin,
    the first failing point and every probe."""
    probes: list[dict[str, Any]] = []

    def probe(i: int) -> Generator[list[Scenario], list[dict[str, Any]], bool]:
        (res,) = yield [make(grid[i])]
        ok = criterion(res, nominal)
        probes.append({"value": grid[i], "tracks": ok, **outcome(res)})
        return ok

    lo, hi = 0, len(grid) - 1
    if (yield from probe(hi)):
        return {"value": grid[hi], "first_failing": None, "beyond_grid": True, "grid": _grid_text(grid, unit), "probes": probes}
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if (yield from probe(mid)):
            lo = mid
        else:
            hi = mid
    return {"value": grid[lo], "first_failing": grid[hi], "beyond_grid": False, "grid": _grid_text(grid, unit), "probes": probes}


def _grid_text(grid: list[float], unit: str) -> str:
    return f"{len(grid)} points, {grid[0]:g} to {grid[-1]:g} {unit}"


def geometric(top: float, bottom: float, per_octave: int) -> list[float]:
    """top, top 2^(-1/n), ... down to bottom (inclusive, as far as the steps reach)."""
    n = round(math.log2(top / bottom) * per_octave)
    return [top * 2.0 ** (-i / per_octave) for i in range(n + 1)]


def delay_margin(
    subject: Subject, config: Config, nominal: float, *, side: str = "actuator", criterion: Callable = tracks
) -> Probe:
    """The delay margin with the delay in the ActuatorModel (`side` "actuator"; on the realistic loop the RotorMixer's,
    the motor-command path) or the SensorModel ("sensor"; the ideal loop's only)."""
    grid = [float(n) for n in range(config.max_delay + 1)]

    def make(n: float) -> Scenario:
        return loop(subject, config, **_variant(config.loop, L.delay(config.loop, int(n), side)), name=f"{side}_delay")

    out = yield from bisect(grid, make, nominal, unit="samples", criterion=criterion)
    out["samples"] = int(out["value"])
    out["ms"] = out["samples"] * config.step * 1000.0
    out["side"] = side
    out["feed"] = "delivered" if config.loop == L.REALISTIC else "commanded"
    out["criterion"] = "absolute" if criterion is tracks_abs else "relative"
    return out


SENSOR_NA = "the realistic loop has no SensorModel and no delay on the IMU path"  # why its sensor-side margin is None


def delay_margins(subject: Subject, config: Config, nominal: float) -> Probe:
    """The actuator- and sensor-side delay margins under the absolute criterion (the relative one is `delay_margin`);
    on the realistic loop the sensor side's are None, with the reason under "not_applicable"."""
    parts = {"actuator_abs": delay_margin(subject, config, nominal, criterion=tracks_abs)}
    if config.loop != L.REALISTIC:
        parts["sensor"] = delay_margin(subject, config, nominal, side="sensor")
        parts["sensor_abs"] = delay_margin(subject, config, nominal, side="sensor", criterion=tracks_abs)
    out = yield from lockstep(parts)
    if config.loop == L.REALISTIC:
        out |= {"sensor": None, "sensor_abs": None, "not_applicable": {"sensor": SENSOR_NA, "sensor_abs": SENSOR_NA}}
    return out


def gain_margin(subject: Subject, config: Config, nominal: float) -> Probe:
    def make(s: float) -> Scenario:
        return loop(subject, config, plant=inertias(subject, {a: s for a in "xyz"}), name="gain")

    down_grid = geometric(1.0, 1.0 / config.max_scale, config.octave_steps)  # 1, 2^(-1/n), ... 1/max_scale
    up = yield from bisect([1.0 / s for s in down_grid], make, nominal, unit="x J")
    down = yield from bisect(down_grid, make, nominal, unit="x J")
    return {"scale_max": up["value"], "scale_min": down["value"], "up": up, "down": down}


def torque_limit(subject: Subject, config: Config, nominal: float) -> Probe:
    top = TORQUE_TOP if config.loop != L.REALISTIC else L.authority()  # the rotors give no more than their authority
    grid = [math.inf, *geometric(top, config.min_torque, config.octave_steps)[1 if config.loop == L.REALISTIC else 0 :]]

    def make(limit: float) -> Scenario:
        if math.isinf(limit):
            return loop(subject, config, name="torque")
        return loop(subject, config, **_variant(config.loop, L.torque(config.loop, limit)), name="torque")

    out = yield from bisect(grid, make, nominal, unit="N.m")
    out["grid"] = f"no limit, then {_grid_text(grid[1:], 'N.m')}"
    if math.isinf(out["value"]):  # only the unlimited loop tracks
        out["value"] = None
    out["tau_max_Nm"] = out["value"]
    return out


def noise(subject: Subject, config: Config, levels: tuple = NOISE_LEVELS, seeds: int = NOISE_SEEDS) -> Probe:
    """Every noise level with seeds 1 .. `seeds` (the SensorModel's seed, on the realistic loop the ImuModel's): seed
    1's outcome, the mean and 95 % interval of chatter and RMSE."""
    per_seed = [L.noise_levels(config.loop, levels, seed) for seed in range(1, seeds + 1)]
    scs = [
        loop(subject, config, **_variant(config.loop, per_seed[s][n][1]), name=f"noise_{lvl}")
        for n, (lvl, _, _) in enumerate(per_seed[0])
        for s in range(seeds)
    ]
    results = yield scs
    out = []
    for n, (lvl, _, what) in enumerate(per_seed[0]):
        mine = results[n * seeds : (n + 1) * seeds]
        entry = {"level": lvl, **what, **outcome(mine[0]), "seeds": seeds}
        entry["chatter"] = interval([chatter(r) for r in mine])
        entry["rmse"] = interval([steady_rmse(r) for r in mine])
        out.append(entry)
    return {"levels": out}


def noise_run(subject: Subject, config: Config, level: str) -> Scenario:
    """The noise figure's run at one level (low, mid, high) on the config's loop, with seed 1."""
    lvl, over, _ = next(x for x in L.noise_levels(config.loop, NOISE_LEVELS, NOISE_SEED) if x[0] == level)
    return loop(subject, config, **_variant(config.loop, over), name=f"noise_{lvl}")


def interval(values: list[float | None]) -> dict[str, Any]:
    """Mean and 95 % interval (Student's t) of a figure over the seeds; None when a seed has no value."""
    if not values or any(v is None for v in values):
        return {"mean": None, "ci95": None, "n": len(values)}
    xs = [float(v) for v in values if v is not None]
    mean = statistics.fmean(xs)
    half = T95[len(xs)] * statistics.stdev(xs) / math.sqrt(len(xs)) if len(xs) > 1 else math.inf
    return {"mean": mean, "ci95": [mean - half, mean + half], "n": len(xs)}


def overlap(a: dict[str, Any], b: dict[str, Any]) -> bool | None:
    """Whether two intervals overlap (a tie); None when either is missing."""
    if not a or not b or a.get("ci95") is None or b.get("ci95") is None:
        return None
    return a["ci95"][0] <= b["ci95"][1] and b["ci95"][0] <= a["ci95"][1]


def mc_plant(subject: Subject, i: int) -> dict[str, float]:
    """The plant parameters of Monte Carlo draw i."""
    d = {k: draw(MC_SEED, k, i, dist) for k, dist in MC_RANDOM.items()}
    plant = inertias(subject, {a: d[f"inertia_scale_{a}"] for a in "xyz"})
    return plant | {"dist_amp": d["plant.dist_amp"], "dist_freq": d["plant.dist_freq"]}


def monte_carlo(subject: Subject, config: Config, nominal: float) -> Probe:
    scs = [loop(subject, config, plant=mc_plant(subject, i), name=f"draw_{i}") for i in range(config.draws)]
    results = yield scs
    errs = [steady_rmse(r) for r in results]
    done = [e for e in errs if e is not None]
    return {
        "draws": config.draws,
        "completed": len(done),
        "tracked": sum(tracks(r, nominal) for r in results),
        "tracked_abs": sum(tracks_abs(r, nominal) for r in results),
        "diverged": sum(diverged(r) for r in results),
        "worst_rmse_deg": max(done) if len(done) == len(errs) and done else None,
        "median_rmse_deg": statistics.median(done) if done else None,
        "failures": [
            {"draw": i, "status": r.get("status"), "error": r.get("error")}
            for i, r in enumerate(results)
            if r.get("status") != "ok"
        ],
    }


def transient(res: dict[str, Any]) -> dict[str, Any]:
    """Peak |tau| over 0-2 s and after its first 10 ms, the integral of ||tau||^2 over 0-2 s, and the time every axis
    has entered the 1 deg band for good (nominal run)."""
    m = res.get("metrics") or {}
    total = m.get("effort", {}).get("0-2", {}).get("total", {})
    entries = [m.get("tracking", {}).get("all", {}).get(a, {}).get("band_entry_s") for a in AXES]
    return {
        "peak_torque_Nm": total.get("peak"),
        "peak_after_10ms_Nm": total.get("peak_after_10ms"),
        "torque_sq_integral_N2m2s": total.get("effort"),
        "band_entry_s": None if None in entries or not entries else max(entries),
    }


# ------------------------------------------------------------------------------------------------- the battery


def battery(subject: Subject, config: Config) -> Generator[list[Scenario], list[dict[str, Any]], dict[str, Any]]:
    """The whole battery of one subject as a coroutine: it yields batches of scenarios, receives their results and
    returns the figures. The nominal run comes first; a subject whose nominal run fails gets no other run."""
    (res,) = yield [loop(subject, config, name="nominal")]
    out: dict[str, Any] = {"label": subject.label, "fmu": str(subject.controller), "nominal": outcome(res)}
    out["transient"] = transient(res)
    nominal = steady_rmse(res)
    if nominal is None or diverged(res):
        out["complete"] = False
        return finite(out)
    parts: dict[str, Probe] = {
        "monte_carlo": monte_carlo(subject, config, nominal),
        "delay_margin": delay_margin(subject, config, nominal),
        "delay_margins": delay_margins(subject, config, nominal),
        "gain_margin": gain_margin(subject, config, nominal),
        "torque_limit": torque_limit(subject, config, nominal),
        "noise": noise(subject, config),
    }
    out |= yield from lockstep(parts)
    out["complete"] = True
    return finite(out)


def finite(obj: Any) -> Any:
    """`obj` with every non-finite number as None: the results are strict JSON (a diverged run's metrics may hold
    an infinity; none is ever written as a number)."""
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def lockstep(coroutines: dict[str, Probe]) -> Generator[list[Scenario], list[dict[str, Any]], dict[str, Any]]:
    """Advance several coroutines together: each round runs the batches every unfinished one asks for as one batch."""
    done: dict[str, Any] = {}
    pending: dict[str, list[Scenario]] = {}
    for name, co in coroutines.items():
        try:
            pending[name] = next(co)
        except StopIteration as stop:
            done[name] = stop.value
    while pending:
        asked = pending
        results = yield [sc for batch in asked.values() for sc in batch]
        pending, at = {}, 0
        for name, batch in asked.items():
            part, at = results[at : at + len(batch)], at + len(batch)
            try:
                pending[name] = coroutines[name].send(part)
            except StopIteration as stop:
                done[name] = stop.value
    return {n: done[n] for n in coroutines}


def run_batteries(subjects: list[Subject], config: Config, batches: Batches) -> list[dict[str, Any]]:
    """The battery of every subject, all advanced in lockstep on `batches`, in the order given."""
    results = drive(lockstep({str(i): battery(s, config) for i, s in enumerate(subjects)}), batches)
    return [results[str(i)] for i in range(len(subjects))]


def drive(co: Generator[list[Scenario], list[dict[str, Any]], Any], batches: Batches) -> Any:
    """Run a coroutine of batches to its end on `batches`; its return value."""
    try:
        batch = next(co)
        while True:
            batch = co.send(batches.run(batch))
    except StopIteration as stop:
        return stop.value


def reproducible(result: Any) -> bool:
    """Whether a result holds no run that ended by the infrastructure rather than the simulation (status "error": a
    timeout, a lost worker, an unreadable FMU): only such results are cached, so that a stall is measured again."""
    if isinstance(result, dict):
        return result.get("status") != "error" and all(reproducible(v) for v in result.values())
    if isinstance(result, list):
        return all(reproducible(v) for v in result)
    return True
