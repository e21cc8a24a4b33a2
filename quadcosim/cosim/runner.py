"""Runs one scenario end to end: co-simulation, streamed time series, metrics, figures, into a result folder
replaced as a whole (one complete run or the previous one, never a mix)."""

from __future__ import annotations

import os
import sys
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ResultWriteError, UsageError
from . import metrics as M
from . import spectra as SP
from .master import RunResult
from .provenance import provenance
from .results import ResultFolder, atomic_write_json
from .scenario import Scenario
from .sink import DEFAULT_FORMAT, Column, FileSink, ForkedSink, can_fork, timeseries_format


@dataclass
class RunSummary:
    scenario: Scenario
    result: RunResult
    metrics: dict
    out_dir: Path | None
    wall: float

    @property
    def ok(self) -> bool:
        return self.result.error is None


def signal_map(sc: Scenario, columns: list[Column]) -> M.SignalMap:
    """The columns the metrics read, found through each component's variable map (an FMU with names of its own)."""
    ctrl, actuator = sc.controller, sc.role("actuator")
    aliases = {f"{c.name}.{ours}": f"{c.name}.{theirs}" for c in sc.components.values() for ours, theirs in c.map.items()}
    return M.SignalMap.from_columns(
        [c.name for c in columns],
        sc.role("plant").name,
        sc.role("reference").name,
        ctrl.name if ctrl else None,
        actuator.name if actuator else None,
        aliases,
    )


def controller_model(sc: Scenario) -> str:
    """The model name of the scenario's controller ("" without one)."""
    return sc.controller.model if sc.controller else ""


def scenario_info(sc: Scenario) -> dict:
    """What a run's metrics.json says of its scenario (a multi-rate run's also names the components' own steps)."""
    ctrl = sc.controller
    info = {
        "name": sc.name,
        "description": sc.description,
        "source": str(sc.source) if sc.source else None,
        "controller": ctrl.model if ctrl else None,
        "algorithm": sc.algorithm,
        "engine": sc.engine,
        "start": sc.start,
        "stop": sc.stop,
        "step": sc.step,
        "parameters": {c.name: dict(c.parameters) for c in sc.components.values()},
        "fmus": {c.name: c.model for c in sc.components.values()},
        "reference_assumption": "Theta_d(t) = 0.2 sin(0.5 t) [1, 1, 1] rad unless the reference parameters say otherwise "
        "(the paper does not state its reference; docs/design.md section 4)",
    }
    if own_steps(sc):
        info["component_steps"] = own_steps(sc)
    return info


def own_steps(sc: Scenario) -> dict[str, float]:
    """The communication steps of the components that have one of their own (multi-rate; empty for a single-rate run)."""
    return {c.name: c.step for c in sc.components.values() if c.step is not None}


def run_identity(sc: Scenario) -> str:
    """A hash of what determines a run's result: the FMU files' bytes, every parameter, the time grid, the algorithm
    and the wiring (a result folder whose manifest carries the same identity holds this run)."""
    import hashlib
    import json

    fmus = {}
    for c in sc.components.values():
        h = hashlib.sha256()
        with open(c.fmu, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        fmus[c.name] = h.hexdigest()
    what = {
        "fmus": fmus,
        "parameters": {c.name: dict(sorted(c.parameters.items())) for c in sc.components.values()},
        "grid": [sc.start, sc.stop, sc.step],
        "algorithm": sc.algorithm,
        "connections": sorted((c.src, c.dst) for c in sc.connections),
    }
    if own_steps(sc):  # only a multi-rate run's identity names them: every single-rate identity stays as it was
        what["steps"] = own_steps(sc)
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:32]


class _RunSink:
    """The sink the runner gives the master: every chunk to the metrics and, with an output folder, to the file."""

    def __init__(self, sc: Scenario, file: FileSink | None) -> None:
        self.sc = sc
        self.file = file
        self.columns: list[Column] = []
        self.acc: M.MetricsAccumulator | None = None
        self.spectra: SP.SpectrumAccumulator | None = None

    def set_columns(self, columns: list[Column]) -> None:
        self.columns = columns
        if self.file is not None:
            self.file.set_columns(columns)

    def write(self, time: np.ndarray, data: np.ndarray) -> None:
        sc = self.sc
        if self.acc is None:
            sm = signal_map(sc, self.columns)
            self.acc = M.MetricsAccumulator(sm, sc.step, sc.start, sc.stop, controller_model(sc))
            self.spectra = _spectra(sc, sm, self.acc.windows)
        self.acc.update(time, data)
        if self.spectra is not None:
            self.spectra.update(time, data)
        if self.file is not None:
            self.file.write(time, data)

    def metrics(self) -> dict:
        if self.acc is None:
            return {}
        out = self.acc.result()
        if self.spectra is not None:
            out["spectra"] = self.spectra.result()
        return out


def _spectra(sc: Scenario, sm: M.SignalMap, windows: dict) -> SP.SpectrumAccumulator | None:
    """The spectra of a run whose actuator adds its test excitation (cosim.spectra); None otherwise."""
    excitation = SP.excitation_of(sc)
    if excitation is None or sm.applied is None:
        return None
    return SP.SpectrumAccumulator(*excitation, sm.tau, sm.applied, sc.step, sc.start, windows)


def _file_sink(
    out_dir: Path | None, keep_rows: int, draw: bool, fmt: str = DEFAULT_FORMAT, controller: str = ""
) -> FileSink | None:
    """The time series in `out_dir` in format `fmt` (sink.FORMATS), written by a forked helper where that is safe
    (and there the figures drawn too: their module warmed up for the run's `controller` model meanwhile)."""
    if out_dir is None:
        return None
    file = timeseries_format(fmt).sink(out_dir)
    if not can_fork():
        return file
    return ForkedSink(file, keep_rows=keep_rows, preload=(("quadcosim.cosim.plots", controller),) if draw else ())


def _progress_bar(
    sc: Scenario, n: int, progress: bool | None | Callable[[int], None]
) -> tuple[Callable[[int], None] | None, Any]:
    """(callback for the master, the bar to close) for a progress bar on a terminal; (None, None) without one; a
    callable `progress` is the callback itself (it gets the number of steps done)."""
    if callable(progress):
        return progress, None
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=n, unit="step", unit_scale=True, desc=sc.name, leave=False)
    last = [0]

    def cb(k: int) -> None:
        bar.update(k - last[0])
        last[0] = k

    return cb, bar


def run(
    sc: Scenario,
    out_dir: Path | None = None,
    *,
    plots: bool = True,
    progress: bool | None | Callable[[int], None] = None,
    keep: bool = True,
    timeseries: str = DEFAULT_FORMAT,
    extra: Callable[[Path, RunResult], None] | None = None,
) -> RunSummary:
    """Run `sc`; with `out_dir`, write the time series (format `timeseries`, one of sink.FORMATS), metrics.json
    (+ figures) into a fresh sibling folder (progress: a bar on a terminal, True/False to force it, or a callback
    given the steps done) that replaces `out_dir` as a whole at the end (cosim.results.ResultFolder): never a mix of
    two runs. `extra(folder, result)` may write more files into the run's folder before it is committed (the study
    keeps its analysis of the run there)."""
    fmt = timeseries_format(timeseries, "timeseries")
    master = sc.master()
    if keep:
        _check_memory(sc, master.n_steps, copies=2 if (plots and out_dir is not None) else 1)
    if out_dir is None:
        return _run(sc, master, None, None, plots, progress, keep)
    out_dir = Path(out_dir)
    with ResultFolder(out_dir) as folder:
        try:
            summary = _run(sc, master, folder, out_dir, plots, progress, keep, fmt.key, extra)
        except OSError as exc:
            raise ResultWriteError(_write_failure(out_dir, exc)) from None
        except RuntimeError as exc:
            if "writ" not in str(exc):  # the writer helper's failure (a full disk, ...): one line of it
                raise
            raise ResultWriteError(_write_failure(out_dir, exc)) from None
        return summary


def _check_memory(sc: Scenario, n_steps: int, copies: int) -> None:
    """Refuse, before anything is allocated, a record kept in memory that is larger than this machine's memory."""
    from .scenario import fmu_variables

    cols = 1 + sum(sum(1 for v in fmu_variables(c.fmu).values() if v.causality == "output") for c in sc.components.values())
    need = n_steps * cols * 8 * copies
    try:
        have = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return
    if need > have:
        raise UsageError(
            f"{sc.source or sc.name}: {n_steps:,} steps x {cols} columns need {need / 2**30:.1f} GiB to keep the record "
            f"in memory, more than this machine's {have / 2**30:.1f} GiB; pass --stream-only (no figures), or a longer step"
        )


def _write_failure(out_dir: Path, exc: BaseException) -> str:
    """One line: the folder and the last line of the failure (the writer helper sends a whole traceback)."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    reason = lines[-1] if lines else type(exc).__name__
    if isinstance(exc, OSError) and exc.strerror:
        reason = f"{exc.strerror} ({exc.filename})" if exc.filename else exc.strerror
    return f"cannot write the results into {out_dir}: {reason}; {out_dir} is left as it was before this run"


def _run(
    sc: Scenario,
    master: Any,
    folder: ResultFolder | None,
    out_dir: Path | None,
    plots: bool,
    progress: bool | None | Callable[[int], None],
    keep: bool,
    fmt: str = DEFAULT_FORMAT,
    extra: Callable[[Path, RunResult], None] | None = None,
) -> RunSummary:
    draw = plots and keep
    # The CSV writer (and, at the end, the figures) in a helper process on another core; forked first,
    # before any FMU is loaded or a progress thread runs.
    file = _file_sink(folder.path if folder else None, master.n_steps if draw else 0, draw, fmt, controller_model(sc))
    bar = None
    try:
        cb, bar = _progress_bar(sc, master.n_steps, progress)
        record = _RunSink(sc, file)
        t0 = _time.perf_counter()
        result = master.run(sink=record, keep=keep, progress=cb)
        wall = _time.perf_counter() - t0
        mets = {
            "scenario": scenario_info(sc),
            "run_id": folder.run_id if folder else None,
            "rows": result.rows,
            "wall_time_s": wall,
            "engine": result.engine,
            "completed": result.error is None,
            "error": str(result.error) if result.error else None,
            "error_time": getattr(result.error, "time", None),
            "error_instance": getattr(result.error, "instance", None),
            "fmu_log": result.log[-200:],
            **record.metrics(),
        }
        if folder is not None:
            f = timeseries_format(fmt)
            mets["timeseries"] = {"file": f.file, "format": f.key, "description": f.description}
            mets["provenance"] = provenance({c.name: c.fmu for c in sc.components.values()})
        if file is not None and folder is not None:
            if bar is not None:  # the bar stays while the files are written, saying so
                bar.set_description(
                    f"{sc.name}: writing {timeseries_format(fmt).file}, metrics.json" + (", figures" if draw else "")
                )
                bar.refresh()
            _write_files(sc, folder.path, file, result, draw, mets)
            file = None
            if extra is not None:
                extra(folder.path, result)
            folder.commit({"scenario": sc.name, "identity": run_identity(sc), "completed": result.error is None})
        return RunSummary(sc, result, mets, out_dir, wall)
    finally:
        if file is not None:
            file.abort()
        if bar is not None:
            bar.close()


def _write_files(sc: Scenario, out_dir: Path, file: FileSink, result: RunResult, draw: bool, mets: dict) -> None:
    """Commit the time series, draw the figures (in the writer's helper when there is one), write metrics.json."""
    file.set_columns(result.columns)  # a run that failed before its first chunk: still an (empty) valid table
    file.commit()
    if draw and result.rows > 1:
        args = (signal_map(sc, result.columns), out_dir, sc.name, controller_model(sc))
        if isinstance(file, ForkedSink):
            file.call("quadcosim.cosim.plots:figures_in_two", *args)
        else:
            from .plots import figures  # matplotlib only when there are figures to draw

            figures(result.time, result.data, *args)
    if isinstance(file, ForkedSink):
        file.close()
    atomic_write_json(out_dir / "metrics.json", mets)
