"""The paper's study (Tables 2-3, Figs. 3-15) as one job: runs every study scenario in parallel, then
writes tables.json, the figures and the report (report.md, report.html) into one folder.

    DIR/runs/<scenario>/   timeseries.npz, metrics.json (quadcosim.cosim.runner.run; its figures with --run-figures)
    DIR/figures/*.png      the study's figures (paper Figs. 3-15 and torques)
    DIR/tables.json        every number of the report, with the paper's printed values beside ours
    DIR/report.md, DIR/report.html   the report (the HTML has the figures inline)

Each scenario runs in its own worker process (a fresh interpreter per run, as `quadcosim run` would).
Besides the co-simulations, two small in-process checks back the report's explanation of the
one-step-delay results: the exact discrete-time linearisation of the USDE rate loop and a theta_min
scan of the nonlinear closed loop; and the per-step compute cost of every controller is measured.
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from functools import partial
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING

from ..cosim import scenario as S
from ..cosim.metrics import AXES, WINDOWS
from ..cosim.provenance import provenance
from ..cosim.results import (
    FolderLock,
    atomic_write_bytes,
    atomic_write_json,
    check_out_dir,
    clean_leftovers,
    folder_manifest,
    open_marked_folder,
    remove_stale_lock,
    remove_tree,
    stage_folder,
    update_folder_manifest,
)
from ..cosim.sink import STUDY_FORMAT
from ..errors import Interrupted, ScenarioError, UsageError
from ..fmus.catalog import ROOT
from ..lifetime import script_hidden_from_children, signals_held
from .analysis import analyse, delay_check, effective_parameters
from .full import full_tables
from .links import link_identical
from .render import SWEEP_HINT, write
from .runs import GAMMA_RUNS, LITERAL_RUNS, PAPER_TABLE, STUDY, StudyRun

if TYPE_CHECKING:
    from ..cosim.master import RunResult
    from ..cosim.runner import RunSummary
    from .robustness_study import RobustnessStudy


def scenario_dir_default() -> Path:
    local = Path.cwd() / "scenarios"
    return local if (local / "paper.toml").is_file() else ROOT / "scenarios"


def find_sweeps(dirs: list[Path] | None) -> list[dict]:
    """Sweep result folders to include: the ones given, else results/sweeps/*/ that hold a summary.md."""
    if dirs:
        found = []
        for d in dirs:
            if not (d / "summary.md").is_file():
                raise UsageError(f"--sweeps {d}: no summary.md in that folder (a sweep writes it: {SWEEP_HINT})")
            found.append(d)
    else:
        found = sorted(p.parent for p in (Path.cwd() / "results" / "sweeps").glob("*/summary.md"))
    return [
        {
            "dir": str(d),
            "summary_md": str(d / "summary.md"),
            "summary_json": str(d / "summary.json") if (d / "summary.json").is_file() else None,
        }
        for d in found
    ]


# -- worker side -------------------------------------------------------------------------------------------


def run_one(
    path: str,
    fmu_dir: str | None,
    out_dir: str,
    timeseries: str = STUDY_FORMAT,
    engine: str | None = None,
    slot: int | None = None,
    figures: bool = False,
) -> dict:
    """Worker: run one scenario into out_dir with quadcosim.cosim.runner.run (`engine`, if given, overriding the
    scenario's; `figures`: the run's own figures too); return its metrics, log and traces (the steps done go to the
    shared progress counters, slot `slot`, for the main process's bar). The run's folder keeps the analysis in full
    precision (ANALYSIS_FILES), so that --resume reads back exactly this."""
    from ..cosim.runner import run

    t0 = time.perf_counter()
    name = Path(path).stem
    _IN_RUN.append(True)
    try:
        sc = S.load(path, Path(fmu_dir) if fmu_dir else None)
        if engine:
            sc = sc.with_settings(engine=engine)
        name = sc.name
        params = effective_parameters(sc)
        analysed: dict = {}
        keep = partial(_keep_analysis, sc, params, analysed)
        # the folder is replaced as a whole: no stale figure
        summary = run(sc, Path(out_dir), plots=figures, progress=_counter(slot), timeseries=timeseries, extra=keep)
        return _run_record(name, summary, params, analysed, t0)
    except ScenarioError:
        raise
    except KeyboardInterrupt:  # SIGTERM from the main process (see _worker_init): the run's folder is cleaned up
        from ..cosim.master import ExtractedFmus

        _IN_RUN.clear()
        ExtractedFmus.cleanup()
        os._exit(130)  # at once: the pool sees a broken worker and starts no other run
    except Exception as exc:  # a crash (not a simulation stop): reported, the study goes on
        return {
            "name": name,
            "crash": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "wall": time.perf_counter() - t0,
        }
    finally:
        from ..cosim.master import ExtractedFmus

        _IN_RUN.clear()
        ExtractedFmus.cleanup()  # a pool worker ends with os._exit: no atexit handler removes the unpacked FMUs


def _keep_analysis(sc: S.Scenario, params: dict, analysed: dict, folder: Path, res: RunResult) -> None:
    """The runner's hook after a run (its staging folder, its result): the run analysed into `analysed` and saved."""
    events, traces = ({}, {"t": [], "head_t": []})
    if res.time is not None and res.rows > 0:
        events, traces = analyse(sc, res.time[: res.rows], res.data[: res.rows], res.columns, params)
    analysed.update(events=events, traces=traces)
    save_analysis(folder, events, traces, list(res.log))


def _run_record(name: str, summary: RunSummary, params: dict, analysed: dict, t0: float) -> dict:
    """What run_one returns of a run that ran (completed or stopped): metrics, log, parameters, where it stopped, the
    analysis and the wall time since `t0`."""
    err = summary.result.error
    return {
        "name": name,
        "metrics": summary.metrics,
        "log": list(summary.result.log),
        "params": params,
        "stop_time": (None if err is None else getattr(err, "time", None)),
        "failed_instance": (None if err is None else getattr(err, "instance", None)),
        "events": analysed["events"],
        "traces": analysed["traces"],
        "wall": time.perf_counter() - t0,
    }


# What the study keeps of each run in its folder besides the runner's files: the events and the FMU log (JSON) and
# the figure traces (float64 arrays), as run_one computed them.
ANALYSIS_FILES = ("study_analysis.json", "study_analysis.npz")


def save_analysis(folder: Path, events: dict, traces: dict, log: list[str]) -> None:
    """Write a run's analysis into its (staging) folder, every number in full precision."""
    import numpy as np

    from ..cosim.sink import npz_lzma_bytes

    atomic_write_bytes(folder / ANALYSIS_FILES[0], json.dumps({"events": events, "log": log}).encode("utf-8"))
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in traces.items()}
    atomic_write_bytes(folder / ANALYSIS_FILES[1], npz_lzma_bytes(arrays))


def load_analysis(folder: Path) -> tuple[dict, dict, list[str]]:
    """(events, traces, log) as save_analysis wrote them; OSError or ValueError when they are missing or unreadable."""
    import numpy as np

    kept = json.loads((folder / ANALYSIS_FILES[0]).read_text(encoding="utf-8"))
    with np.load(folder / ANALYSIS_FILES[1]) as z:
        traces = {k: z[k] for k in z.files}
    return kept["events"], traces, list(kept["log"])


def load_one(path: str, fmu_dir: str | None, out_dir: str) -> dict:
    """Worker, for --resume: the result of a complete run folder, read back (metrics.json and the analysis run_one
    kept, every number as run_one had it); {"missing": reason} when the folder cannot be read (the run is then done
    again)."""
    t0 = time.perf_counter()
    sc = S.load(path, Path(fmu_dir) if fmu_dir else None)
    out = Path(out_dir)
    try:
        mets = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
        events, traces, log = load_analysis(out)
    except (OSError, ValueError, KeyError, TypeError, RecursionError) as exc:
        return {"name": sc.name, "missing": f"{out}: {type(exc).__name__}: {exc}"}
    return {
        "name": sc.name,
        "metrics": mets,
        "log": log,
        "params": effective_parameters(sc),
        "stop_time": mets.get("error_time"),
        "failed_instance": mets.get("error_instance"),
        "events": events,
        "traces": traces,
        "wall": time.perf_counter() - t0,
        "resumed": True,
    }


def completed_runs(out: Path, paths: dict[str, tuple[Path, S.Scenario]]) -> set[str]:
    """The study scenarios whose folder under out/runs is complete and holds this scenario with these FMUs."""
    from ..cosim.results import read_manifest
    from ..cosim.runner import run_identity

    done = set()
    for key, (_, sc) in paths.items():
        man = read_manifest(out / "runs" / sc.name)
        if man is not None and man.get("identity") == run_identity(sc):
            done.add(key)
    return done


_IN_RUN: list[bool] = []  # set while a worker runs run_one: SIGTERM then unwinds it (its temporary folder removed)
_STOPPING: list[bool] = []  # set when SIGTERM began that unwinding (a repeat of it is then ignored)


def _worker_term(signum: int, frame: object) -> None:
    """SIGTERM in a worker: inside a run, unwind it (KeyboardInterrupt: cleaned up, then os._exit in run_one);
    otherwise (idle, starting, exiting) leave at once, removing the unpacked FMUs. The main process repeats SIGTERM
    until the worker is gone: once the unwinding has begun the repeats are ignored, so that they cannot cut the
    clean-up short."""
    if _STOPPING:
        return
    if _IN_RUN:
        _STOPPING.append(True)
        raise KeyboardInterrupt
    from ..cosim.master import ExtractedFmus

    ExtractedFmus.cleanup()
    os._exit(130)


_STEPS: list = []  # in a worker: the shared array of steps done per run (the main process reads it for its bar)


def _counter(slot: int | None) -> Callable[[int], None] | bool:
    """The master's progress callback writing the steps done into the shared slot; False without counters."""
    if slot is None or not _STEPS:
        return False
    steps = _STEPS[0]

    def done(k: int) -> None:
        steps[slot] = k

    return done


def _worker_init(steps=None, reused: bool = False, figures: bool = False) -> None:
    """Worker processes: Ctrl-C at the terminal reaches the whole group, but the main process decides (it
    terminates the workers); SIGTERM is a clean stop (the run's temporary folder removed). `steps`: the shared
    counters of steps done, one per run. A worker that serves several runs (`reused`) and draws their `figures` loads
    the plotting module once, so that every run's forked writer has it already."""
    import signal

    if steps is not None:
        _STEPS[:] = [steps]

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_term)
    if reused and figures:
        import importlib

        importlib.import_module("quadcosim.cosim.plots")


def _stop_pool(pool: ProcessPoolExecutor, run_dirs: list[Path], grace: float = 0.8, limit: float = 3.0) -> None:
    """SIGTERM every worker once (each stops its run, cleans up and leaves), SIGKILL those still alive `grace` seconds
    after their SIGTERM; the same for any worker the pool starts meanwhile, until the pool's manager has stopped. A
    worker gets one SIGTERM only: a second could land in the middle of its clean-up."""
    import multiprocessing

    t0 = time.monotonic()
    manager = getattr(pool, "_executor_manager_thread", None)
    termed: dict[int, float] = {}  # pid -> when it got its SIGTERM
    while time.monotonic() - t0 < limit:
        alive = multiprocessing.active_children()
        if not alive and (manager is None or not manager.is_alive()):
            break
        now = time.monotonic()
        for proc in alive:
            if proc.pid not in termed:
                termed[proc.pid] = now
                proc.terminate()
            elif now - termed[proc.pid] > grace:
                proc.kill()
        time.sleep(0.05)
    pool.shutdown(wait=False)
    from ..cosim.master import clean_stale_extractions

    clean_stale_extractions()  # the FMUs unpacked by workers killed before they could remove them
    for d in run_dirs:  # and the temporary run folders and the lock files of workers killed before they could remove them
        clean_leftovers(d)
        remove_stale_lock(d)


def _interrupted_message(out: Path, study: tuple[StudyRun, ...], paths: dict, finished: set[str]) -> str:
    """One line: which runs are complete in out/runs, and how to finish."""
    done = sorted(completed_runs(out, paths) | {k for k in finished if (out / "runs" / paths[k][1].name).is_dir()})
    n = len(study)
    listed = (": " + ", ".join(done)) if done and len(done) <= 6 else ""
    return (
        f"{len(done)} of {n} runs complete in {out / 'runs'}{listed}; no report written (the previous one, if any, "
        f"is left as it was); `quadcosim reproduce --resume` finishes the study without repeating them"
    )


# -- compute cost of each controller ----------------------------------------------------------------------


def controller_costs() -> dict:
    """Per-step costs of every registered controller: instructions counted on the embedded targets (deterministic, the
    verdict's basis) and host timings in process (secondary), by quadcosim.perf.costs."""
    try:
        from ..perf import costs as _costs  # imported lazily: the study runs without it

        full, own = _costs.estimator_costs(), _costs.estimator_only_costs()
        counts = _costs.instruction_counts()
        bounds = _costs.recorded_bounds()
    except (ImportError, AttributeError) as exc:
        return {"source": f"not measured: quadcosim.perf.costs unavailable ({exc})", "controllers": {}}
    return {
        "instructions": counts,
        "bounds": bounds,
        "source": "quadcosim.perf.costs: estimator_costs() and estimator_only_costs(), median of interleaved rounds "
        "on a recorded closed-loop input trajectory, in process",
        "controllers": {m: {"step_us": float(full[m]), "estimator_us": float(own[m]) if m in own else None} for m in full},
    }


# -- the study ------------------------------------------------------------------------------------------


ROBUSTNESS = "robustness"  # out/robustness: the robustness section's own folder (study.robustness_study)
ROBUSTNESS_KINDS = ("python", "native-fmi2", "native-fmi3")  # FMU kinds the battery runs (not PIL: hours under QEMU)


@dataclass
class RobustnessPlan:
    """The robustness section of a study, checked before any run: which battery, which FMUs, where."""

    battery: str  # "full" or "quick"
    kind: str
    fmu_dir: Path | None
    cache_dir: Path | None
    out: Path

    def run(self, jobs: int, say: Callable[[str], None], progress: bool | None = None) -> RobustnessStudy:
        """The section on a local Dask cluster of `jobs` workers; without Dask (the `dist` extra), from this process,
        one run after the other (the same runs and results, on one core). `progress`: its rounds' progress (a live
        line on a terminal, a line per round otherwise; False: none)."""
        from .robustness_study import run

        try:
            import distributed  # noqa: F401

            workers = jobs
        except ImportError:
            workers = 0
            say("note: Dask is not installed (pip install 'quadcosim[dist]'): the robustness section runs in this process")
        say(f"robustness section ({self.battery} battery, {self.fmu_dir or self.kind}) into {self.out}")
        return run(
            self.out,
            quick=self.battery == "quick",
            kind=self.kind,
            fmu_dir=self.fmu_dir,
            workers=workers,
            cache_dir=self.cache_dir,
            echo=say,
            progress=progress,
            command="reproduce",
        )


def robustness_plan(
    battery: str | None, paths: dict[str, tuple[Path, S.Scenario]], fmu_dir: Path | None, cache_dir: Path | None, out: Path
) -> RobustnessPlan | None:
    """The section's plan (None without one): the FMUs of the study (its folder, or the kind its paper scenario
    resolved to; the native FMI 2 ones for a processor-in-the-loop kind), each checked to exist (UsageError), the
    output and cache folders checked."""
    if battery is None:
        return None
    if battery not in ("full", "quick"):
        raise UsageError(f"--robustness {battery}: must be full, quick or off")
    from ..fmus.catalog import FMU_KINDS, kind_folder
    from .robustness_study import subjects

    first = next(iter(paths.values()))[1]
    pil = {kind_folder(k).resolve() for k in FMU_KINDS if k not in ROBUSTNESS_KINDS}
    if first.fmus not in ROBUSTNESS_KINDS or (fmu_dir is not None and fmu_dir.resolve() in pil):
        kind, folder = "native-fmi2", None
    else:
        kind, folder = first.fmus, fmu_dir
    subjects(kind, folder)
    check_out_dir(out / ROBUSTNESS, "--out", "compare")
    if cache_dir is not None:
        check_out_dir(cache_dir, "--cache", "cache")
    return RobustnessPlan(battery, kind, folder, cache_dir, out / ROBUSTNESS)


def robustness_tables(rob: RobustnessStudy | None) -> dict:
    """What tables.json keeps of the robustness section: the batteries at the defaults, the matched comparison, the
    conclusions and the figures (files relative to the study folder); {"run": False} without a section."""
    if rob is None:
        return {"run": False}
    from .robustness_study import conclusions

    figs = {k: {**f, "file": f"{ROBUSTNESS}/{f['file']}"} for k, f in rob.figures.items()}
    return {
        "run": True,
        **rob.info,
        "folder": ROBUSTNESS,
        "batteries": rob.batteries,
        "matched": rob.matched,
        "conclusions": conclusions(rob.batteries, rob.matched),
        "figures": figs,
    }


@dataclass
class StudyResult:
    tables: dict
    traces: dict[str, dict]
    out: Path
    crashed: list[str]
    wall: float


class _Progress:
    """The study's progress: on a terminal one bar counting the steps of every run (the running ones as they go),
    else one `[k/N]` line per finished run; `note(msg)` prints a line above the bar (counted: a run finished)."""

    def __init__(self, runs: int, steps: list[int], enabled: bool) -> None:
        self.runs, self.steps, self.finished = runs, steps, 0
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=sum(steps), unit="step", unit_scale=True, desc="reproduce", leave=False, mininterval=0.5)
            self.bar.set_postfix_str(f"0/{runs} runs")

    def note(self, msg: str, counted: bool = True) -> None:
        if counted:
            self.finished += 1
        if self.bar is not None:
            self.bar.set_postfix_str(f"{self.finished}/{self.runs} runs", refresh=False)
            self.bar.write(msg, file=sys.stderr)
        elif counted:
            print(f"[{self.finished}/{self.runs}] {msg}", file=sys.stderr, flush=True)
        else:
            print(f"      {msg}", file=sys.stderr, flush=True)

    def update(self, done: int) -> None:
        if self.bar is not None:
            self.bar.update(max(0, min(done, self.bar.total) - self.bar.n))

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def stop_span(t: float | None, h: float | None) -> str:
    """When a run stopped, as the FMU's log says it: in the step from t to t + h (the FMU names the time it reached)."""
    if t is None:
        return "before its first step"
    return f"in the step from t = {t:.6g} s to {t + h:.6g} s" if h else f"at t = {t:.6g} s"


def _study_fmus(paths: dict) -> dict[str, Path]:
    """Every FMU file the study's scenarios use, by model name."""
    return {c.model: c.fmu for _, sc in paths.values() for c in sc.components.values()}


def run_study(
    out: Path,
    jobs: int | None = None,
    fmu_dir: Path | None = None,
    scenario_dir: Path | None = None,
    sweeps: list[Path] | None = None,
    progress: bool | None = None,
    study: tuple[StudyRun, ...] = STUDY,
    resume: bool = False,
    timeseries: str = STUDY_FORMAT,
    engine: str | None = None,
    robustness: str | None = None,
    cache_dir: Path | None = None,
    run_figures: bool = False,
) -> StudyResult:
    """Run every study scenario (in parallel; `engine`, if given, overriding the scenarios' engine key; `run_figures`:
    each run's own figures in its folder too, as `quadcosim run` draws them), the in-process
    checks and the cost measurement; write tables.json, the figures and the report into `out`. With `resume`, a run
    whose folder is complete and matches (manifest identity: scenario and FMU files) is read back instead of run
    again. `robustness` ("full" or "quick"; None: none) adds the robustness section: the five controllers through the
    robustness battery and the comparison at matched robustness (study.robustness_study) into out/robustness, its
    batteries cached in `cache_dir` (None: none cached). Ctrl-C, SIGINT or SIGTERM stop every worker at once and
    raise `Interrupted` (its message says what is left)."""
    t_start = time.perf_counter()
    scenario_dir = scenario_dir or scenario_dir_default()
    paths = {}
    check_out_dir(out, "--out", "study")  # a folder of someone else's is refused before anything is said or run
    if progress is not False:
        _say(f"reproduce: checking the {len(study)} scenario files of the study in {scenario_dir}")
    for entry in study:  # validate everything before any run starts: a bad file costs nothing
        p = scenario_dir / f"{entry.scenario}.toml"
        sc = S.load(p, fmu_dir)
        paths[entry.scenario] = (p, sc)
    section = robustness_plan(robustness, paths, fmu_dir, cache_dir, out)  # a missing FMU is named before any run
    lock = open_study_folder(out)
    try:
        clean_incomplete_report(out)
        with script_hidden_from_children():  # the workers: qc.reproduce in a script without a main guard works as pasted
            return _run_study(
                out, jobs, fmu_dir, paths, sweeps, progress, study, resume, t_start, timeseries, engine, section, run_figures
            )
    finally:
        lock.release()


def _run_study(
    out: Path,
    jobs: int | None,
    fmu_dir: Path | None,
    paths: dict[str, tuple[Path, S.Scenario]],
    sweeps: list[Path] | None,
    progress: bool | None,
    study: tuple[StudyRun, ...],
    resume: bool,
    t_start: float,
    timeseries: str = STUDY_FORMAT,
    engine: str | None = None,
    section: RobustnessPlan | None = None,
    run_figures: bool = False,
) -> StudyResult:
    if not jobs:
        jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    speak = progress is not False  # the writing phase's lines: on unless the caller asked for silence
    if progress is None:
        progress = sys.stderr.isatty()
    phase = _RunPhase(out, fmu_dir, paths, study, timeseries, engine, progress, run_figures)
    phase.run(jobs, resume)
    results = phase.results
    say = _say if speak else (lambda msg: None)
    if saved := link_identical(out / "runs"):
        say(f"{saved / 1e6:.1f} MB of the runs' files equal other runs' files: kept once (hard links)")
    rob = _robustness_section(section, jobs, say, phase.interrupted_message, None if speak else False)
    say("measuring each controller's compute cost (quadcosim.perf.costs)")
    costs = controller_costs()
    tables = build_tables(study, paths, results, phase.check, costs, find_sweeps(sweeps), time.perf_counter() - t_start)
    tables |= full_tables(out)  # the tuning and sensitivity tables of `reproduce --full` (study/full.py), if run
    tables["robustness"] = robustness_tables(rob)
    traces = {k: v.get("traces", {}) for k, v in results.items()}
    previews = {f"{ROBUSTNESS}/{k}": v for k, v in rob.previews.items()} if rob else {}
    _write_report(out, tables, traces, t_start, jobs, say, previews)
    crashed = [k for k, v in results.items() if "crash" in v]
    return StudyResult(tables, traces, out, crashed, tables["wall_time_s"])


class _RunPhase:
    """The study's runs in a pool of worker processes, long runs first, and the in-process delay check beside them;
    each result as it comes (a resumed folder that cannot be read back is run again), with one progress line each."""

    def __init__(
        self,
        out: Path,
        fmu_dir: Path | None,
        paths: dict[str, tuple[Path, S.Scenario]],
        study: tuple[StudyRun, ...],
        timeseries: str,
        engine: str | None,
        progress: bool,
        figures: bool = False,
    ) -> None:
        self.out, self.fmu_dir, self.paths, self.study = out, fmu_dir, paths, study
        self.timeseries, self.engine, self.figures = timeseries, engine, figures
        # Long runs first; the short ones (expected to stop early) and the in-process check fill in.
        self.order = sorted(study, key=lambda e: e.expect != "complete")
        self.slot = {e.scenario: i for i, e in enumerate(self.order)}
        self.n_steps = [
            round((paths[e.scenario][1].stop - paths[e.scenario][1].start) / paths[e.scenario][1].step) for e in self.order
        ]
        self.ctx = get_context("spawn")
        self.steps = self.ctx.RawArray("q", len(self.order))  # steps done per run, written by the workers
        self.bar = _Progress(len(study), self.n_steps, progress)  # the runs; the delay check is noted without a number
        self.results: dict[str, dict] = {}
        self.check: dict = {}
        self.finished: set[str] = set()
        self.futures: dict[Future, str] = {}

    def run(self, jobs: int, resume: bool) -> None:
        """Every run (with `resume`, those complete in out/runs read back) and the delay check; Ctrl-C stops every
        worker and raises Interrupted."""
        reuse = completed_runs(self.out, self.paths) if resume else set()
        # A fresh interpreter per run, as `quadcosim run` would, for Python FMUs (pythonfmu keeps interpreter state
        # between runs); runs whose FMUs are all native share their workers: no start-up per run.
        share = all(S.native_only(sc) for _, sc in self.paths.values())
        pool = ProcessPoolExecutor(
            max_workers=jobs,
            mp_context=self.ctx,
            max_tasks_per_child=None if share else 1,
            initializer=_worker_init,
            initargs=(self.steps, share, self.figures),
        )
        try:
            for e in self.order:
                self._submit(pool, e.scenario, e.scenario in reuse)
            self.futures[pool.submit(delay_check)] = ""
            self._collect(pool)
            pool.shutdown(wait=True)
        except KeyboardInterrupt:
            self.bar.close()
            with signals_held():  # a second Ctrl-C must not cut the stop short (workers or their folders left behind)
                _stop_pool(pool, [self.out / "runs" / sc.name for _, sc in self.paths.values()])
            raise Interrupted(self.interrupted_message()) from None
        finally:
            self.bar.close()
            pool.shutdown(wait=False, cancel_futures=True)

    def _submit(self, pool: ProcessPoolExecutor, key: str, reuse: bool) -> Future:
        """Run study scenario `key` into out/runs/<name> (`reuse`: read its complete folder back instead)."""
        p, sc = self.paths[key]
        job = (
            load_one
            if reuse
            else partial(run_one, timeseries=self.timeseries, engine=self.engine, slot=self.slot[key], figures=self.figures)
        )
        future = pool.submit(job, str(p), str(self.fmu_dir) if self.fmu_dir else None, str(self.out / "runs" / sc.name))
        self.futures[future] = key
        return future

    def _collect(self, pool: ProcessPoolExecutor) -> None:
        """Wait for every submitted job, the bar updated every half second and at each end."""
        pending = set(self.futures)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in done:
                if self.futures[f]:  # a run ended (completed, stopped early, read back or crashed): all its steps are done
                    self.steps[self.slot[self.futures[f]]] = self.n_steps[self.slot[self.futures[f]]]
            self.bar.update(sum(self.steps))
            for f in done:
                retry = self._finished(pool, self.futures[f], f.result())
                if retry is not None:
                    pending.add(retry)

    def _finished(self, pool: ProcessPoolExecutor, key: str, res: dict) -> Future | None:
        """Keep one job's result and say it; the job submitted again when it was a resumed folder that cannot be read
        back (returned, to be waited for)."""
        if key == "":
            self.check = res
            self.bar.note(f"delay check (linear analysis + theta_min scan): {res['wall']:.1f} s", False)
            return None
        if "missing" in res:  # a resumed folder that cannot be read back: run it again
            return self._submit(pool, key, False)
        self.results[key] = res
        self.finished.add(key)
        self.bar.note(_outcome_line(key, res))
        return None

    def interrupted_message(self) -> str:
        """One line: which runs are complete in out/runs, and how to finish."""
        return _interrupted_message(self.out, self.study, self.paths, self.finished)


def _outcome_line(key: str, res: dict) -> str:
    """The progress line of a finished run: crashed, or completed or stopped, its steps and wall time."""
    if "crash" in res:
        return f"{key}: CRASHED: {res['crash']}"
    m = res["metrics"]
    state = "completed" if m["completed"] else f"stopped {stop_span(res['stop_time'], m['scenario']['step'])}"
    how = "kept from the previous run" if res.get("resumed") else f"{res['wall']:.1f} s"
    return f"{key}: {state} ({m['rows']} steps, {how})"


def _robustness_section(
    section: RobustnessPlan | None,
    jobs: int,
    say: Callable[[str], None],
    interrupted: Callable[[], str],
    progress: bool | None = None,
) -> RobustnessStudy | None:
    """The robustness section run after the study's runs (None without one), its rounds' progress shown (`progress`:
    None live on a terminal, a line per round otherwise; False none); Ctrl-C raises Interrupted, saying which runs are
    complete (`interrupted()`) and that the finished batteries are cached."""
    if section is None:
        return None
    try:
        return section.run(jobs, say, progress)
    except KeyboardInterrupt:
        raise Interrupted(
            f"{interrupted()}; the robustness section was interrupted (its finished batteries are cached)"
        ) from None


# What the report is made of in the study folder; tables.json is moved in last (a report without it is incomplete).
REPORT_FILES = ("figures", "report.html", "report.md", "tables.json")
# The study folder's own subfolders: the runs (each a run's result folder with its manifest) and `--full`'s.
STUDY_FOLDERS = ("runs", "full", "robustness")


def _say(msg: str) -> None:
    """One line of the writing phase on stderr, indented under the runs' lines."""
    print(f"      {msg}", file=sys.stderr, flush=True)


def open_study_folder(out: Path) -> FolderLock:
    """Check `out` (new, empty, or a study folder of quadcosim's holding only what its manifest lists: UsageError
    naming what else is there), create and mark it, and return its lock, taken."""
    return open_marked_folder(out, "study", folders=list(STUDY_FOLDERS), files=[])


def _report_set(folder: Path) -> list[str]:
    """The files of the report set in `folder` (relative paths), as the manifest lists them."""
    found = []
    for name in REPORT_FILES:
        p = folder / name
        if p.is_dir() and not p.is_symlink():
            found += sorted(q.relative_to(folder).as_posix() for q in p.rglob("*") if q.is_file())
        elif p.is_file():
            found.append(name)
    return found


def _write_report(
    out: Path,
    tables: dict,
    traces: dict[str, dict],
    t_start: float,
    jobs: int = 1,
    say: Callable[[str], None] = lambda msg: None,
    previews: dict[str, bytes] | None = None,
) -> None:
    """The figures, report.md, report.html and tables.json written into a sibling staging folder (same folder depth:
    the report's relative links hold), then moved into `out`: the old set removed first (tables.json first of all),
    the new one moved in with tables.json last. A kill in between leaves a set without tables.json, which the next
    start removes; never files of two reports. The study's manifest lists the old and the new set while they change
    places, then the new one."""
    stage = stage_folder(out)
    try:
        write(stage, tables, traces, jobs, say, previews)
        say(f"writing {out / 'tables.json'} and moving the report into {out}")
        atomic_write_json(stage / "tables.json", tables)
        new = _report_set(stage)
        update_folder_manifest(out, files=sorted(set(new) | set(_report_set(out))))
        for name in reversed(REPORT_FILES):  # tables.json first
            remove_tree(out / name)
        for name in REPORT_FILES:  # tables.json last
            if (stage / name).exists():
                os.replace(stage / name, out / name)
        update_folder_manifest(out, files=new)
    finally:
        remove_tree(stage)


def clean_incomplete_report(out: Path) -> None:
    """A report set without tables.json (a kill while the report was moved in): removed; so are the staging
    folders of dead processes beside `out`."""
    clean_leftovers(out)
    if out.is_dir() and not (out / "tables.json").is_file():
        for name in REPORT_FILES:
            remove_tree(out / name)
        if folder_manifest(out) is not None:
            update_folder_manifest(out, files=[])


def _fmu_errors(log: list[str]) -> list[str]:
    return [line for line in log if line.startswith(("[Error]", "[Fatal]"))]


def build_tables(
    study: tuple[StudyRun, ...], paths: dict, results: dict[str, dict], check: dict, costs: dict, sweeps: list[dict], wall: float
) -> dict:
    """Everything the report says, as numbers (tables.json)."""
    runs = {e.scenario: _run_table(e, paths[e.scenario][1], results.get(e.scenario, {"crash": "no result"})) for e in study}
    return {
        "generated_by": "quadcosim reproduce",
        "provenance": provenance(_study_fmus(paths)),
        "windows": {k: list(v) for k, v in WINDOWS.items()},
        "paper_table": {"unit_as_printed": "rad (the values look like degrees)", "rows": PAPER_TABLE},
        "study": [{"scenario": e.scenario, "group": e.group, "label": e.label, "expect": e.expect} for e in study],
        "gamma_runs": list(GAMMA_RUNS),
        "literal_runs": list(LITERAL_RUNS),
        "runs": runs,
        "comparison": [_comparison_row(e, runs[e.scenario]) for e in study if e.group == "comparison"],
        "delay_check": {k: v for k, v in check.items() if k != "wall"},
        "costs": costs,
        "sweeps": sweeps,
        "wall_time_s": wall,
    }


def _run_table(e: StudyRun, sc: S.Scenario, r: dict) -> dict:
    """tables.json's entry of one study run: what it is (scenario, controller, master, overrides) and, from its result
    `r`, the crash or its outcome, metrics, parameters and events."""
    base = {
        "scenario": e.scenario,
        "group": e.group,
        "label": e.label,
        "expect": e.expect,
        "controller": sc.controller.model,
        "algorithm": sc.algorithm,
        "step_s": sc.step,
        "file": f"scenarios/{e.scenario}.toml",
        "overrides": dict(sc.controller.parameters),
        "paper_table": sc.paper_table,
    }
    if "crash" in r:
        return {**base, "crash": r["crash"], "completed": False}
    m = r["metrics"]
    return {
        **base,
        "completed": bool(m["completed"]),
        "rows": m["rows"],
        "error": m["error"],
        "stop_time_s": r["stop_time"],
        "failed_instance": r["failed_instance"],
        "fmu_log_errors": _fmu_errors(r["log"]),
        "wall_time_s": m["wall_time_s"],
        "timeseries": m.get("timeseries"),
        "parameters": r["params"],
        "tracking": m.get("tracking", {}),
        "effort": m.get("effort", {}),
        "estimation": m.get("estimation", {}),
        "samples": m.get("samples", {}),
        "events": r["events"],
        "surprise": (e.expect == "complete" and not m["completed"]) or (e.expect == "stop" and m["completed"]),
    }


def _comparison_row(e: StudyRun, run: dict) -> dict:
    """The main table's row of a comparison run: the paper's printed values beside its whole-run sigma_e (deg, rad),
    the latter only when it completed."""
    row = {
        "scenario": e.scenario,
        "label": e.label,
        "paper_table": run["paper_table"],
        "paper": PAPER_TABLE.get(run["paper_table"]),
    }
    tr = run.get("tracking", {}).get("all")
    if tr and run.get("completed"):
        row["sigma_e_deg"] = {a: tr[a]["sigma_e_deg"] for a in AXES}
        row["sigma_e_rad"] = {a: tr[a]["sigma_e_rad"] for a in AXES}
    return row
