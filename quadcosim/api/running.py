"""Running scenarios from Python: one run, many (a list or a grid, in local processes or on Dask), a sweep file,
the paper's study, an SSP export, the comparison of a controller FMU of your own."""

from __future__ import annotations

import os
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..cosim.provenance import provenance
from ..cosim.scenario import Scenario
from ..cosim.sink import DEFAULT_FORMAT, STUDY_FORMAT
from ..errors import UsageError
from ..lifetime import script_hidden_from_children
from .result import Result
from .scenarios import scenario_path

if TYPE_CHECKING:  # pragma: no cover - for the type hints only
    import pandas

    from ..benchmark.compare import Comparison
    from ..study.reproduce import StudyResult
    from ..study.robustness_study import RobustnessStudy


def run(
    scenario: Scenario,
    out: str | Path | None = None,
    *,
    plots: bool | None = None,
    progress: bool = False,
    timeseries: str = DEFAULT_FORMAT,
) -> Result:
    """Run one scenario and return its Result. With `out`, also write the run's folder as `quadcosim run --out`
    does (time series in format `timeseries`, metrics.json, and figures unless `plots=False`). A run the FMUs stop
    is returned with `completed` False; a scenario the FMUs refuse at initialization raises InitializationError."""
    from ..cosim.runner import run as _run

    if not isinstance(scenario, Scenario):
        raise UsageError(f"run: expected a Scenario (quadcosim.load or quadcosim.scenario), got {type(scenario).__name__}")
    out_dir = Path(out) if out is not None else None
    summary = _run(scenario, out_dir, plots=bool(out_dir) if plots is None else plots, progress=progress, timeseries=timeseries)
    res = summary.result
    rows = res.rows
    mets = summary.metrics
    prov = mets.get("provenance") or provenance({c.name: c.fmu for c in scenario.components.values()})
    return Result(
        scenario=scenario,
        time=res.time[:rows].copy(),
        data=res.data[:rows].copy(),
        signals=[c.name for c in res.columns],
        units={c.name: c.unit for c in res.columns},
        metrics=mets,
        provenance=prov,
        out_dir=out_dir,
    )


def _one(scenario: Scenario, out: str | None, timeseries: str) -> Result:
    """A worker's task (local process or Dask): one run."""
    return run(scenario, Path(out) / scenario.name if out else None, timeseries=timeseries)


def _ignore_sigint() -> None:
    """Local workers leave Ctrl-C to the caller, which stops them."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_many(
    scenarios: Iterable[Scenario],
    *,
    jobs: int | None = None,
    scheduler: Any = None,
    out: str | Path | None = None,
    timeseries: str = DEFAULT_FORMAT,
) -> list[Result]:
    """Run several scenarios (a list, or `grid(...)`) and return their Results in the same order.

    Locally by default, in `jobs` worker processes (default: one per core, at most one per scenario; 1: one after
    the other in this process). `scheduler` runs them on Dask instead: "local" (a LocalCluster of `jobs` workers),
    an address ("tcp://host:8786"; the workers must read the same FMU paths) or a `distributed.Client`. With
    `out`, each run also writes `out/<scenario name>/` (names must differ)."""
    scs = list(scenarios)
    for i, sc in enumerate(scs):
        if not isinstance(sc, Scenario):
            raise UsageError(f"run_many: item {i} is a {type(sc).__name__}, not a Scenario")
    if out is not None:
        names = [sc.name for sc in scs]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise UsageError(f"run_many(out=...): the scenario names {', '.join(twice)} occur twice; name them apart")
    if jobs is not None and jobs < 1:
        raise UsageError(f"run_many: jobs = {jobs}: must be at least 1")
    if not scs:
        return []
    folder = str(out) if out is not None else None
    if scheduler is not None:
        return _on_dask(scs, scheduler, jobs, folder, timeseries)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    n = min(jobs or cores, len(scs))
    if n == 1:
        return [_one(sc, folder, timeseries) for sc in scs]
    with script_hidden_from_children():  # a script without a main guard works as pasted
        pool = ProcessPoolExecutor(max_workers=n, mp_context=get_context("spawn"), initializer=_ignore_sigint)
        try:
            futures = [pool.submit(_one, sc, folder, timeseries) for sc in scs]
            results = [f.result() for f in futures]
        except BaseException:
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    return results


def _on_dask(scs: list[Scenario], scheduler: Any, jobs: int | None, out: str | None, timeseries: str) -> list[Result]:
    from ..sweeps.run import connect, shutdown

    with script_hidden_from_children():  # a script without a main guard works as pasted
        if isinstance(scheduler, str):
            client, cluster = connect(None if scheduler == "local" else scheduler, jobs, "qc.run_many")
        else:
            client, cluster = scheduler, None
        try:
            futures = [client.submit(_one, sc, out, timeseries, pure=False) for sc in scs]
            return client.gather(futures)
        finally:
            if cluster is not None:
                shutdown(client, cluster)


@dataclass
class SweepResult:
    """A sweep's record: one row per run (`rows`, as in runs.csv: id, controller, draw, the varied values, status,
    error, the metrics) and its summary (summary.json), in the folder `out`."""

    out: Path
    planned: int
    complete: bool
    rows: list[dict[str, Any]]
    summary: dict[str, Any]

    def to_pandas(self) -> pandas.DataFrame:
        """The rows as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError:
            raise UsageError("SweepResult.to_pandas() needs pandas: pip install pandas (the rows are in .rows)") from None
        return pd.DataFrame(self.rows)


def sweep(
    file: str | Path,
    out: str | Path | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    fmus: str | None = None,
    fmu_dir: str | Path | None = None,
    upload: bool = False,
    progress: bool = False,
) -> SweepResult:
    """Run a sweep file as `quadcosim sweep` does (docs/sweeps.md): every run recorded in `out/runs.csv`
    (default results/sweeps/<name>), then summarised; `resume` skips the runs already recorded."""
    import json

    from ..sweeps import parse as SW
    from ..sweeps.run import run_sweep

    sw = SW.load(Path(file), Path(fmu_dir) if fmu_dir is not None else None, fmus)
    folder = Path(out) if out is not None else Path("results") / "sweeps" / sw.name
    outcome = run_sweep(
        sw, folder, scheduler=scheduler, workers=workers, resume=resume, upload=upload, progress=progress, echo=lambda s: None
    )
    rows = _read_rows(folder / "runs.csv")
    summary_file = folder / "summary.json"
    summary = json.loads(summary_file.read_text(encoding="utf-8")) if summary_file.is_file() else {}
    return SweepResult(folder, outcome.planned, outcome.complete, rows, summary)


def _read_rows(path: Path) -> list[dict[str, Any]]:
    """runs.csv as dicts: numbers as floats (the draw as an int), empty cells as None, text as text."""
    import csv

    def value(key: str, text: str) -> Any:
        if text == "":
            return None
        if key in ("id", "controller", "status", "error", "worker", "check"):
            return text
        try:
            return int(text) if key == "draw" else float(text)
        except ValueError:
            return text

    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return [{k: value(k, v) for k, v in row.items()} for row in csv.DictReader(f)]


def reproduce(
    out: str | Path = Path("results") / "reproduce",
    *,
    jobs: int | None = None,
    fmus: str | None = None,
    fmu_dir: str | Path | None = None,
    resume: bool = False,
    timeseries: str = STUDY_FORMAT,
    robustness: str = "full",
    cache: str | Path | None = None,
    run_figures: bool = False,
) -> StudyResult:
    """The paper's study as `quadcosim reproduce` runs it; returns its tables (`tables`, as tables.json) and the
    folder holding report.md and report.html (`out`). `robustness`: "full", "quick" or "off", the robustness section
    (tables["robustness"]); `cache` the folder of its reused batteries (default results/battery_cache);
    `run_figures`: each run's own figures in its folder too (`--run-figures`)."""
    from ..benchmark.compare import CACHE_DEFAULT
    from ..cosim.scenario import fmu_dir_default
    from ..study.reproduce import run_study

    if robustness not in ("full", "quick", "off"):
        raise UsageError(f"robustness={robustness!r}: must be 'full', 'quick' or 'off'")
    folder = Path(fmu_dir) if fmu_dir is not None else fmu_dir_default(fmus)
    return run_study(
        Path(out),
        jobs=jobs,
        fmu_dir=folder,
        resume=resume,
        progress=False,
        timeseries=timeseries,
        robustness=None if robustness == "off" else robustness,
        cache_dir=Path(cache) if cache is not None else CACHE_DEFAULT,
        run_figures=run_figures,
    )


def export_ssp(scenario: Scenario | str | Path, path: str | Path) -> Path:
    """Write `scenario` (a Scenario, or a scenario file or name) as an SSP 1.0 archive for other tools; its FMUs
    must be FMI 2.0 (native-fmi2 or python). Returns the path written."""
    from ..cosim.scenario import load as _load
    from ..interop.ssp import export_ssp as _export

    sc = scenario if isinstance(scenario, Scenario) else _load(scenario_path(scenario))
    target = Path(path)
    if target.suffix != ".ssp":
        raise UsageError(f"{target}: the file name must end in .ssp")
    _export(sc, target)
    return target


def compare(
    fmu: str | Path,
    out: str | Path | None = None,
    *,
    quick: bool = False,
    fmus: str = "native-fmi2",
    against: list[str] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    cache: str | Path | None = None,
    timeout: float | None = None,
    mapping: dict[str, str] | None = None,
    progress: bool | None = None,
) -> Comparison:
    """A controller FMU of your own through the robustness battery beside the built-in controllers, as
    `quadcosim compare` runs it (docs/benchmark.md): the interface checked first (an InterfaceError listing what is
    missing), then the battery (`quick`: few draws, short runs), ranked; the report in `out` (default
    results/compare_<model>). `fmus` picks the forms of the plant, sensor, actuator and built-in controllers;
    `cache` the folder of the built-ins' reused batteries (default results/battery_cache); `mapping` the FMU's own
    names of the interface's variables ({"roll": "phi", ...}, as `--map`); `progress` a line per round on stderr
    (None: live on a terminal; False: none)."""
    from ..benchmark.compare import CACHE_DEFAULT
    from ..benchmark.compare import compare as _compare
    from ..benchmark.interface import check_interface

    folder = Path(out) if out is not None else Path("results") / f"compare_{check_interface(Path(fmu), mapping).model}"
    return _compare(
        Path(fmu),
        folder,
        quick=quick,
        kind=fmus,
        workers=workers,
        scheduler=scheduler,
        cache_dir=Path(cache) if cache is not None else CACHE_DEFAULT,
        timeout=timeout,
        against=against,
        echo=lambda msg: None,
        progress=progress,
        mapping=mapping,
    )


def robustness(
    out: str | Path = Path("results") / "robustness",
    *,
    quick: bool = False,
    fmus: str = "native-fmi2",
    fmu_dir: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    cache: str | Path | None = None,
    constraint: str = "flight",
    loop: str = "ideal",
    controller_rates: str | None = None,
) -> RobustnessStudy:
    """The built-in controllers through the robustness battery at their defaults and at matched robustness, as
    `quadcosim robustness` runs it (docs/benchmark.md): `batteries` (ranked), `matched` (the tuned gains, the Pareto
    fronts), the report in `out`. `fmus` picks the forms of every FMU of the loops, `fmu_dir` a folder holding all of
    them instead; `cache` the folder of reused batteries (default results/battery_cache). Which conclusions of the
    ideal loop hold: `quadcosim.study.robustness_study.conclusions(result.batteries, result.matched)`. `constraint`
    ("flight", "delay-samples") also tunes every controller continuously under both (`tuned`: constraint -> {Model:
    record}; robustness.json's matched.<Model> the named one's); "grid" skips that. `controller_rates` ("1000,500,250"):
    all of it again with the controller at each rate, the rankings side by side (`rates`; docs/benchmark.md). `loop`:
    "ideal", "realistic" (docs/realistic.md; at the grid only) or "both" (the realistic loop's in `other`)."""
    if constraint not in ("flight", "delay-samples", "grid"):
        raise UsageError(f"constraint {constraint!r}: one of flight, delay-samples, grid")
    if loop not in ("ideal", "realistic", "both"):
        raise UsageError(f"loop {loop!r}: one of ideal, realistic, both")
    from ..benchmark.compare import CACHE_DEFAULT, battery_config
    from ..benchmark.rates import parse_rates
    from ..study.robustness_study import run as _run

    rates = () if controller_rates is None else parse_rates(controller_rates, battery_config(quick, None), "controller_rates")

    return _run(
        Path(out),
        quick=quick,
        kind=fmus,
        fmu_dir=Path(fmu_dir) if fmu_dir is not None else None,
        workers=workers,
        scheduler=scheduler,
        cache_dir=Path(cache) if cache is not None else CACHE_DEFAULT,
        echo=lambda msg: None,
        constraint=None if constraint == "grid" else constraint,
        loop=loop,
        rates=rates,
    )


def margins(
    fmu: str | Path,
    *,
    quick: bool = False,
    fmus: str = "native-fmi2",
    parameters: dict[str, float] | None = None,
    check: bool = False,
    workers: int | None = 0,
    scheduler: str | None = None,
) -> list[dict[str, Any]]:
    """A controller FMU's stability margins measured on the co-simulated loop broken at the plant input, as
    `quadcosim margins --json` prints them (docs/margins.md): one dict per inertia phase ("J0", "J1"; `quick`: 3 s
    runs, J0 only) with "axes" (roll, pitch, yaw: gain, phase, delay and disk margins, crossover) and "multiloop" (the
    disk margin of the three loops at once). `parameters` set the controller's; `check` adds, to each dict, the
    time-domain delay margins ("time_domain": actuator and sensor side) and whether the integer and continuous delay
    margins agree to one sample ("agreement"). The interface is checked first (InterfaceError)."""
    from ..benchmark.margins import as_json, run_margins

    m = run_margins(Path(fmu), kind=fmus, quick=quick, parameters=parameters, check=check, workers=workers, scheduler=scheduler)
    if m.get("error"):
        raise UsageError(f"{fmu}: no margins: {m['error']}")
    out = as_json(m)
    if check:
        for entry in out:
            entry["time_domain"], entry["agreement"] = m["time_domain"], m["agreement"]
    return out
