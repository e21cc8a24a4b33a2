"""Runs a sweep on Dask, each run in a child process of the worker, recorded durably as its result arrives.

Runs of native FMUs this project built go to the cluster a few per task (at most PER_TASK, TASKS_PER_THREAD tasks per
worker thread as far as the sweep allows; a task of a tenth of a second costs the scheduler and the worker milliseconds
a run would otherwise pay), every other run one per task. A run's record (its row and runs/<id>.json) is written when
its task returns, so that an interrupted sweep loses at most the runs of the tasks in hand, which `--resume` runs
again. When every metric the sweep records is one the lean metrics give (cosim.metrics_lean.gives: bit for bit the full
metrics' numbers), a run computes only those, on the record of the columns they read; otherwise the full metrics.

Why a child process per run (sweeps/isolation.py): a per-run timeout can only be enforced on a process (a run stuck
inside an FMU call cannot be interrupted from Python); an FMU crash (a segfault) or an `exit` ends one child, recorded
as one run with its signal or status, not the worker; and every run of a Python FMU starts from a clean interpreter
(pythonfmu 0.7 releases a slave module's namespace at each instantiation, NTNU-IHB/PythonFMU issue 228). A fresh child
costs about 0.3 s of Python start-up per run (measured: `time python -c "import quadcosim.cosim.runner"`).

Except that the runs of native FMUs this project built (their sha256 recorded by the build: cosim.scenario.native_only,
fmus/built.py; never what an FMU declares of itself) share one long-lived child per worker thread (docs/sweeps.md,
"Isolation"): they hold no interpreter state between runs, and pay the start-up once. The watchdog is the same: the
worker kills the child at the timeout. QUADCOSIM_SWEEP_CHILD=1 gives them a fresh child per run like the others.

FMUs travel as files. Every task carries the paths the client resolved; the workers must be able to
read them (a shared filesystem, same path), or `upload=True` ships the .fmu files once per worker
through a WorkerPlugin into the worker's local directory and the tasks use those copies.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import logging
import os
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..cosim import metrics_lean
from ..cosim.results import (
    FolderLock,
    atomic_write_bytes,
    atomic_write_json,
    check_out_dir,
    folder_manifest,
    json_bytes,
    write_folder_manifest,
)
from ..cosim.scenario import Scenario, native_only
from ..errors import Interrupted, RecordError, SweepSetupError
from ..lifetime import script_hidden_from_children
from .isolation import isolated
from .plan import RunSpec, SweepDef
from .record import RunRecord, columns_for, metric_value

UPLOAD_DIR = "quadcosim-fmus"
TASKS_PER_THREAD = 4  # tasks per worker thread: few enough to cost nothing, enough to balance the tail
PER_TASK = 8  # a sweep's native runs per task at most: their records arrive at least every few seconds


# ------------------------------------------------------------------------------------------ worker side


def _worker_name() -> str:
    try:
        from distributed import get_worker

        w = get_worker()
        return str(w.name if w.name is not None else w.address)
    except (ImportError, ValueError):
        return socket.gethostname()


def _upload_dir(tag: str) -> Path:
    from distributed import get_worker

    return Path(get_worker().local_directory) / UPLOAD_DIR / tag


def _localize(sc: Scenario, upload: dict[str, Any]) -> Scenario:
    """The scenario with every FMU path replaced by this worker's uploaded copy."""
    sc = copy.deepcopy(sc)
    d = _upload_dir(upload["tag"])
    for c in sc.components.values():
        local = upload["files"].get(str(c.fmu))
        if local is not None:
            c.fmu = d / local
    return sc


def run_task(
    run_id: str, sc: Scenario, upload: dict[str, Any] | None, timeout: float | None, lean: bool = False
) -> dict[str, Any]:
    """One run, in a child process (sweeps.isolation); returns {status, error, fail_time_s, wall_s, worker, metrics}
    (`lean`: the lean metrics of sweeps.child) and never raises."""
    t0 = time.perf_counter()
    out: dict[str, Any] = {
        "id": run_id,
        "status": "error",
        "error": None,
        "fail_time_s": None,
        "wall_s": None,
        "worker": _worker_name(),
        "metrics": None,
    }
    try:
        if upload:
            sc = _localize(sc, upload)
        missing = [str(c.fmu) for c in sc.components.values() if not os.access(c.fmu, os.R_OK)]
        if missing:
            out["error"] = (
                f"worker {out['worker']} cannot read {', '.join(missing)}: give the workers a shared --fmu-dir "
                "or use --upload-fmus"
            )
            return out
        shared = os.environ.get("QUADCOSIM_SWEEP_CHILD") != "1" and native_only(sc)
        out.update(isolated(sc, timeout, shared, run_id, lean))
        return out
    except Exception as exc:  # an infrastructure fault is this run's result, never the sweep's end
        out["error"] = f"{type(exc).__name__}: {exc}"
        return out
    finally:
        out["wall_s"] = time.perf_counter() - t0


def run_tasks(
    specs: list[tuple[str, Scenario]], upload: dict[str, Any] | None, timeout: float | None, lean: bool
) -> list[dict[str, Any]]:
    """The runs of one task, one after the other in this worker (run_task each: its child, its watchdog)."""
    return [run_task(i, sc, upload, timeout, lean) for i, sc in specs]


def readable(paths: list[str]) -> list[str]:
    """The paths this process cannot read (run on every worker before a sweep)."""
    return [p for p in paths if not os.access(p, os.R_OK)]


try:
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover - dask is an optional extra
    _WorkerPlugin = object  # type: ignore[assignment,misc]


class FmuUpload(_WorkerPlugin):  # type: ignore[misc,valid-type]
    """Writes the sweep's .fmu files into each worker's local directory (also on workers that join later)."""

    def __init__(self, tag: str, files: dict[str, bytes]) -> None:
        self.tag = tag
        self.files = files

    def setup(self, worker) -> None:
        d = Path(worker.local_directory) / UPLOAD_DIR / self.tag
        d.mkdir(parents=True, exist_ok=True)
        for name, data in self.files.items():
            dest = d / name
            if dest.is_file() and dest.stat().st_size == len(data):
                continue
            tmp = d / f".{name}.tmp{os.getpid()}"
            tmp.write_bytes(data)
            os.replace(tmp, dest)


# ------------------------------------------------------------------------------------------ client side


@dataclass
class SweepOutcome:
    planned: int
    recorded_before: int
    ran: int
    counts: dict[str, int]  # status -> runs recorded in total
    stale: int  # rows in the record whose id is not in this sweep file's plan
    wall: float
    complete: bool


def row_for(sweep: SweepDef, spec: RunSpec, res: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"id": spec.id, "controller": spec.controller, "draw": spec.draw, **spec.values}
    for k in ("status", "error", "fail_time_s", "wall_s", "worker"):
        row[k] = res.get(k)
    ok = res.get("status") == "ok"
    for m in sweep.recorded_metrics:
        row[m] = metric_value(res.get("metrics"), m) if ok else None
    return row


@contextlib.contextmanager
def _deferred_sigint() -> Iterator[None]:
    """Hold Ctrl-C while one run is being recorded, so that a row and its JSON are written whole."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    old = signal.signal(signal.SIGINT, lambda s, f: got.append(s))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if got:
            if callable(old):
                old(signal.SIGINT, None)
            elif old == signal.SIG_DFL:
                raise KeyboardInterrupt


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored meanwhile (in the main thread only: elsewhere signals cannot be set)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def resolved(sc: Scenario, memo: dict[Path, Path] | None = None) -> Scenario:
    """The scenario with every FMU path resolved (the workers read them); `sc` itself when they are already (a battery's
    loops: no copy of each). `memo`: paths resolved already, for a batch of scenarios of the same FMUs."""
    memo = {} if memo is None else memo
    real = {}
    for name, c in sc.components.items():
        if c.fmu not in memo:
            memo[c.fmu] = c.fmu.resolve()
        real[name] = memo[c.fmu]
    if all(real[name] == c.fmu for name, c in sc.components.items()):
        return sc
    sc = copy.deepcopy(sc)
    for name, c in sc.components.items():
        c.fmu = real[name]
    return sc


def require_dask(command: str = "quadcosim sweep", without: str = "") -> None:
    """SweepSetupError naming `command` (the one the user ran) and the install, when Dask is not installed; `without`:
    how to run without it, if the command can."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise SweepSetupError(f"{command} needs Dask: pip install 'quadcosim[dist]' (dask[distributed]){without}") from None


def connect(scheduler: str | None, workers: int | None, command: str = "quadcosim sweep"):
    """(client, cluster) of the Dask scheduler at `scheduler`, or of a local cluster of `workers` processes (None:
    one per core) when `scheduler` is None; SweepSetupError (naming `command`) when Dask is missing or the scheduler
    unreachable."""
    require_dask(command)
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise SweepSetupError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
    n = workers or os.cpu_count() or 1
    with _sigint_ignored():  # the workers inherit it: Ctrl-C at the terminal reaches the client alone, which stops them
        # The workers' own log lines stay quiet (CRITICAL): a run's failure is its result, and the connection errors
        # a worker logs while the cluster closes are no news to the user.
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL
        )
    try:
        return Client(cluster), cluster
    except BaseException:
        cluster.close()
        raise


def _prepare_workers(client, files: list[Path], upload: bool, echo: Callable[[str], None]) -> dict[str, Any] | None:
    if not client.scheduler_info().get("workers"):
        echo("note: the scheduler has no workers yet; the runs wait until some connect")
    if upload:
        blobs: dict[str, bytes] = {}
        names: dict[str, str] = {}
        for p in files:
            data = p.read_bytes()
            local = f"{hashlib.sha256(data).hexdigest()[:16]}-{p.name}"
            blobs[local] = data
            names[str(p)] = local
        tag = hashlib.sha256("\0".join(sorted(blobs)).encode()).hexdigest()[:16]
        client.register_plugin(FmuUpload(tag, blobs), name=f"quadcosim-fmus-{tag}")
        return {"tag": tag, "files": names}
    missing = client.run(readable, [str(p) for p in files])
    bad = {w: m for w, m in missing.items() if m}
    if bad:
        w, m = next(iter(bad.items()))
        raise SweepSetupError(
            f"{len(bad)} worker(s) cannot read the FMUs (e.g. {w}: {', '.join(m)}); give the workers a "
            "shared folder with --fmu-dir, or pass --upload-fmus"
        )
    return None


def _fmu_guids(files: list[Path]) -> dict[str, str]:
    from fmpy import read_model_description

    return {str(p): read_model_description(str(p)).guid for p in files}


def definition_hash(plan: list, metrics: list[str]) -> str:
    """A hash of the normalised sweep definition: the ids of its runs (each the hash of a complete resolved run)
    and the metrics it records; the same for two files that define the same runs."""
    text = json.dumps({"runs": sorted(r.id for r in plan), "metrics": list(metrics)})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _write_meta(
    meta_path: Path, sweep: SweepDef, runs: int, guids: dict[str, str], definition: str, resume: bool, echo, lean: bool
) -> None:
    """sweep.json: what was planned, and whether the runs compute the lean metrics or the full (and, on --resume, a
    warning when an FMU changed since the recorded runs)."""
    if resume and meta_path.is_file():
        old = json.loads(meta_path.read_text(encoding="utf-8")).get("fmus", {})
        changed = sorted(Path(p).stem for p, g in guids.items() if p in old and old[p] != g)
        if changed:
            echo(f"warning: {', '.join(changed)} changed since the recorded runs were made; the record mixes two builds")
    atomic_write_json(
        meta_path,
        {
            "name": sweep.name,
            "source": str(sweep.source),
            "base": str(sweep.base_path),
            "seed": sweep.seed,
            "draws": sweep.draws,
            "controllers": sweep.controllers,
            "stop": sweep.stop,
            "runs": runs,
            "varied": sweep.varied,
            "metrics": sweep.recorded_metrics,
            "run_metrics": "lean" if lean else "full",
            "fmus": guids,
            "definition": definition,
        },
    )


def _check_same_sweep(meta_path: Path, sweep: SweepDef, definition: str, resume: bool) -> None:
    """--resume continues only the sweep recorded in the folder: refuse another definition, naming both files."""
    if not (resume and meta_path.is_file()):
        return
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise RecordError(f"{meta_path}: cannot be read ({exc}); choose another --out") from None
    old = meta.get("definition")
    if old is not None and old != definition:
        raise RecordError(
            f"--resume: {meta_path.parent} records the sweep of {meta.get('source')} (definition {old}), not the one "
            f"of {sweep.source} (definition {definition}): its runs differ; choose another --out or the same sweep file"
        )


def run_sweep(
    sweep: SweepDef,
    out_dir: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    upload: bool = False,
    progress: bool | None = None,
    echo: Callable[[str], None] = print,
    retry_errors: bool = False,
    full_metrics: bool = False,
    per_task: int | None = None,
) -> SweepOutcome:
    """Run every run of `sweep` not yet verifiably in out_dir/runs.csv (record.RunRecord.unverified; with
    `retry_errors`, the runs recorded as errors too), record each as it finishes, then summarise. The runs compute the
    lean metrics when every recorded metric is one of theirs, unless `full_metrics`; `per_task`: native runs per task
    (None: `tasks`' choice; 1: one task per run)."""
    from .summary import write_summary

    t0 = time.perf_counter()
    dispatch = Dispatch(not full_metrics and all(metrics_lean.gives(m) for m in sweep.recorded_metrics), per_task)
    plan = sweep.plan()
    columns = columns_for(sweep.varied, sweep.recorded_metrics)
    definition = definition_hash(plan, sweep.recorded_metrics)
    check_out_dir(out_dir, "--out", "sweep")  # new, empty, or a sweep's folder with nothing else in it
    _check_same_sweep(out_dir / "sweep.json", sweep, definition, resume)
    out_dir.mkdir(parents=True, exist_ok=True)
    lock, record = _opened(sweep, out_dir, columns, resume, retry_errors, echo)
    try:
        planned = {r.id for r in plan}
        stale = sum(1 for i in record.rows if i not in planned)
        todo = [r for r in plan if r.id not in record]
        before = len(plan) - len(todo)
        files = sweep.fmu_files()
        meta_path = out_dir / "sweep.json"
        _write_meta(meta_path, sweep, len(plan), _fmu_guids(files), definition, resume, echo, dispatch.lean)
        note = f"; {stale} recorded run(s) are not in this sweep file and are left out of the summary" if stale else ""
        if record.torn:
            note += "; a torn last row (interrupted write) was cut off and that run is done again"
        if todo:
            require_dask("quadcosim sweep")  # before the announcement: nothing said that will not be done
        echo(f"{sweep.name}: {len(plan)} runs; {before} already recorded, {len(todo)} to run{note}")
        if todo:
            try:
                with script_hidden_from_children():  # the cluster's workers: a script without a main guard works as pasted
                    _execute(sweep, todo, record, out_dir, (scheduler, workers, upload), progress, echo, dispatch)
            except KeyboardInterrupt:
                recorded = sum(1 for r in plan if r.id in record)
                raise Interrupted(
                    f"{recorded} of {len(plan)} runs recorded in {out_dir / 'runs.csv'} ({recorded - before} in this "
                    "session); no summary written"
                ) from None
        counts, complete = _counts(plan, record)
        record.close()
        write_summary(sweep, out_dir, record.rows)
    finally:
        record.close()
        lock.release()
    return SweepOutcome(len(plan), before, len(todo), counts, stale, time.perf_counter() - t0, complete)


def _counts(plan: list[RunSpec], record: RunRecord) -> tuple[dict[str, int], bool]:
    """The planned runs recorded, by status, and whether every one is."""
    counts = {s: 0 for s in ("ok", "failed", "error")}
    for row in (record.rows.get(r.id) for r in plan):
        if row is not None:
            counts[row["status"]] = counts.get(row["status"], 0) + 1
    return counts, all(r.id in record for r in plan)


def _opened(
    sweep: SweepDef, out_dir: Path, columns: list[str], resume: bool, retry_errors: bool, echo: Callable[[str], None]
) -> tuple[FolderLock, RunRecord]:
    """The sweep folder locked (two sweeps on one folder: the second is refused naming the first's pid), its manifest
    written when new, and its record opened, the unverified runs to be done again; the lock released on failure."""
    lock = FolderLock(out_dir)
    lock.acquire()
    try:
        if folder_manifest(out_dir) is None:
            write_folder_manifest(out_dir, "sweep", folders=["runs"], files=["sweep.json", "runs.csv"], summary=[])
        record = RunRecord(out_dir / "runs.csv", columns, resume=resume)
        _redo_unverified(record, out_dir, sweep, retry_errors, echo)
    except BaseException:
        lock.release()
        raise
    return lock, record


@dataclass(frozen=True)
class Dispatch:
    """How a sweep's runs go to the cluster: with the lean metrics or the full ones, and the native runs per task
    (None: `tasks`' choice)."""

    lean: bool
    per_task: int | None = None

    def tasks(self, runs: list[tuple[RunSpec, Scenario]], threads: int) -> list[list[tuple[RunSpec, Scenario]]]:
        """The runs (each with its resolved scenario) as tasks: those of native FMUs this project built in consecutive
        groups (`per_task` each, else enough for TASKS_PER_THREAD tasks per thread and at most PER_TASK), in the
        order given; every other run a task of its own (a fresh child each, seconds long: nothing to share)."""
        shared = [native_only(sc) for _, sc in runs]
        native = [r for r, ok in zip(runs, shared, strict=True) if ok]
        if self.per_task is not None:
            size = max(1, self.per_task)
        else:
            size = max(1, min(PER_TASK, -(-len(native) // (max(1, threads) * TASKS_PER_THREAD))))
        alone = [[r] for r, ok in zip(runs, shared, strict=True) if not ok]
        return [native[k : k + size] for k in range(0, len(native), size)] + alone


def _execute(
    sweep: SweepDef,
    todo: list[RunSpec],
    record: RunRecord,
    out_dir: Path,
    where: tuple[str | None, int | None, bool],
    progress: bool | None,
    echo: Callable[[str], None],
    dispatch: Dispatch,
) -> None:
    """The runs of `todo` on the cluster `where` (scheduler, workers, upload), each recorded as its task returns."""
    from distributed import as_completed

    scheduler, workers, upload = where
    client, cluster = connect(scheduler, workers)
    futures: dict[Any, list[RunSpec]] = {}
    bar = None
    try:
        n_workers = len(client.scheduler_info().get("workers", {}))
        place = f"Dask scheduler {scheduler}" if scheduler else "a local Dask cluster"
        echo(f"running on {place} with {n_workers} worker(s)")
        futures = _submit(client, sweep, todo, _prepare_workers(client, sweep.fmu_files(), upload, echo), dispatch)
        bar, failed = _progress_bar(sweep, todo, record, progress)
        left = len(todo)
        for fut in as_completed(list(futures)):
            for row in _keep_all(sweep, futures[fut], fut, record, out_dir / "runs"):
                left -= 1
                failed += row["status"] != "ok"
                bar.set_postfix(failed=failed, left=left, refresh=False)
                bar.update(1)
            fut.release()
    finally:
        if bar is not None:
            bar.close()
        with _sigint_ignored():  # a second Ctrl-C must not cut the shutdown short (workers and children left behind)
            pending = [f for f in futures if not f.done()]
            if pending:
                with contextlib.suppress(Exception):
                    client.cancel(pending)
            shutdown(client, cluster)


def _submit(client, sweep: SweepDef, todo: list[RunSpec], remap, dispatch: Dispatch) -> dict[Any, list[RunSpec]]:
    """Every run of `todo` submitted (Dispatch.tasks), each task's future with its runs."""
    memo: dict = {}
    runs = [(r, resolved(r.scenario, memo)) for r in todo]
    threads = sum(client.nthreads().values())
    futures = {}
    for group in dispatch.tasks(runs, threads):
        specs = [(r.id, sc) for r, sc in group]
        if len(group) == 1:
            fut = client.submit(run_task, *specs[0], remap, sweep.timeout, dispatch.lean, key=f"quadcosim-run-{specs[0][0]}")
        else:
            key = hashlib.sha256("\0".join(i for i, _ in specs).encode()).hexdigest()[:24]
            fut = client.submit(run_tasks, specs, remap, sweep.timeout, dispatch.lean, key=f"quadcosim-runs-{key}")
        futures[fut] = [r for r, _ in group]
    return futures


def _keep_all(sweep: SweepDef, specs: list[RunSpec], fut, record: RunRecord, runs_dir: Path) -> list[dict[str, Any]]:
    """The finished task's runs recorded (`_keep`), the rows of those not recorded before; a task that ended without
    results (KilledWorker after repeated worker deaths, a cancellation by the scheduler) is each run's error."""
    try:
        got = fut.result()
    except Exception as exc:
        got = {"status": "error", "error": f"{type(exc).__name__}: {exc}", "metrics": None}
    results = [got] if isinstance(got, dict) else got
    if len(results) != len(specs):  # one error for a whole task: each of its runs has it
        results = [dict(results[0]) for _ in specs]
    rows = (_keep(sweep, spec, res, record, runs_dir) for spec, res in zip(specs, results, strict=True))
    return [row for row in rows if row is not None]


@contextlib.contextmanager
def _quiet_logs() -> Iterator[None]:
    """The client side's Dask, tornado and asyncio loggers silenced meanwhile: while a cluster closes, a comm that
    closes first is logged with a traceback (CommClosedError) that says nothing to the user."""
    names = ("distributed", "tornado", "asyncio")
    old = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for n, level in old.items():
            logging.getLogger(n).setLevel(level)


def _progress_bar(sweep: SweepDef, todo: list[RunSpec], record: RunRecord, progress: bool | None) -> tuple[Any, int]:
    """The sweep's progress bar, started at the runs already recorded, and how many of those failed."""
    from tqdm import tqdm

    total = len(sweep.plan())
    planned = {r.id for r in sweep.plan()}
    failed = sum(1 for row in record.rows.values() if row["status"] != "ok" and row["id"] in planned)
    bar = tqdm(
        total=total,
        initial=total - len(todo),
        unit="run",
        desc=sweep.name,
        disable=progress is False,
        mininterval=0.5,
        dynamic_ncols=True,
    )
    bar.set_postfix(failed=failed, left=len(todo))
    return bar, failed


def _keep(sweep: SweepDef, spec: RunSpec, res: dict[str, Any], record: RunRecord, runs_dir: Path) -> dict[str, Any] | None:
    """Write a finished run's file and append its row (a Ctrl-C waits until both are done); its row, or None when the
    run was recorded already (a retried task finishing twice)."""
    row = row_for(sweep, spec, res)
    with _deferred_sigint():
        if spec.id in record:
            return None
        saved = json_bytes(_run_json(spec, row, res))
        atomic_write_bytes(runs_dir / f"{spec.id}.json", saved)
        return row if record.append(row, hashlib.sha256(saved).hexdigest()) else None


def shutdown(client: Any, cluster: Any) -> None:
    """Close the client, then the local cluster (if any), quietly: no traceback of a comm closed first."""
    with _quiet_logs():
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=20)


def _run_json(spec: RunSpec, row: dict[str, Any], res: dict[str, Any]) -> dict[str, Any]:
    """What runs/<id>.json keeps of a run: everything its row says, its complete parameter set and metrics."""
    keys = ("status", "error", "fail_time_s", "wall_s", "worker")
    return {
        "id": spec.id,
        "controller": spec.controller,
        "draw": spec.draw,
        "values": spec.values,
        **{k: row[k] for k in keys},
        "run": spec.description(),
        "metrics": _finite(res.get("metrics")),
    }


def _redo_unverified(record: RunRecord, out_dir: Path, sweep: SweepDef, retry_errors: bool, echo) -> None:
    """--resume: the recorded runs that are not verifiably complete (an edited row or JSON, a missing JSON) and, with
    `retry_errors`, those recorded as errors, are taken out of the record and run again, named in one line."""
    if not record.rows:
        return
    bad = record.unverified(out_dir / "runs", sweep.recorded_metrics)
    if bad:
        ids = sorted(bad)
        shown = ", ".join(f"{i} ({bad[i]})" for i in ids[:3]) + (f" and {len(ids) - 3} more" if len(ids) > 3 else "")
        echo(f"warning: {len(ids)} recorded run(s) do not match their runs/<id>.json and are run again: {shown}")
    errors = {i for i, r in record.rows.items() if r["status"] == "error"} - set(bad) if retry_errors else set()
    if errors:
        echo(f"--retry-errors: {len(errors)} run(s) recorded as errors are run again")
    if bad or errors:
        record.drop(set(bad) | errors)


def _finite(obj: Any) -> Any:
    """The metrics with non-finite numbers as None (strict JSON)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not (obj == obj and abs(obj) != float("inf")):
        return None
    return obj


__all__ = ["run_sweep", "run_task", "SweepOutcome", "FmuUpload", "row_for", "metric_value"]
