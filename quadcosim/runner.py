"""Runs one scenario end to end: co-simulation, streamed time series, metrics, figures, all atomic."""

from __future__ import annotations

import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import metrics as M
from .master import RunResult, SimulationError
from .results import CsvSink, ForkedCsvSink, atomic_write_json, can_fork_writer
from .scenario import Scenario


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


def signal_map(sc: Scenario, columns) -> M.SignalMap:
    ctrl = sc.controller
    return M.SignalMap.from_columns([c.name for c in columns], sc.role("plant").name, sc.role("reference").name,
                                    ctrl.name if ctrl else None)


def scenario_info(sc: Scenario) -> dict:
    ctrl = sc.controller
    return {
        "name": sc.name,
        "description": sc.description,
        "source": str(sc.source) if sc.source else None,
        "controller": ctrl.model if ctrl else None,
        "algorithm": sc.algorithm,
        "start": sc.start, "stop": sc.stop, "step": sc.step,
        "parameters": {c.name: dict(c.parameters) for c in sc.components.values()},
        "fmus": {c.name: c.model for c in sc.components.values()},
        "reference_assumption": "Theta_d(t) = 0.2 sin(0.5 t) [1, 1, 1] rad unless the reference parameters say otherwise "
                                "(the paper does not state its reference; DESIGN section 4)",
    }


def run(sc: Scenario, out_dir: Path | None = None, *, plots: bool = True, progress: bool | None = None,
        keep: bool = True) -> RunSummary:
    """Run `sc`; with `out_dir`, stream timeseries.csv and write metrics.json (+ figures) atomically."""
    master = sc.master()
    draw = plots and keep
    # The CSV writer (and, at the end, the figures) in a helper process on another core; forked first,
    # before any FMU is loaded or a progress thread runs.
    forked = None
    if out_dir is not None and can_fork_writer():
        forked = ForkedCsvSink(out_dir / "timeseries.csv", keep_rows=master.n_steps if draw else 0)
    sink: ForkedCsvSink | CsvSink | None = forked
    bar = None
    try:
        if progress is None:
            progress = sys.stderr.isatty()
        cb = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=master.n_steps, unit="step", unit_scale=True, desc=sc.name, leave=False)
            last = [0]

            def cb(k: int) -> None:
                bar.update(k - last[0])
                last[0] = k

        acc: list[M.MetricsAccumulator] = []
        result_columns: list = []

        def columns_known(columns) -> None:
            result_columns[:] = [columns]
            if forked is not None:
                forked.set_columns(columns)

        def stream(t: np.ndarray, data: np.ndarray) -> None:
            nonlocal sink
            if not acc:
                acc.append(M.MetricsAccumulator(signal_map(sc, result_columns[0]), sc.step, sc.start, sc.stop,
                                                sc.controller.model if sc.controller else ""))
            acc[0].update(t, data)
            if out_dir is not None:
                if sink is None:
                    sink = CsvSink(out_dir / "timeseries.csv", result_columns[0])
                sink(t, data)

        t0 = _time.perf_counter()
        result = master.run(sink=_ColumnsAware(columns_known, stream), keep=keep, progress=cb)
        wall = _time.perf_counter() - t0
        if acc:
            mets = acc[0].result()
        else:
            mets = {}
        mets = {"scenario": scenario_info(sc), "rows": result.rows, "wall_time_s": wall,
                "completed": result.error is None,
                "error": str(result.error) if result.error else None,
                **mets}
        if out_dir is not None:
            if sink is None:  # failed before the first chunk: still an (empty) valid table
                sink = CsvSink(out_dir / "timeseries.csv", result.columns)
            elif forked is not None:
                forked.set_columns(result.columns)
            sink.commit()
            if draw and result.rows > 1:
                args = (signal_map(sc, result.columns), out_dir, sc.name, sc.controller.model if sc.controller else "")
                if forked is not None:
                    forked.figures(*args)
                else:
                    from .plots import figures

                    figures(result.time, result.data, *args)
            if forked is not None:
                forked.close()
            sink = None
            atomic_write_json(out_dir / "metrics.json", mets)
        return RunSummary(sc, result, mets, out_dir, wall)
    finally:
        if sink is not None:
            sink.abort()
        if bar is not None:
            bar.close()


class _ColumnsAware:
    """A sink that learns the record's columns from the master before the first chunk."""

    def __init__(self, on_columns, fn) -> None:
        self.on_columns = on_columns
        self.fn = fn

    def set_columns(self, columns) -> None:
        self.on_columns(columns)

    def __call__(self, t, data) -> None:
        self.fn(t, data)


__all__ = ["run", "RunSummary", "SimulationError", "signal_map", "scenario_info"]
