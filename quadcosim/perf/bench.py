"""The speed benchmark: every engine on one scenario, in one process, interleaved round by round; medians and ratios.

The machine is shared: interleaving and medians of the rounds keep the ratios fair. Every engine records every
output of every FMU at every step and computes the same trajectory (checked: the maximum absolute difference
against our master is reported).

| engine | what | module |
|---|---|---|
| naive | FMPy's FMU2Slave API as in the FMPy examples, over the scenario's FMUs | naive.py |
| master | our master's Python loop (quadcosim.cosim.master) over the scenario's FMUs (the Python FMUs by default) | engines.py |
| floor | the Python cores called in process, no FMI: the cost of the Python model itself | floor.py |
| master_jacobi, libcosim | OSP libcosim (always Jacobi) and our master in Jacobi ordering | engines.py |
| native | our master's Python loop over the native (C) FMI 2 FMUs of the same models | engines.py |
| compiled | the compiled engine (quadcosim.engine) over the same native FMUs: what `run`, `sweep` use for them | engines.py |
| native_floor | the native FMUs' C cores in a C loop without FMI: the cost of the C model itself | native_floor.py |

Ratios (wall time, same run; the cpu_* keys the same in CPU time): vs_naive = naive / master and vs_libcosim =
libcosim / master_jacobi (how many times faster our master is), vs_floor = master / floor (what the FMI costs on
top of the Python model), native_vs_python = native / master, compiled_vs_native_master = native / compiled (how
many times faster the compiled engine is than our master over the same FMUs), compiled_vs_native_floor = compiled /
native_floor (what FMI and the engine cost on top of the C model), from `floor_pairs`: the two alternately, many times,
by the calling thread's CPU time (a run of each is some 60 ms: three wall-time rounds do not settle it). Also
measured: the cost of each FMU's calls in the master (calls.py), each controller's compute (costs.py), whole
`quadcosim run` processes (sampler.py).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

from ..cosim.scenario import Scenario
from .calls import fmu_call_costs
from .engines import Trajectory, max_difference, native_scenario, run_libcosim, run_prepared
from .floor import run_floor
from .naive import run_naive
from .sampler import PAPER, peak_rss_mb, run_process
from .targets import load, measure_commands


def _timed(fn: Callable[[], Trajectory]) -> tuple[float, float, Trajectory]:
    """(wall s, CPU s of this process, all threads, result)."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def engines(
    sc: Scenario, libcosim: bool, native: bool, native_dir: Path | None = None
) -> tuple[dict[str, Callable[[], Trajectory]], Scenario | None]:
    """The engines to time on `sc` (name -> a run), and the native scenario they use (its FMUs from `native_dir`,
    default the project's native-fmi2 folder; None without native FMUs)."""
    # Each engine's scenario is set up here, once: the timed runs are the master's instantiation, loop and record.
    python = sc.with_settings(engine="python")
    out: dict[str, Callable[[], Trajectory]] = {
        "naive": lambda: run_naive(sc),
        "master": lambda: run_prepared(python),
        "floor": lambda: run_floor(sc),
    }
    nat = native_scenario(sc, native_dir) if native else None
    if nat is not None:
        from ..engine import compiled
        from . import native_floor

        native_python = nat.with_settings(engine="python")
        out["native"] = lambda: run_prepared(native_python)
        if compiled.available():
            floor = native_floor.prepare(nat)  # the libraries are built here, once, not in the timed runs
            native_compiled = nat.with_settings(engine="compiled")
            out["compiled"] = lambda: run_prepared(native_compiled)
            out["native_floor"] = lambda: native_floor.run(floor)
    if libcosim:
        jac = sc.with_settings(algorithm="jacobi", engine="python")
        out["master_jacobi"] = lambda: run_prepared(jac)
        out["libcosim"] = lambda: run_libcosim(jac)
    return out, nat


def benchmark(
    sc: Scenario,
    repeat: int = 3,
    libcosim: bool = True,
    process: bool = True,
    scenario_path: Path = PAPER,
    fmu_dir: Path | None = None,
    costs_steps: int = 5000,
    native: bool = True,
    native_dir: Path | None = None,
    process_args: list[str] | None = None,
    commands: tuple[bool, bool, bool] | None = None,
) -> dict:
    """Run every engine `repeat` times, interleaved; medians, ratios and the side measurements (the native engines over
    the native FMI 2 FMUs in `native_dir`, default the project's build); `commands`: also time the build, reproduce and
    robustness commands (targets.measure_commands), each of the three when true."""
    from .costs import estimator_costs, estimator_only_costs, instruction_counts, recorded_bounds

    load_start = load()
    runs, nat = engines(sc, libcosim, native, native_dir)
    walls: dict[str, list[float]] = {name: [] for name in runs}
    cpus: dict[str, list[float]] = {name: [] for name in runs}
    last: dict[str, Trajectory] = {}
    for _ in range(repeat):
        for name, fn in runs.items():
            w, c, last[name] = _timed(fn)
            walls[name].append(w)
            cpus[name].append(c)
    load_engines = load()
    out = _engine_figures(sc, repeat, walls, cpus, last, libcosim)
    med = out["wall_s"]
    _native_figures(out, nat)
    if "compiled" in runs:
        out["floor_pairs"] = floor_pairs(runs["compiled"], runs["native_floor"])
        out["compiled_vs_native_floor"] = out["floor_pairs"]["cpu_ratio"]
    del last
    if nat is not None and "compiled" in med:
        from .realistic import realistic_row

        out["realistic"] = realistic_row(nat, Path(out["native_fmu_dir"]), repeat)
    out["fmu_call_us_per_step"] = fmu_call_costs(sc, costs_steps)
    out["controller_step_us"] = estimator_costs(costs_steps)
    out["estimator_only_us"] = estimator_only_costs(costs_steps)
    out["instructions_per_step"] = instruction_counts()  # deterministic: the embedded build under QEMU
    out["bounds"] = recorded_bounds()  # the flight library's worst cases, beside the host timings (not measured here)
    out["bench_peak_mb"] = peak_rss_mb()
    loads = {"start": load_start, "engines": load_engines}
    if process:
        out.update(_processes(sc, scenario_path, fmu_dir, repeat, nat is not None, process_args or []))
        loads["processes"] = load()
    else:
        out["peak_mb"] = out["bench_peak_mb"]
    if commands:
        out["commands"] = measure_commands(*commands, med.get("compiled"))
        _robustness_rates(out)
    out["loads"] = {**loads, "end": load()}
    return out


FLOOR_PAIRS = 25  # the compiled engine and the native floor take some 60 ms a run: many pairs cost a few seconds


def floor_pairs(compiled: Callable[[], Trajectory], floor: Callable[[], Trajectory], pairs: int = FLOOR_PAIRS) -> dict:
    """The compiled engine against the native floor, run alternately `pairs` times each and timed by this thread's CPU
    time (the engines' loops run in the calling thread; what other processes and a BLAS thread spinning take is not
    theirs) and by wall time: the medians, the minima and the ratios of the medians. A run of some 60 ms timed by wall
    time three times on a shared machine gave ratios from 0.8x to 2.2x; these give the same figure to about 1 %."""
    cpu: dict[str, list[float]] = {"compiled": [], "native_floor": []}
    wall: dict[str, list[float]] = {"compiled": [], "native_floor": []}
    for _ in range(pairs):
        for name, fn in (("compiled", compiled), ("native_floor", floor)):
            c0, t0 = time.thread_time(), time.perf_counter()
            fn()
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(time.thread_time() - c0)
    med = {f"{kind}_{name}": statistics.median(xs[name]) for kind, xs in (("cpu", cpu), ("wall", wall)) for name in cpu}
    low = {f"min_{kind}_{name}": min(xs[name]) for kind, xs in (("cpu", cpu), ("wall", wall)) for name in cpu}
    return {
        "pairs": pairs,
        **med,
        **low,
        "cpu_ratio": med["cpu_compiled"] / med["cpu_native_floor"],
        "wall_ratio": med["wall_compiled"] / med["wall_native_floor"],
        "min_cpu_ratio": low["min_cpu_compiled"] / low["min_cpu_native_floor"],
    }


def _robustness_rates(out: dict) -> None:
    """Into `out`: the robustness command's runs a second beside the compiled engine's and the floor's (perf.battery),
    when it was timed."""
    from .battery import rates

    counts = out["commands"].get("counts")
    med = out["wall_s"]
    if counts and counts.get("runs"):
        paper = {name: med[name] for name in ("compiled", "native_floor") if name in med}
        out["robustness_rates"] = rates(counts, out.get("compiled_vs_native_floor"), paper)


def _native_figures(out: dict, nat: Scenario | None) -> None:
    """Into `out`: our master over the native FMUs against the Python ones, and the compiled engine against our master
    and the native floor (when they ran)."""
    med, cpu, sim = out["wall_s"], out["cpu_s"], out["simulated_s"]
    if nat is not None:
        out["native_rtf"] = sim / med["native"]
        out["native_vs_python"] = med["native"] / med["master"]
        out["cpu_native_vs_python"] = cpu["native"] / cpu["master"]
        out["native_fmu_dir"] = str(next(iter(nat.components.values())).fmu.parent)
    if "compiled" in med:
        out["compiled_rtf"] = sim / med["compiled"]
        out["compiled_vs_native_master"] = med["native"] / med["compiled"]
        out["cpu_compiled_vs_native_master"] = cpu["native"] / cpu["compiled"]
        out["native_floor_rtf"] = sim / med["native_floor"]
        out["compiled_vs_native_floor"] = med["compiled"] / med["native_floor"]
        out["cpu_compiled_vs_native_floor"] = cpu["compiled"] / cpu["native_floor"]


def _engine_figures(
    sc: Scenario,
    repeat: int,
    walls: dict[str, list[float]],
    cpus: dict[str, list[float]],
    last: dict[str, Trajectory],
    libcosim: bool,
) -> dict:
    """The Python engines' medians, rates and ratios (wall and CPU) and their largest differences from our master."""
    med = {name: statistics.median(ws) for name, ws in walls.items()}
    cpu = {name: statistics.median(cs) for name, cs in cpus.items()}
    sim = sc.stop - sc.start
    n = int(round(sim / sc.step))
    out: dict = {
        "scenario": sc.name,
        "steps": n,
        "simulated_s": sim,
        "repeat": repeat,
        "wall_s": med,
        "walls_s": walls,
        "cpu_s": cpu,
        "rtf": sim / med["master"],
        "rtf_each": {name: sim / w for name, w in med.items()},
        "us_per_step": {name: w / n * 1e6 for name, w in med.items()},
        "vs_naive": med["naive"] / med["master"],
        "vs_floor": med["master"] / med["floor"],
        "vs_libcosim": (med["libcosim"] / med["master_jacobi"]) if libcosim else None,
        # the same ratios in CPU time (steadier on a shared machine; libcosim's counts its worker threads)
        "cpu_vs_naive": cpu["naive"] / cpu["master"],
        "cpu_vs_floor": cpu["master"] / cpu["floor"],
        "cpu_vs_libcosim": (cpu["libcosim"] / cpu["master_jacobi"]) if libcosim else None,
        "max_abs_difference_vs_master": {
            name: max_difference(last["master"], tr)
            for name, tr in last.items()
            if name not in ("master", "master_jacobi", "libcosim")
        },
    }
    if libcosim:
        out["max_abs_difference_vs_master"]["libcosim (vs master jacobi, without G1_true)"] = max_difference(
            last["master_jacobi"],
            (last["libcosim"][0], last["libcosim"][1], [c if "G1_true" not in c else "-" for c in last["libcosim"][2]]),
        )
    return out


def _processes(sc: Scenario, path: Path, fmu_dir: Path | None, repeat: int, native: bool, args: list[str]) -> dict:
    """Whole `quadcosim run` processes, interleaved, with the command line's `args` (--set, --stop): the scenario's
    FMUs (figures on), and with native FMUs the native FMI 2 FMUs with figures and without (the compiled engine)."""
    kinds: dict[str, list[str]] = {"run": []}
    if native:
        kinds["native_run"] = ["--fmus", "native-fmi2"]
        kinds["native_run_no_plots"] = ["--fmus", "native-fmi2", "--no-plots"]
    got: dict[str, list[dict[str, float]]] = {k: [] for k in kinds}
    for _ in range(repeat):
        for key, extra in kinds.items():
            got[key].append(run_process(path, [*args, *extra], fmu_dir=None if extra else fmu_dir))
    out: dict = {}
    for key, runs in got.items():
        out[f"{key}_wall_s"] = statistics.median(r["wall_s"] for r in runs)
        out[f"{key}_walls_s"] = [r["wall_s"] for r in runs]
    runs = got["run"]
    out["run_rtf"] = (sc.stop - sc.start) / out["run_wall_s"] if sc.stop - sc.start == 80.0 else None
    out["peak_mb"] = max(r["peak_mb"] for r in runs)
    out["peak_main_mb"] = max(r["peak_main_mb"] for r in runs)
    out["run_scenario"] = str(path)
    return out
