"""Runs a scenario in OSP libcosim (through libcosimpy), a second co-simulation engine independent of ours.

    from quadcosim.interop.libcosim import run_scenario_libcosim
    time, cols = run_scenario_libcosim(scenario)          # exports the scenario to a temporary SSP
    time, cols = run_scenario_libcosim(scenario, "x.ssp") # or runs an SSP written by `quadcosim export-ssp`
    cols["plant.roll"], cols["controller.tau_x"], ...

What libcosim does (libcosim fixed_step_algorithm.cpp, execution.cpp): it instantiates every FMU,
sets the start values and the SSP parameter values, enters initialization mode, runs N rounds of
"get outputs, transfer along the connections, set inputs" (N = number of FMUs), exits initialization
mode and transfers once more. Each step then calls fmi2DoStep(t_k, h) on every FMU (in parallel, on
a thread pool), and only afterwards transfers outputs to inputs: every FMU steps on the previous
exchange. That is our master's Jacobi ordering (one step of delay in the loop: the plant holds
tau_{k-1} over [t_k, t_k + h]).

Rows: row k holds the values libcosim's time-series observer recorded at step k, i.e. the outputs
after the FMUs' step k - 1 (row 0: after initialization): plant and reference at t_k and the
controller's torque published at t_{k-1}, the one the plant holds over [t_k, t_k + h]. That is row k
of our Jacobi master for every column except the plant's G1_true_*: libcosim reads outputs right
after fmi2DoStep, before the new torque is set, so G1_true there is evaluated with the previous
torque (our master re-reads it after the inputs of the step are set).
Times are libcosim's: integer nanoseconds; t_k = ns / 1e9 is the time libcosim passes to fmi2DoStep.
"""

from __future__ import annotations

import ctypes
import math
import tempfile
from pathlib import Path

import numpy as np

from ..cosim.scenario import Scenario
from ..errors import LibcosimError

LOG_LEVELS = ("trace", "debug", "info", "warning", "error", "fatal")


def _lib():
    from libcosimpy._internal import libcosimc

    return libcosimc()


def _last_error() -> str:
    from libcosimpy._internal import get_last_error_message

    try:
        return get_last_error_message()
    except Exception:  # pragma: no cover - no message available
        return "(no message from libcosim)"


def run_scenario_libcosim(
    scenario: Scenario, ssp_path: str | Path | None = None, *, chunk: int = 4000, log_level: str = "warning"
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Run `scenario` in OSP libcosim and return (time [s], {"instance.variable": values}).

    ssp_path: an SSP archive of this scenario (`quadcosim export-ssp`); when None the scenario is
    exported to a temporary one. libcosim takes the components, connections, parameter values,
    start time and step size from the SSP; the number of steps is the scenario's
    (stop - start) / step. Every real output of every component is recorded at every step; the
    columns are named like our master's ("plant.roll", "controller.tau_x", ...) and there are as
    many rows as steps (row k at t_k, see the module docstring for what a row holds).
    chunk: steps per simulate_until call (memory of libcosim's observer buffers).
    log_level: libcosim's console log level (one of LOG_LEVELS; libcosim's own default is "info").
    Raises LibcosimError when libcosim cannot load the SSP, a step fails, or the SSP's step size is
    not the scenario's.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    if log_level not in LOG_LEVELS:
        raise ValueError(f"log_level {log_level!r}: one of {', '.join(LOG_LEVELS)}")
    log_output_level(CosimLogLevel[log_level.upper()])
    n = int(round((scenario.stop - scenario.start) / scenario.step))
    h_ns = int(round(scenario.step * 1e9))
    t0_ns = int(round(scenario.start * 1e9))
    if not math.isclose(h_ns * 1e-9, scenario.step, rel_tol=1e-12):
        raise ValueError(f"step {scenario.step} s is not a whole number of nanoseconds (libcosim's time unit)")

    with tempfile.TemporaryDirectory(prefix="qc_libcosim_") as tmp:
        if ssp_path is None:
            from .ssp import export_ssp

            ssp_path = export_ssp(scenario, Path(tmp) / f"{scenario.name}.ssp")
        ssp_path = Path(ssp_path)
        if not ssp_path.is_file():
            raise LibcosimError(f"{ssp_path}: no such SSP file")
        try:
            ex = CosimExecution.from_ssp_file(str(ssp_path))
        except AssertionError:
            raise LibcosimError(f"{ssp_path}: libcosim cannot load it: {_last_error()}") from None
        obs = CosimObserver.create_time_series(buffer_size=2 * chunk + 2)
        try:
            ex.add_observer(obs)
            observed = _observe(ex, obs, scenario)
            times, data = _simulate(ex, obs, observed, ssp_path, n, t0_ns, h_ns, chunk)
        finally:
            del ex
            del obs
    return times / 1e9, {col: data[j] for j, (col, _, _) in enumerate(observed)}


def _observe(ex, obs, scenario: Scenario) -> list[tuple[str, int, int]]:
    """Start a time series of every real output of every slave, the scenario's components first:
    (column name, slave index, value reference) of each."""
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType

    infos = {s.name.decode(): s.index for s in ex.slave_infos()}
    order = [c for c in scenario.components if c in infos] + sorted(c for c in infos if c not in scenario.components)
    observed: list[tuple[str, int, int]] = []
    for inst in order:
        idx = infos[inst]
        for v in ex.slave_variables(idx):
            if v.type == CosimVariableType.REAL.value and v.causality == CosimVariableCausality.OUTPUT.value:
                observed.append((f"{inst}.{v.name.decode()}", idx, v.reference))
    for _, idx, vr in observed:
        if not obs.start_time_series(idx, vr, CosimVariableType.REAL):
            raise LibcosimError(f"libcosim cannot observe slave {idx} variable {vr}: {_last_error()}")
    return observed


def _simulate(
    ex, obs, observed: list[tuple[str, int, int]], ssp_path: Path, n: int, t0_ns: int, h_ns: int, chunk: int
) -> tuple[np.ndarray, np.ndarray]:
    """Run n steps, `chunk` at a time, reading every observed series after each chunk: (times [ns], data
    (series x steps)); the time points are checked against the scenario's."""
    data = np.empty((len(observed), n))
    times = np.empty(n, dtype=np.int64)
    get = _lib()["cosim_observer_slave_get_real_samples"]  # our own function object: libcosimpy's keeps its argtypes
    get.restype = ctypes.c_int64
    get.argtypes = [
        ctypes.c_void_p,
        ctypes.c_int,
        ctypes.c_uint32,
        ctypes.c_int64,
        ctypes.c_size_t,
        ctypes.c_void_p,
        ctypes.c_void_p,
        ctypes.c_void_p,
    ]
    obs_ptr = ctypes.cast(obs.ptr(), ctypes.c_void_p)
    steps = np.empty(chunk, dtype=np.int64)
    tpts = np.empty(chunk, dtype=np.int64)
    done = 0
    while done < n:
        end = min(done + chunk, n)
        target = t0_ns + end * h_ns  # after `end` steps in all; rows done..end-1 are then recorded
        if not ex.simulate_until(target):
            raise LibcosimError(
                f"libcosim stopped before t = {target * 1e-9:.6g} s: {_last_error()}", time=ex.status().current_time * 1e-9
            )
        m = end - done
        expected = t0_ns + np.arange(done, end, dtype=np.int64) * h_ns
        for j, (col, idx, vr) in enumerate(observed):
            row = data[j, done:end]
            got = get(obs_ptr, idx, vr, done, m, row.ctypes.data, steps.ctypes.data, tpts.ctypes.data)
            if j == 0 and got > 0 and not np.array_equal(tpts[:got], expected[:got]):
                k = done + int(np.argmax(tpts[:got] != expected[:got]))
                raise LibcosimError(
                    f"{ssp_path}: libcosim's step {k} is at {tpts[k - done] / 1e9:.9g} s, the "
                    f"scenario's at {expected[k - done] / 1e9:.9g} s: the SSP's step size or "
                    "start time is not the scenario's"
                )
            if got != m or steps[0] != done or steps[m - 1] != end - 1:
                raise LibcosimError(
                    f"libcosim observer returned {got} samples of {col} from step {done} (wanted {m}, steps {done}..{end - 1})"
                )
            if j == 0:
                times[done:end] = tpts[:m]
        done = end
    return times, data
