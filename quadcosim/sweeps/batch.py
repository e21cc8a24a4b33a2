"""Runs batches of scenarios built in code through the sweep machinery (Dask, several runs per task), without a record.

The robustness battery probes a loop many times, and which runs it needs next depends on the last results (a
bisection): it hands over one batch at a time and keeps one cluster for all of them. Each run is a sweep run
(`run.run_task`): in a child process (sweeps/isolation.py: a fresh one per run, or the worker's long-lived one for
native FMUs this project built), so that a crash or an `exit` ends that child only, a run past the timeout is killed
even inside a step that never returns, and the result is a dict {status, error, fail_time_s, wall_s, metrics} that
never raises. `workers=0` runs the batch from this process one run after the other (the same `run_task` and children,
no Dask).

A round's runs go to the cluster as a few tasks of decreasing size (`guided`: the largest first, the last of one run
each, the runs dealt out in turn so that the long and the short ones spread), not one task per run: a task costs the
scheduler and the worker milliseconds that a battery's runs of a tenth of a second would otherwise pay each, and tasks
of equal size leave a thread idle at a round's end for half a task on average, the small last ones for less than a run.
A worker lost in a task gives each of its runs that error (not cached: measured again next time). The runs are lean
(sweeps.child: only the metrics a battery reads, bit for bit the full ones) unless `lean` is False. `runs` counts the
runs made, `run_s` sums their wall times (in the worker, child included), `engine_s` the co-simulation loops' own
(instantiation and loop, in the child: what the compiled engine takes for the same run) and `round_s` the rounds' wall
times.
"""

from __future__ import annotations

import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TextIO

from ..cosim.scenario import Scenario
from ..lifetime import script_hidden_from_children
from .isolation import close_run_processes
from .plan import run_id
from .run import connect, require_dask, resolved, run_task, run_tasks, shutdown

__all__ = ["Batches", "Call", "RoundProgress", "Spent", "guided", "require_dask", "run_batch"]


@dataclass(frozen=True)
class Call:
    """A computation a battery's coroutine hands over with its runs (in a batch of `Batches.run`): fn(*args) in a
    worker of the cluster (here without one), its value in the place of a run's result. For what costs the client
    seconds between two rounds while the workers wait, such as the margins of a measurement's runs; fn and args travel
    by pickle, and fn must give the same value in any process (no state of the client's)."""

    fn: Callable[..., Any]
    args: tuple = ()


GUIDE = 2  # a task of a round holds 1 / (GUIDE x threads) of the runs not yet given to one


def guided(n: int, threads: int) -> list[list[int]]:
    """The runs 0 .. n - 1 of a round as tasks of decreasing size, largest first (guided self-scheduling): each holds
    1 / (GUIDE x threads) of the runs left, down to tasks of one run, so that the threads, taking the tasks in turn as
    they free up, end the round within about one run of each other (equal tasks leave a thread idle for half a task
    on average). The runs are dealt in turn to the tasks that have room, so that the long and the short spread."""
    sizes, left = [], n
    while left:
        sizes.append(max(1, -(-left // (GUIDE * max(1, threads)))))
        left -= sizes[-1]
    out: list[list[int]] = [[] for _ in sizes]
    run = 0
    while run < n:
        for g, size in enumerate(sizes):
            if len(out[g]) < size and run < n:
                out[g].append(run)
                run += 1
    return out


def run_batch(specs: list[tuple[str, Scenario]], timeout: float | None, lean: bool) -> list[dict[str, Any]]:
    """The runs of one task, one after the other in this worker (run_task each: its child, its watchdog)."""
    return run_tasks(specs, None, timeout, lean)


class RoundProgress:
    """What a long battery shows while it works: per round, the runs done of the round's, how many failed, the rounds
    so far and the round's ETA, as one line kept up to date on a terminal (`live`), else one line at each round's end;
    `enabled` False: nothing. Times are wall times since the first round began."""

    def __init__(self, label: str, enabled: bool | None = None, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.label = label
        self.enabled = enabled is not False
        self.live = self.enabled and self.stream.isatty()
        self.rounds = self.total = self.failed = 0
        self.t0: float | None = None
        self._round: tuple[int, int, float] = (0, 0, 0.0)  # (runs of the round, done, start)

    def start(self, n: int) -> None:
        """A round of `n` runs begins."""
        now = time.monotonic()
        self.t0 = now if self.t0 is None else self.t0
        self.rounds += 1
        self._round = (n, 0, now)
        self._show()

    def done(self, result: dict[str, Any]) -> None:
        """One run of the round ended (its result)."""
        n, k, t = self._round
        self._round = (n, k + 1, t)
        self.total += 1
        self.failed += result.get("status") != "ok"
        self._show()

    def end(self) -> None:
        """The round is over: on a terminal the live line stays until the next; otherwise the round's line."""
        if not self.enabled or self.live:
            return
        n, _, t = self._round
        print(f"{self.label}: round {self.rounds}: {n} runs in {time.monotonic() - t:.1f} s; {self._sofar()}", file=self.stream)
        self.stream.flush()

    def close(self) -> None:
        """Leave the live line (a newline after it)."""
        if self.enabled and self.live and self.rounds:
            print(file=self.stream, flush=True)

    def _sofar(self) -> str:
        elapsed = time.monotonic() - (self.t0 or time.monotonic())
        return f"{self.total} runs in all, {self.failed} failed, {elapsed:.0f} s so far"

    def _show(self) -> None:
        if not (self.enabled and self.live):
            return
        n, k, t = self._round
        spent = time.monotonic() - t
        eta = f", round ETA {spent / k * (n - k):.0f} s" if 0 < k < n else ""
        self.stream.write(f"\r\x1b[K{self.label}: round {self.rounds}: {k}/{n} runs{eta} ({self._sofar()})")
        self.stream.flush()


@dataclass(frozen=True)
class Spent:
    """What runs cost: how many, their wall times summed (in the workers) and their co-simulation loops' own."""

    runs: int = 0
    run_s: float = 0.0
    engine_s: float = 0.0

    def __add__(self, other: Spent) -> Spent:
        return Spent(self.runs + other.runs, self.run_s + other.run_s, self.engine_s + other.engine_s)

    @classmethod
    def of(cls, batches: Batches) -> Spent:
        """What the runs of `batches` cost so far."""
        return cls(batches.runs, batches.run_s, batches.engine_s)


class Batches:
    """A context that runs lists of scenarios and gives their results in the same order, one round per list."""

    def __init__(
        self,
        workers: int | None = None,
        scheduler: str | None = None,
        timeout: float | None = None,
        progress: bool | None = False,
        label: str = "batches",
        *,
        lean: bool = True,
        per_task: int | None = None,
    ) -> None:
        self.workers = workers
        self.scheduler = scheduler
        self.timeout = timeout
        self.label = label
        self.lean = lean
        self.per_task = per_task  # runs per task (1: one task per run); None: `guided` tasks
        self.progress = RoundProgress(label, progress)
        self.client: Any = None
        self.cluster: Any = None
        self.runs = 0
        self.run_s = 0.0
        self.engine_s = 0.0
        self.round_s = 0.0
        self._rounds = 0
        self._tag = uuid.uuid4().hex[:12]  # the tasks' keys: unique on a scheduler that other clients share

    def __enter__(self) -> Batches:
        self._hidden = script_hidden_from_children()  # the cluster's workers: a script without a main guard works
        self._hidden.__enter__()
        try:
            if self.workers != 0:
                self.client, self.cluster = connect(self.scheduler, self.workers, f"quadcosim {self.label}")
        except BaseException:
            self._hidden.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.close()
        close_run_processes()  # workers=0: the long-lived run process of this process's runs
        shutdown(self.client, self.cluster)
        self.client = self.cluster = None
        self._hidden.__exit__(None, None, None)

    def run(self, items: list[Scenario | Call]) -> list[Any]:
        """The result of every item, in the order given: of a scenario its run (run_task's dict), of a Call its value.
        The Calls go to the cluster before the runs, each a task of its own, and run beside them."""
        t0 = time.perf_counter()
        calls = self._submit([x for x in items if isinstance(x, Call)])
        scenarios = [x for x in items if not isinstance(x, Call)]
        runs = iter(self._runs(scenarios) if scenarios else [])
        values = iter(self._values(calls))
        self._rounds += 1
        self.round_s += time.perf_counter() - t0
        return [next(values) if isinstance(x, Call) else next(runs) for x in items]

    def _runs(self, scenarios: list[Scenario]) -> list[dict[str, Any]]:
        """The result of every scenario (run_task's dict), in the order given."""
        self.runs += len(scenarios)
        memo: dict = {}
        specs = [(run_id(sc), resolved(sc, memo)) for sc in scenarios]
        self.progress.start(len(specs))
        if self.client is None:
            out = []
            for i, sc in specs:
                out.append(run_task(i, sc, None, self.timeout, self.lean))
                self.progress.done(out[-1])
        else:
            out = self._on_dask(specs)
        self.progress.end()
        self.run_s += sum(float(r.get("wall_s") or 0.0) for r in out)
        self.engine_s += sum(float(r.get("engine_s") or 0.0) for r in out)
        return out

    def _submit(self, calls: list[Call]) -> list[Any]:
        """The calls as tasks of the cluster (their futures), or as they are without one (computed by _values)."""
        if self.client is None:
            return list(calls)
        key = f"quadcosim-call-{self._tag}-{self._rounds}"
        return [(c, self.client.submit(c.fn, *c.args, key=f"{key}-{n}", pure=False)) for n, c in enumerate(calls)]

    def _values(self, calls: list[Any]) -> list[Any]:
        """The calls' values: a future's result, or the call computed here (without a cluster, or when its task ended
        without one: a lost worker; a fault of the computation itself is then raised here as it would be anyway)."""
        out = []
        for item in calls:
            if isinstance(item, Call):
                out.append(item.fn(*item.args))
                continue
            call, fut = item
            try:
                out.append(fut.result())
            except Exception:
                out.append(call.fn(*call.args))
        return out

    def groups(self, n: int) -> list[list[int]]:
        """The runs 0 .. n - 1 of a round as tasks: `per_task` runs each, dealt in turn; else `guided` over the
        cluster's worker threads."""
        if self.per_task is None:
            return guided(n, sum(self.client.nthreads().values()) if self.client is not None else 1)
        tasks = max(1, min(n, -(-n // max(1, self.per_task))))
        return [list(range(t, n, tasks)) for t in range(tasks)]

    def _on_dask(self, specs: list[tuple[str, Scenario]]) -> list[dict[str, Any]]:
        """The runs as tasks of the cluster (groups), their results in the order given (counted as they arrive)."""
        from distributed import as_completed

        groups = self.groups(len(specs))
        futures = [
            self.client.submit(
                run_batch, [specs[n] for n in g], self.timeout, self.lean, key=f"quadcosim-batch-{self._tag}-{self._rounds}-{t}"
            )
            for t, g in enumerate(groups)
        ]
        place = {f.key: g for f, g in zip(futures, groups, strict=True)}
        out: list[dict[str, Any]] = [{} for _ in specs]
        for fut in as_completed(futures):
            try:
                got = fut.result()
            except Exception as exc:  # a worker lost, a cancellation: its runs' result, never the battery's end
                err = {"status": "error", "error": f"{type(exc).__name__}: {exc}", "metrics": None}
                got = [dict(err) for _ in place[fut.key]]
            for n, res in zip(place[fut.key], got, strict=True):
                out[n] = res
                self.progress.done(res)
        return out
