"""The speed benchmark: our master against a naive FMPy loop, the in-process floor and OSP libcosim.

All four run the same scenario (default: the paper scenario) in one process, interleaved round by
round, and the median wall time of the rounds is reported (the machine is shared: interleaving and
medians keep the ratios fair). Every run records every output of every FMU at every step.

- naive: FMPy's FMU2Slave API as in the FMPy examples: per step and FMU setReal(list), doStep,
  getReal(list), values in a dict, one list per row, numpy at the end.
- master: `Scenario.master().run()` (quadcosim.cosim.master), the engine of `quadcosim run`.
- floor: the same plant, controller and reference cores called in process with no FMI in between
  (`QuadrotorCore.step`, `BacksteppingController.step`, the reference, the plant's truth outputs),
  recording the same signals into a preallocated array: the cost of the model itself.
- libcosim: OSP libcosim through libcosimpy (`quadcosim.interop.libcosim.run_scenario_libcosim`). libcosim
  always runs the Jacobi ordering, so it is compared with our master in Jacobi ordering too.

- native: our master over the native (C) FMI 2 FMUs of the same models (build/fmus-native/fmi2), whose
  trajectory equals the Python FMUs' bit for bit; native_vs_python = native / master (wall time).
- native_compiled: a compiled loop over the same native FMUs (quadcosim/bench/loop.c, built with gcc on
  first use): the master's Gauss-Seidel ordering and recording in C, no interpreter. Its time is the
  stepping loop as the C program measures it (native_compiled_rtf); the whole process (start, dlopen,
  instantiation, writing the record) is native_compiled_process_s.

Ratios: vs_naive = naive / master, vs_libcosim = libcosim / master(jacobi) (how many times faster our
master is), vs_floor = master / floor (what the FMI costs on top of the model). Also measured: the
cost of each FMU call per step, each controller's compute per step (quadcosim.bench.costs), the whole
`quadcosim run` process (a subprocess: wall time and peak RSS).
"""

from __future__ import annotations

import atexit
import ctypes
import gc
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..cosim.master import Instance, role_rank
from ..cosim.scenario import Scenario
from ..fmus.catalog import ROOT

PAPER = ROOT / "scenarios" / "paper.toml"
Trajectory = tuple[np.ndarray, np.ndarray, list[str]]  # time, data (rows x columns), column names


# -- the four engines -------------------------------------------------------------------------------------
def run_master(sc: Scenario) -> Trajectory:
    res = sc.master().run(keep=True)
    if res.error is not None:
        raise res.error
    return res.time, res.data, [c.name for c in res.columns]


class _NaiveLoop:
    """The FMUs of a scenario through FMPy's FMU2Slave API, as in the FMPy examples: values by name in a dict,
    inputs and outputs as Python lists."""

    def __init__(self, sc: Scenario) -> None:
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        comps = list(sc.components.values())
        self.fmus, self.outs, self.ins = {}, {}, {}
        for c in comps:
            md = read_model_description(str(c.fmu))
            fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=_unzipped(c.fmu),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=c.name,
            )
            self.fmus[c.name] = fmu
            fmu.instantiate()
            fmu.setupExperiment(startTime=sc.start)
            fmu.enterInitializationMode()
            variables = {v.name: v for v in md.modelVariables}
            for name, value in c.parameters.items():
                v = variables[name]
                if v.type == "Integer":
                    fmu.setInteger([v.valueReference], [int(value)])
                else:
                    fmu.setReal([v.valueReference], [float(value)])
            fmu.exitInitializationMode()
            real_outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
            self.outs[c.name] = ([v.valueReference for v in real_outputs], [f"{c.name}.{v.name}" for v in real_outputs])
            conns = [x for x in sc.connections if x.dst.split(".", 1)[0] == c.name]
            self.ins[c.name] = ([variables[x.dst.split(".", 1)[1]].valueReference for x in conns], [x.src for x in conns])
        self.values: dict[str, float] = {}
        for c in comps:
            self.read(c.name)
        self.columns = [name for c in comps for name in self.outs[c.name][1]]
        self.order = sorted(comps, key=lambda c: role_rank(c.role))

    def set_inputs(self, name: str) -> None:
        vrs, sources = self.ins[name]
        if vrs:
            self.fmus[name].setReal(vrs, [self.values[s] for s in sources])

    def read(self, name: str) -> None:
        vrs, names = self.outs[name]
        self.values.update(zip(names, self.fmus[name].getReal(vrs), strict=True))

    def row(self, t: float) -> list[float]:
        return [t] + [self.values[x] for x in self.columns]

    def free(self) -> None:
        for fmu in self.fmus.values():
            fmu.terminate()
            fmu.freeInstance()
            fmu.freeLibrary()


def _naive_gauss_seidel(loop: _NaiveLoop, t: float, h: float) -> list[float] | None:
    """One step in the master's Gauss-Seidel ordering; the row is taken after the plant's torque is set, before it steps."""
    row = None
    for c in loop.order:
        loop.set_inputs(c.name)
        if c.role == "plant" and row is None:
            loop.read(c.name)
            row = loop.row(t)
        loop.fmus[c.name].doStep(t, h)
        loop.read(c.name)
    return row


def _naive_jacobi(loop: _NaiveLoop, t: float, h: float) -> list[float] | None:
    """One step in the master's Jacobi ordering: every FMU on the previous exchange."""
    for c in loop.order:
        loop.set_inputs(c.name)
    for c in loop.order:
        if c.role == "plant":
            loop.read(c.name)
    row = loop.row(t)
    for c in loop.order:
        loop.fmus[c.name].doStep(t, h)
    for c in loop.order:
        loop.read(c.name)
    return row


# The orderings the naive loop and the floor implement, named as the master names them.
NAIVE_ORDERINGS: dict[str, Callable[[_NaiveLoop, float, float], list[float] | None]] = {
    "gauss-seidel": _naive_gauss_seidel,
    "jacobi": _naive_jacobi,
}


def _ordering(sc: Scenario) -> str:
    if sc.algorithm not in NAIVE_ORDERINGS:
        raise ValueError(f"algorithm {sc.algorithm!r}: the benchmark's engines know {', '.join(NAIVE_ORDERINGS)}")
    return sc.algorithm


def run_naive(sc: Scenario) -> Trajectory:
    """A straightforward FMPy loop (FMU2Slave getReal/setReal/doStep with Python lists), same ordering."""
    step = NAIVE_ORDERINGS[_ordering(sc)]
    loop = _NaiveLoop(sc)
    n = int(round((sc.stop - sc.start) / sc.step))
    h = sc.step
    rows = []
    try:
        for k in range(n):
            row = step(loop, sc.start + k * h, h)
            if row is not None:
                rows.append(row)
    finally:
        loop.free()
    a = np.array(rows)
    return a[:, 0], a[:, 1:], loop.columns


def run_floor(sc: Scenario) -> Trajectory:
    """The model without FMI: the cores of the three FMUs called in process, the same row recorded."""
    from fmu_src.control.controllers import CONTROLLERS
    from fmu_src.control.paramspec import from_flat
    from plant_models.quadrotor import PlantParams, QuadrotorCore
    from plant_models.reference import ReferenceCore, ReferenceParams

    plant_def, ref_def, ctrl_def = sc.role("plant"), sc.role("reference"), sc.controller
    if plant_def is None or ref_def is None or ctrl_def is None or len(sc.components) != 3:
        raise ValueError("the floor runs the standard loop: one plant, one reference, one controller")
    plant = QuadrotorCore(from_flat(PlantParams, plant_def.parameters))
    plant.reset(sc.start)
    ref = ReferenceCore(from_flat(ReferenceParams, ref_def.parameters), sc.start)
    ctrl = CONTROLLERS[ctrl_def.model].build(ctrl_def.parameters)
    n = int(round((sc.stop - sc.start) / sc.step))
    h, t0 = sc.step, sc.start
    times = np.empty(n)
    data = np.empty((n, 39))
    gs = _ordering(sc) == "gauss-seidel"  # else Jacobi
    held = ctrl.tau  # Jacobi: the torque of the previous exchange
    gc_was_on = gc.isenabled()
    gc.disable()  # as in the master's loop: the ratio measures the FMI, not the garbage collector
    try:
        _floor_loop(n, t0, h, gs, times, data, plant, ref, ctrl, held)
    finally:
        if gc_was_on:
            gc.enable()
    names = _floor_names(plant_def.name, ref_def.name, ctrl_def.name)
    return times, data, names


def _floor_loop(
    n: int, t0: float, h: float, gs: bool, times: np.ndarray, data: np.ndarray, plant: Any, ref: Any, ctrl: Any, held: tuple
) -> None:
    """The master's row semantics: plant and reference at t_k, the torque the plant holds over the step
    (Gauss-Seidel: tau_k, computed first; Jacobi: tau_{k-1}, the controller steps after the row)."""
    step, plant_step, g1_true, outputs = ctrl.step, plant.step, plant.g1_true, ref.outputs
    inertia, theta_true, dist = plant.inertia_now, plant.theta_true_now, plant.disturbance_now
    for k in range(n):
        t = t0 + k * h
        x = plant.x
        r, dr, ddr = outputs()
        if gs:
            held = step(t, h, (x[0], x[1], x[2]), (x[3], x[4], x[5]), r, dr, ddr)
        times[k] = t
        data[k] = (
            *x,
            *inertia(),
            *theta_true(),
            *dist(),
            *g1_true(held),
            *r,
            *dr,
            *ddr,
            *held,
            *ctrl.e_theta,
            *ctrl.theta_used,
            *ctrl.lumped_hat,
        )
        if gs:
            plant_step(t, h, held)
        else:
            new = step(t, h, (x[0], x[1], x[2]), (x[3], x[4], x[5]), r, dr, ddr)
            plant_step(t, h, held)
            held = new
        ref.t = t + h


def _floor_names(plant: str, ref: str, ctrl: str) -> list[str]:
    angles = ("roll", "pitch", "yaw")
    return (
        [f"{plant}.{v}" for v in (*angles, "p", "q", "r")]
        + [f"{plant}.{s}_{a}" for s in ("J", "theta_true", "D", "G1_true") for a in "xyz"]
        + [f"{ref}.{a}_ref{s}" for s in ("", "_dot", "_ddot") for a in angles]
        + [f"{ctrl}.tau_{a}" for a in "xyz"]
        + [f"{ctrl}.e_{a}" for a in angles]
        + [f"{ctrl}.{s}_{a}" for s in ("theta_hat", "G1_hat") for a in "xyz"]
    )


LOOP_SOURCE = Path(__file__).with_name("loop.c")
_LOOP: dict[str, Path] = {}
_LOOP_TIMES: list[tuple[float, float, float]] = []  # (loop s, process wall s, loop CPU s) of each compiled run


def compiled_loop() -> Path:
    """loop.c compiled once per process (gcc, FMPy's FMI 2 headers) into a temporary folder."""
    if "exe" not in _LOOP:
        import fmpy

        gcc = shutil.which("gcc")
        if gcc is None:
            raise RuntimeError("gcc not found: the compiled loop needs a C compiler")
        d = tempfile.mkdtemp(prefix="qc_bench_loop_")
        atexit.register(shutil.rmtree, d, True)
        exe = Path(d) / "loop"
        headers = Path(fmpy.__file__).parent / "c-code"
        cmd = [gcc, "-std=c99", "-O2", "-Wall", "-Wextra", f"-I{headers}", str(LOOP_SOURCE), "-o", str(exe), "-ldl"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"compiling {LOOP_SOURCE} failed: {res.stderr.strip()[-500:]}")
        _LOOP["exe"] = exe
    return _LOOP["exe"]


def _loop_plan(sc: Scenario) -> tuple[str, list[str]]:
    """The plan file of loop.c for `sc` (Gauss-Seidel, FMI 2 native FMUs, Real parameters) and its column names."""
    from fmpy import read_model_description

    if sc.algorithm != "gauss-seidel":
        raise ValueError("the compiled loop runs the Gauss-Seidel ordering only")
    comps = sorted(sc.components.values(), key=lambda c: role_rank(c.role))
    mds = {c.name: read_model_description(str(c.fmu)) for c in sc.components.values()}
    columns: list[str] = []
    first: dict[str, int] = {}
    for c in sc.components.values():  # the master's column order: instance by instance, in scenario order
        first[c.name] = len(columns)
        columns += [f"{c.name}.{v.name}" for v in mds[c.name].modelVariables if v.causality == "output" and v.type == "Real"]
    index = {n: j for j, n in enumerate(columns)}
    steps = int(round((sc.stop - sc.start) / sc.step))
    lines = [f"steps {steps} step {sc.step!r} start {sc.start!r} outputs {len(columns)} fmus {len(comps)}"]
    for c in comps:
        md = mds[c.name]
        if md.fmiVersion != "2.0":
            raise ValueError(f"{c.name}: the compiled loop takes FMI 2.0 FMUs")
        d = Path(_unzipped(c.fmu))
        lib = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        if "_Py_" in lib.read_bytes().decode("latin-1"):
            raise ValueError(f"{c.fmu} is a Python FMU: the compiled loop runs native FMUs (no interpreter)")
        byname = {v.name: v for v in md.modelVariables}
        outs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        conns = [k for k in sc.connections if k.dst.split(".", 1)[0] == c.name]
        params = []
        for name, value in c.parameters.items():
            if byname[name].type != "Real":
                raise ValueError(f"{c.name}.{name}: the compiled loop sets Real parameters only")
            params.append(f"{byname[name].valueReference} {float(value)!r}")
        lines.append(
            f"fmu {lib} {md.guid} {(d / 'resources').as_uri()} {c.name} {first[c.name]} {len(outs)} {int(c.role == 'plant')}"
        )
        lines.append("outvr " + " ".join(str(v.valueReference) for v in outs))
        lines.append(
            f"inputs {len(conns)} " + " ".join(f"{byname[k.dst.split('.', 1)[1]].valueReference} {index[k.src]}" for k in conns)
        )
        lines.append(f"params {len(params)} " + " ".join(params))
    return "\n".join(lines) + "\n", columns


def run_compiled(sc: Scenario) -> Trajectory:
    """The compiled loop (loop.c) over the native FMI 2 FMUs of `sc`; its times go to _LOOP_TIMES."""
    plan, columns = _loop_plan(sc)
    exe = compiled_loop()
    with tempfile.TemporaryDirectory(prefix="qc_bench_loop_run_") as tmp:
        (Path(tmp) / "plan.txt").write_text(plan, encoding="utf-8")
        t0 = time.perf_counter()
        res = subprocess.run([str(exe), str(Path(tmp) / "plan.txt"), str(Path(tmp) / "out.bin")], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if res.returncode != 0:
            raise RuntimeError(f"the compiled loop failed: {res.stderr.strip()[-500:]}")
        data = np.fromfile(Path(tmp) / "out.bin", dtype=np.float64).reshape(-1, len(columns))
    words = res.stdout.split()
    _LOOP_TIMES.append((float(words[1]), wall, float(words[5])))
    steps = data.shape[0]
    return sc.start + np.arange(steps) * sc.step, data, columns


def native_scenario(sc: Scenario) -> Scenario | None:
    """`sc` with every component's FMU replaced by the native FMI 2 FMU of its model (None if one is not built)."""
    import copy

    from ..cosim.scenario import fmu_dir_default

    folder = fmu_dir_default("native-fmi2")
    new = copy.deepcopy(sc)
    for c in new.components.values():
        c.fmu = folder / f"{c.model}.fmu"
        if not c.fmu.is_file():
            return None
    new.fmus = "native-fmi2"
    return new


def run_libcosim(sc: Scenario) -> Trajectory:
    from ..interop.libcosim import run_scenario_libcosim

    t, cols = run_scenario_libcosim(sc)
    names = list(cols)
    return t, np.column_stack([cols[c] for c in names]), names


_UNZIPPED: dict[Path, str] = {}


def _unzipped(fmu: Path) -> str:
    """The naive loop's own extraction of an FMU (once per process, removed at exit)."""
    from fmpy import extract

    key = fmu.resolve()
    if key not in _UNZIPPED:
        if not _UNZIPPED:
            atexit.register(lambda: [shutil.rmtree(d, ignore_errors=True) for d in _UNZIPPED.values()])
        _UNZIPPED[key] = extract(str(key), unzipdir=tempfile.mkdtemp(prefix=f"qc_bench_{key.stem}_"))
    return _UNZIPPED[key]


def max_difference(a: Trajectory, b: Trajectory) -> float:
    """Largest absolute difference over the columns both trajectories have (inf if the times differ by more
    than 1e-12 s: libcosim counts time in integer nanoseconds)."""
    if a[0].shape != b[0].shape or not np.allclose(a[0], b[0], rtol=0.0, atol=1e-12):
        return float("inf")
    ib = {n: j for j, n in enumerate(b[2])}
    common = [(i, ib[n]) for i, n in enumerate(a[2]) if n in ib]
    return float(max(np.max(np.abs(a[1][:, i] - b[1][:, j])) for i, j in common))


# -- per-FMU call costs ---------------------------------------------------------------------------------
def fmu_call_costs(sc: Scenario, n_steps: int = 5000) -> dict[str, dict[str, float]]:
    """Microseconds per step spent in each FMU's setReal, doStep and getReal (the master's calls, timed)."""
    from ..cosim.master import Wiring

    sc = sc.with_settings(stop=sc.start + n_steps * sc.step)
    log: list[str] = []
    insts = [Instance(spec, log) for spec in sc.master().components]
    try:
        wiring = Wiring(insts, sc.connections)
        for inst in insts:
            inst.instantiate(sc.start, sc.stop)
        wiring.connect()
        h, clock = sc.step, time.perf_counter
        tc, hc = ctypes.c_double(sc.start), ctypes.c_double(h)
        acc = {w.name: {"setReal": 0.0, "doStep": 0.0, "getReal": 0.0} for w in wiring.order}
        for k in range(n_steps):
            tc.value = sc.start + k * h
            for w in wiring.order:
                a = acc[w.name]
                c0 = clock()
                if w.set_args is not None:
                    for fn, args in w.gather:
                        fn(*args)
                    w.set(*w.set_args)
                c1 = clock()
                for args in w.direct:
                    w.get(*args)
                c2 = clock()
                w.do(w.comp, tc, hc, *w.step_tail)
                c3 = clock()
                for args in w.post:
                    w.get(*args)
                c4 = clock()
                a["setReal"] += c1 - c0
                a["getReal"] += (c2 - c1) + (c4 - c3)
                a["doStep"] += c3 - c2
        return {name: {call: v / n_steps * 1e6 for call, v in calls.items()} for name, calls in acc.items()}
    finally:
        for inst in insts:
            inst.free()


# -- the whole `quadcosim run` process --------------------------------------------------------------------
def run_process(scenario: Path, extra: list[str] | None = None, fmu_dir: Path | None = None) -> dict[str, float]:
    """Wall time and memory of `quadcosim run SCENARIO` in a subprocess, sampled every 50 ms from /proc:
    peak_mb is the largest memory of the process and its helpers together (proportional set sizes:
    pages shared after a fork counted once), peak_main_mb the largest VmHWM of any one of them.
    (wait4's ru_maxrss is no use here: Linux carries the forking parent's resident set over exec.)"""
    with tempfile.TemporaryDirectory(prefix="qc_bench_run_") as out:
        cmd = [sys.executable, "-m", "quadcosim.cli", "run", str(scenario), "--out", out, *(extra or [])]
        if fmu_dir is not None:
            cmd += ["--fmu-dir", str(fmu_dir)]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT)
        peak = [0, 0]
        stop = threading.Event()

        def sample() -> None:
            while not stop.wait(0.05):
                total, largest = _tree_memory_kb(proc.pid)
                peak[0], peak[1] = max(peak[0], total), max(peak[1], largest)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        _, status, _ = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        stop.set()
        sampler.join()
        proc.returncode = os.waitstatus_to_exitcode(status)
        err = proc.stderr.read().decode() if proc.stderr else ""
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {err[-2000:]}")
    return {"wall_s": wall, "peak_mb": peak[0] / 1024.0, "peak_main_mb": peak[1] / 1024.0}


def _tree_memory_kb(pid: int) -> tuple[int, int]:
    """(sum of Pss, largest VmHWM) in kB over a process and all its descendants, from /proc; the resident
    set stands in for Pss where smaps_rollup is missing; (0, 0) where /proc is missing."""
    children: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return 0, 0
    for name in entries:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", encoding="ascii", errors="replace") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(name))
    total, largest, todo = 0, 0, [pid]
    while todo:
        p = todo.pop()
        total += _proc_kb(p, "smaps_rollup", "Pss:") or _proc_kb(p, "status", "VmRSS:")
        largest = max(largest, _proc_kb(p, "status", "VmHWM:"))
        todo.extend(children.get(p, []))
    return total, largest


def _proc_kb(pid: int, file: str, key: str) -> int:
    try:
        with open(f"/proc/{pid}/{file}", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith(key):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# -- the benchmark ------------------------------------------------------------------------------------------
def _timed(fn: Callable[[], Trajectory]) -> tuple[float, float, Trajectory]:
    """(wall s, CPU s of this process, all threads, result)."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def benchmark(
    sc: Scenario,
    repeat: int = 3,
    libcosim: bool = True,
    process: bool = True,
    scenario_path: Path = PAPER,
    fmu_dir: Path | None = None,
    costs_steps: int = 5000,
    native: bool = True,
) -> dict:
    """Run every engine `repeat` times, interleaved; medians, ratios and the side measurements."""
    from .costs import estimator_costs, estimator_only_costs, instruction_counts

    jac = sc.with_settings(algorithm="jacobi")
    engines: dict[str, Callable[[], Trajectory]] = {
        "naive": lambda: run_naive(sc),
        "master": lambda: run_master(sc),
        "floor": lambda: run_floor(sc),
    }
    nat = native_scenario(sc) if native else None
    if nat is not None:
        engines["native"] = lambda: run_master(nat)
        if nat.algorithm == "gauss-seidel" and shutil.which("gcc"):
            engines["native_compiled"] = lambda: run_compiled(nat)
    _LOOP_TIMES.clear()
    if libcosim:
        engines["master_jacobi"] = lambda: run_master(jac)
        engines["libcosim"] = lambda: run_libcosim(jac)
    walls: dict[str, list[float]] = {name: [] for name in engines}
    cpus: dict[str, list[float]] = {name: [] for name in engines}
    last: dict[str, Trajectory] = {}
    for _ in range(repeat):
        for name, fn in engines.items():
            w, c, last[name] = _timed(fn)
            walls[name].append(w)
            cpus[name].append(c)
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
    if nat is not None:
        out["native_rtf"] = sim / med["native"]
        out["native_vs_python"] = med["native"] / med["master"]
        out["cpu_native_vs_python"] = cpu["native"] / cpu["master"]
        out["native_fmu_dir"] = str(next(iter(nat.components.values())).fmu.parent)
    if _LOOP_TIMES:
        loop_s = statistics.median(t[0] for t in _LOOP_TIMES)
        out["native_compiled_loop_s"] = loop_s
        out["native_compiled_rtf"] = sim / loop_s
        out["native_compiled_process_s"] = statistics.median(t[1] for t in _LOOP_TIMES)
        out["native_compiled_cpu_s"] = statistics.median(t[2] for t in _LOOP_TIMES)
        out["cpu_native_compiled_rtf"] = sim / out["native_compiled_cpu_s"]
        out["native_compiled_process_rtf"] = sim / out["native_compiled_process_s"]
    del last
    out["fmu_call_us_per_step"] = fmu_call_costs(sc, costs_steps)
    out["controller_step_us"] = estimator_costs(costs_steps)
    out["estimator_only_us"] = estimator_only_costs(costs_steps)
    out["instructions_per_step"] = instruction_counts()  # deterministic: the embedded build under QEMU
    out["bench_peak_mb"] = peak_rss_mb()
    if process:
        runs = [run_process(scenario_path, fmu_dir=fmu_dir) for _ in range(repeat)]
        out["run_wall_s"] = statistics.median(r["wall_s"] for r in runs)
        out["run_rtf"] = sim / out["run_wall_s"] if sc.stop - sc.start == 80.0 else None
        out["peak_mb"] = max(r["peak_mb"] for r in runs)
        out["peak_main_mb"] = max(r["peak_main_mb"] for r in runs)
        out["run_walls_s"] = [r["wall_s"] for r in runs]
        out["run_scenario"] = str(scenario_path)
    else:
        out["peak_mb"] = out["bench_peak_mb"]
    return out


def report(r: dict) -> str:
    lines = [
        f"scenario {r['scenario']}: {r['steps']} steps ({r['simulated_s']:g} s simulated), median of {r['repeat']} "
        "interleaved rounds"
    ]
    lines.append(f"  {'engine':16s} {'wall [s]':>9s} {'x real time':>12s} {'us/step':>9s} {'CPU [s]':>9s}")
    for name, w in r["wall_s"].items():
        lines.append(f"  {name:16s} {w:9.3f} {r['rtf_each'][name]:12.1f} {r['us_per_step'][name]:9.2f} {r['cpu_s'][name]:9.3f}")
    lines.append(f"  master vs naive FMPy loop: {r['vs_naive']:.2f}x faster (CPU time: {r['cpu_vs_naive']:.2f}x; target >= 1.5)")
    lines.append(
        f"  master vs in-process floor: {r['vs_floor']:.2f}x the floor's time (CPU time: {r['cpu_vs_floor']:.2f}x; target <= 1.5)"
    )
    if r.get("vs_libcosim") is not None:
        lines.append(
            f"  master (jacobi) vs OSP libcosim: {r['vs_libcosim']:.2f}x faster (CPU time: {r['cpu_vs_libcosim']:.2f}x; "
            "target > 1)"
        )
    if r.get("native_rtf") is not None:
        lines.append(
            f"  master over the native FMI 2 FMUs: {r['native_rtf']:.1f}x real time (target >= 200; by CPU time "
            f"{r['simulated_s'] / r['cpu_s']['native']:.0f}x); "
            f"native / Python wall time {r['native_vs_python']:.3f} = {1 / r['native_vs_python']:.2f}x faster "
            f"(CPU time: {1 / r['cpu_native_vs_python']:.2f}x)"
        )
    if r.get("native_compiled_rtf") is not None:
        lines.append(
            f"  compiled loop (quadcosim/bench/loop.c) over the native FMUs: {r['native_compiled_rtf']:.0f}x real time "
            f"(target >= 1000; by the loop's CPU time {r['cpu_native_compiled_rtf']:.0f}x; "
            f"the loop {r['native_compiled_loop_s']:.3f} s; the whole process "
            f"{r['native_compiled_process_s']:.3f} s = {r['native_compiled_process_rtf']:.0f}x)"
        )
    lines.append(
        "  same trajectory: max |difference| vs master: "
        + ", ".join(f"{k} {v:.3g}" for k, v in r["max_abs_difference_vs_master"].items())
    )
    lines.append("  FMU calls in the master [us per step]:")
    for name, calls in r["fmu_call_us_per_step"].items():
        lines.append(
            f"    {name:12s} " + "  ".join(f"{c} {v:5.2f}" for c, v in calls.items()) + f"  total {sum(calls.values()):5.2f}"
        )
    lines.append("  controller compute in process [us per step]: step (estimator alone)")
    for m, v in r["controller_step_us"].items():
        lines.append(f"    {m:24s} {v:6.2f}  ({r['estimator_only_us'][m]:5.2f})")
    counted = r.get("instructions_per_step", {})
    if counted.get("targets"):
        lines.append(
            "  instructions per controller step (exact, the embedded build under QEMU): " + ", ".join(counted["targets"])
        )
        for m in next(iter(counted["targets"].values())):
            lines.append(f"    {m:24s} " + "  ".join(f"{c[m]['mean']:9.1f}" for c in counted["targets"].values()))
    elif counted:
        lines.append(f"  instructions per controller step: {counted['source']}")
    if "run_wall_s" in r:
        rtf = f" = {r['run_rtf']:.1f}x real time (target >= 20)" if r.get("run_rtf") else ""
        lines.append(
            f"  quadcosim run {Path(r['run_scenario']).name} (whole process, CSV + metrics + figures): "
            f"{r['run_wall_s']:.2f} s{rtf}"
        )
        lines.append(
            f"    peak memory {r['peak_mb']:.0f} MB, the run and its helpers together (Pss; largest single process "
            f"VmHWM {r['peak_main_mb']:.0f} MB; target < 300)"
        )
    lines.append(f"  this benchmark process: peak RSS {r['bench_peak_mb']:.0f} MB")
    return "\n".join(lines)


def memory_growth(
    scenario: Path = PAPER, stops: tuple[float, ...] = (80.0, 400.0, 1200.0, 3600.0), fmu_dir: Path | None = None
) -> list[dict[str, float]]:
    """Peak RSS of `quadcosim run --stream-only` for runs of growing length (flat memory means streaming works)."""
    from ..cosim.scenario import load

    sc = load(scenario, fmu_dir)
    out = []
    with tempfile.TemporaryDirectory(prefix="qc_bench_mem_") as tmp:
        for stop in stops:
            path = Path(tmp) / f"{scenario.stem}_{stop:g}.toml"
            path.write_text(_with_stop(scenario.read_text(encoding="utf-8"), stop), encoding="utf-8")
            r = run_process(path, ["--stream-only"], fmu_dir=fmu_dir)
            out.append({"stop_s": stop, "steps": int(round((stop - sc.start) / sc.step)), **r})
    return out


def _with_stop(toml_text: str, stop: float) -> str:
    lines = toml_text.splitlines()
    for i, line in enumerate(lines):
        if line.strip().startswith("stop ") or line.strip().startswith("stop="):
            lines[i] = f"stop = {stop!r}"
            return "\n".join(lines) + "\n"
    raise ValueError("the scenario has no 'stop =' line")
