"""The paper's study (Tables 2-3, Figs. 3-15) as one job: runs every study scenario in parallel, then
writes tables.json, the figures and the report (report.md, report.html) into one folder.

    DIR/runs/<scenario>/   timeseries.csv, metrics.json and the per-run figures (quadcosim.cosim.runner.run)
    DIR/figures/*.png      the study's figures (paper Figs. 3-15 and torques)
    DIR/tables.json        every number of the report, with the paper's printed values beside ours
    DIR/report.md, DIR/report.html   the report (the HTML has the figures inline)

Each scenario runs in its own worker process (a fresh interpreter per run, as `quadcosim run` would).
Besides the co-simulations, two small in-process checks back the report's explanation of the
one-step-delay results: the exact discrete-time linearisation of the USDE rate loop and a theta_min
scan of the nonlinear closed loop; and the per-step compute cost of every controller is measured.
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from ..cosim import scenario as S
from ..cosim.metrics import AXES, WINDOWS
from ..cosim.results import atomic_write_json
from ..errors import ScenarioError, UsageError
from ..fmus.catalog import ROOT
from .analysis import analyse, delay_check, effective_parameters
from .render import SWEEP_HINT, write
from .runs import GAMMA_RUNS, LITERAL_RUNS, PAPER_TABLE, STUDY, StudyRun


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


def run_one(path: str, fmu_dir: str | None, out_dir: str) -> dict:
    """Worker: run one scenario into out_dir with quadcosim.cosim.runner.run; return its metrics, log and traces."""
    from ..cosim.runner import run

    t0 = time.perf_counter()
    name = Path(path).stem
    try:
        sc = S.load(path, Path(fmu_dir) if fmu_dir else None)
        name = sc.name
        out = Path(out_dir)
        for stale in out.glob("*.png"):  # figures of an earlier run of this scenario would mislead
            stale.unlink()
        summary = run(sc, out, plots=True, progress=False)
        res = summary.result
        params = effective_parameters(sc)
        events, traces = ({}, {"t": [], "head_t": []})
        if res.time is not None and res.rows > 0:
            events, traces = analyse(sc, res.time[: res.rows], res.data[: res.rows], res.columns, params)
        err = res.error
        return {
            "name": name,
            "metrics": summary.metrics,
            "log": list(res.log),
            "params": params,
            "stop_time": (None if err is None else getattr(err, "time", None)),
            "failed_instance": (None if err is None else getattr(err, "instance", None)),
            "events": events,
            "traces": traces,
            "wall": time.perf_counter() - t0,
        }
    except ScenarioError:
        raise
    except Exception as exc:  # a crash (not a simulation stop): reported, the study goes on
        return {
            "name": name,
            "crash": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "wall": time.perf_counter() - t0,
        }


# -- compute cost of each controller ----------------------------------------------------------------------


def controller_costs() -> dict:
    """Per-step costs of every registered controller, measured in process by quadcosim.bench.costs."""
    try:
        from ..bench import costs as _costs  # imported lazily: the study runs without it

        full, own = _costs.estimator_costs(), _costs.estimator_only_costs()
    except (ImportError, AttributeError) as exc:
        return {"source": f"not measured: quadcosim.bench.costs unavailable ({exc})", "controllers": {}}
    return {
        "source": "quadcosim.bench.costs: estimator_costs() and estimator_only_costs(), median of interleaved rounds "
        "on a recorded closed-loop input trajectory, in process",
        "controllers": {m: {"step_us": float(full[m]), "estimator_us": float(own[m])} for m in full if m in own},
    }


# -- the study ------------------------------------------------------------------------------------------


@dataclass
class StudyResult:
    tables: dict
    traces: dict[str, dict]
    out: Path
    crashed: list[str]
    wall: float


def _progress(total: int, enabled: bool) -> tuple[Callable[[str], None], Callable[[], None]]:
    if enabled:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="run", desc="reproduce", leave=False)

        def note(msg: str) -> None:
            bar.update(1)
            bar.write(msg, file=sys.stderr)

        return note, bar.close
    done = [0]

    def note(msg: str) -> None:
        done[0] += 1
        print(f"[{done[0]}/{total}] {msg}", file=sys.stderr, flush=True)

    return note, lambda: None


def run_study(
    out: Path,
    jobs: int | None = None,
    fmu_dir: Path | None = None,
    scenario_dir: Path | None = None,
    sweeps: list[Path] | None = None,
    progress: bool | None = None,
    study: tuple[StudyRun, ...] = STUDY,
) -> StudyResult:
    """Run every study scenario (in parallel), the in-process checks and the cost measurement; write
    tables.json, the figures and the report into `out`."""
    t_start = time.perf_counter()
    scenario_dir = scenario_dir or scenario_dir_default()
    paths = {}
    for entry in study:  # validate everything before any run starts: a bad file costs nothing
        p = scenario_dir / f"{entry.scenario}.toml"
        sc = S.load(p, fmu_dir)
        paths[entry.scenario] = (p, sc)
    if not jobs:
        jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if progress is None:
        progress = sys.stderr.isatty()
    note, close = _progress(len(study) + 1, progress)
    results: dict[str, dict] = {}
    check: dict = {}
    # Long runs first; the short ones (expected to stop early) and the in-process check fill in.
    order = sorted(study, key=lambda e: e.expect != "complete")
    ctx = get_context("spawn")
    try:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, max_tasks_per_child=1) as pool:
            futures: dict[Future, str] = {}
            for e in order:
                p, sc = paths[e.scenario]
                futures[pool.submit(run_one, str(p), str(fmu_dir) if fmu_dir else None, str(out / "runs" / sc.name))] = e.scenario
            futures[pool.submit(delay_check)] = ""
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    key = futures[f]
                    res = f.result()
                    if key == "":
                        check = res
                        note(f"delay check (linear analysis + theta_min scan): {res['wall']:.1f} s")
                        continue
                    results[key] = res
                    if "crash" in res:
                        note(f"{key}: CRASHED: {res['crash']}")
                    else:
                        m = res["metrics"]
                        state = "completed" if m["completed"] else f"stopped at t = {res['stop_time']:.4g} s"
                        note(f"{key}: {state} ({m['rows']} steps, {res['wall']:.1f} s)")
    finally:
        close()
    costs = controller_costs()
    tables = build_tables(study, paths, results, check, costs, find_sweeps(sweeps), time.perf_counter() - t_start)
    traces = {k: v.get("traces", {}) for k, v in results.items()}
    write(out, tables, traces)
    tables["wall_time_s"] = time.perf_counter() - t_start
    atomic_write_json(out / "tables.json", tables)
    crashed = [k for k, v in results.items() if "crash" in v]
    return StudyResult(tables, traces, out, crashed, time.perf_counter() - t_start)


def _fmu_errors(log: list[str]) -> list[str]:
    return [line for line in log if line.startswith(("[Error]", "[Fatal]"))]


def build_tables(
    study: tuple[StudyRun, ...], paths: dict, results: dict[str, dict], check: dict, costs: dict, sweeps: list[dict], wall: float
) -> dict:
    """Everything the report says, as numbers (tables.json)."""
    runs: dict[str, dict] = {}
    for e in study:
        _, sc = paths[e.scenario]
        r = results.get(e.scenario, {"crash": "no result"})
        base = {
            "scenario": e.scenario,
            "group": e.group,
            "label": e.label,
            "expect": e.expect,
            "controller": sc.controller.model,
            "algorithm": sc.algorithm,
            "file": f"scenarios/{e.scenario}.toml",
            "overrides": dict(sc.controller.parameters),
            "paper_table": sc.paper_table,
        }
        if "crash" in r:
            runs[e.scenario] = {**base, "crash": r["crash"], "completed": False}
            continue
        m = r["metrics"]
        runs[e.scenario] = {
            **base,
            "completed": bool(m["completed"]),
            "rows": m["rows"],
            "error": m["error"],
            "stop_time_s": r["stop_time"],
            "failed_instance": r["failed_instance"],
            "fmu_log_errors": _fmu_errors(r["log"]),
            "wall_time_s": m["wall_time_s"],
            "parameters": r["params"],
            "tracking": m.get("tracking", {}),
            "effort": m.get("effort", {}),
            "estimation": m.get("estimation", {}),
            "samples": m.get("samples", {}),
            "events": r["events"],
            "surprise": (e.expect == "complete" and not m["completed"]) or (e.expect == "stop" and m["completed"]),
        }
    comparison = []
    for e in study:
        if e.group != "comparison":
            continue
        run = runs[e.scenario]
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
        comparison.append(row)
    return {
        "generated_by": "quadcosim reproduce",
        "windows": {k: list(v) for k, v in WINDOWS.items()},
        "paper_table": {"unit_as_printed": "rad (the values look like degrees)", "rows": PAPER_TABLE},
        "study": [{"scenario": e.scenario, "group": e.group, "label": e.label, "expect": e.expect} for e in study],
        "gamma_runs": list(GAMMA_RUNS),
        "literal_runs": list(LITERAL_RUNS),
        "runs": runs,
        "comparison": comparison,
        "delay_check": {k: v for k, v in check.items() if k != "wall"},
        "costs": costs,
        "sweeps": sweeps,
        "wall_time_s": wall,
    }
