"""A sweep's cost per run against the compiled engine's for the same runs, before and after the batched lean sweep, in
one run (issue 28 item 2).

    python benchmarks/sweep_rate.py [--draws 8] [--workers 1] [--repeat 1] [--sweep monte_carlo]

The sweep (scenarios/sweeps/monte_carlo.toml by default: five controllers on the paper scenario, 80 s, native FMUs)
cut to `--draws` draws, run three ways, interleaved `--repeat` times:

- engine: each run's loop alone in this process, one after the other (the master's run, nothing kept): the compiled
  engine's time for the same runs;
- sweep, as before: `run_sweep` with one task per run and the full metrics (`per_task=1, full_metrics=True`);
- sweep, now: `run_sweep` as `quadcosim sweep` runs it (native runs batched per task, the lean metrics when every
  recorded metric is one of theirs).

Each sweep runs on a local cluster of `--workers` workers into a fresh folder; its runs' phase is the time from the
cluster's being up to the last run's record (start-up, planning and the summary's figures apart, printed too). The
per-run cost is workers x that phase / runs, and its ratio to the engine's time per run; beside it the CPU time of the
whole sweep (the client with its scheduler, the workers and their run processes, start-up and summary included) per
run against the engine's CPU time per run, the figure that a loaded machine moves least. Prints the load average
before and after, and whether the two sweeps' records hold the same numbers (runs.csv's metric cells, bit for bit).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from quadcosim.cosim.scenario import find_scenario  # noqa: E402
from quadcosim.sweeps import parse as SW  # noqa: E402
from quadcosim.sweeps import run as RUN  # noqa: E402


class _Clock:
    """The time `run_sweep` spends in its runs' phase: `_execute` less the cluster's start (`connect`)."""

    def __init__(self) -> None:
        self.spent = {"_execute": 0.0, "connect": 0.0}
        self._real = {name: getattr(RUN, name) for name in self.spent}

    def _timed(self, name: str):
        real = self._real[name]

        def timed(*a, **k):
            t0 = time.perf_counter()
            try:
                return real(*a, **k)
            finally:
                self.spent[name] += time.perf_counter() - t0

        return timed

    def __enter__(self) -> _Clock:
        for name in self.spent:
            setattr(RUN, name, self._timed(name))
        return self

    def __exit__(self, *exc: object) -> None:
        for name, real in self._real.items():
            setattr(RUN, name, real)

    @property
    def phase(self) -> float:
        """Seconds of the runs' phase."""
        return self.spent["_execute"] - self.spent["connect"]


def _cpu() -> float:
    """CPU seconds (user + system) of this process and of its children that ended (a local cluster's workers and
    their run processes, once the cluster is closed)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _engine(sweep) -> tuple[float, float]:
    """Wall and CPU seconds of the compiled engine alone over every run of the sweep, one after the other here."""
    total = cpu = 0.0
    for r in sweep.plan():
        sc = RUN.resolved(r.scenario)
        t0, c0 = time.perf_counter(), time.process_time()
        sc.master().run(sink=None, keep=False)
        total += time.perf_counter() - t0
        cpu += time.process_time() - c0
    return total, cpu


def _sweep(sweep, folder: Path, workers: int, **kw) -> tuple[float, float, float, float]:
    """(the whole run_sweep's wall time, its runs' phase, the runs' own wall times in the workers summed, the CPU time
    of the whole sweep: client, workers and run processes) of the sweep into `folder`."""
    with _Clock() as clock:
        t0, c0 = time.perf_counter(), _cpu()
        out = RUN.run_sweep(sweep, folder, workers=workers, progress=False, echo=lambda s: None, **kw)
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
    if not out.complete or out.counts.get("ok", 0) != out.planned:
        raise SystemExit(f"the sweep into {folder} did not complete: {out.counts}")
    with open(folder / "runs.csv", encoding="utf-8", newline="") as f:
        run_s = sum(float(row["wall_s"]) for row in csv.DictReader(f))
    return wall, clock.phase, run_s, cpu


def _cells(folder: Path, metrics: list[str]) -> dict[str, list[str]]:
    """runs.csv's metric cells by run id."""
    with open(folder / "runs.csv", encoding="utf-8", newline="") as f:
        return {row["id"]: [row[m] for m in metrics] for row in csv.DictReader(f)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default="monte_carlo", help="a sweep file or the name of one of the project's")
    ap.add_argument("--draws", type=int, default=8)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    load0 = os.getloadavg()
    sweep = SW.load(find_scenario(args.sweep, "scenarios/sweeps"))
    sweep = dataclasses.replace(sweep, draws=args.draws, _plan=None)
    n = len(sweep.plan())
    ways = {"before": {"per_task": 1, "full_metrics": True}, "now": {}}
    got: dict[str, list[tuple[float, float, float, float]]] = {k: [] for k in ways}
    engine = []
    with tempfile.TemporaryDirectory(prefix="sweep_rate-") as tmp:
        for rep in range(args.repeat):
            engine.append(_engine(sweep))
            for name, kw in ways.items():
                got[name].append(_sweep(sweep, Path(tmp) / f"{name}{rep}", args.workers, **kw))
        engine.append(_engine(sweep))
        same = _cells(Path(tmp) / "before0", sweep.recorded_metrics) == _cells(Path(tmp) / "now0", sweep.recorded_metrics)
    e, ecpu = (statistics.median(t[k] for t in engine) / n for k in range(2))
    print(f"{sweep.name}: {n} runs of {sweep.stop:g} s, {args.workers} worker(s), {args.repeat} round(s) (medians)")
    print(f"  load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    print(f"  compiled engine alone: {1e3 * e:.1f} ms a run ({1e3 * ecpu:.1f} ms of CPU)")
    for name, times in got.items():
        wall, phase, run_s, cpu = (statistics.median(t[k] for t in times) for k in range(4))
        per = args.workers * phase / n
        print(
            f"  sweep {name:6s}: {wall:.2f} s in all, runs' phase {phase:.2f} s: {1e3 * per:.1f} ms a run, "
            f"{per / e:.3f}x the engine's (in the workers {1e3 * run_s / n:.1f} ms a run, {run_s / n / e:.3f}x); "
            f"CPU of the whole sweep {1e3 * cpu / n:.1f} ms a run, {cpu / n / ecpu:.3f}x the engine's"
        )
    print(f"  the two records' metric cells equal: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
