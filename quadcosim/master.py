"""Fixed-step co-simulation master over FMPy's FMU2Slave: Gauss-Seidel and Jacobi orderings.

Orderings (DESIGN section 4):

- Gauss-Seidel: controller(s), then plant(s), then reference(s); each FMU steps on the newest outputs
  of the others. The controller sees Theta_k and Theta_d(t_k) and publishes tau_k, which the plant
  holds over [t_k, t_k + h]: no delay in the loop. (The reference steps last because its outputs after
  fmi2DoStep(t_k, h) are Theta_d(t_k + h).)
- Jacobi: every FMU steps on the outputs of the previous exchange, as in OSP libcosim: the plant
  applies tau_{k-1} over [t_k, t_k + h], one step of delay in the loop.

Row k of the record is taken after the inputs of step k are set and before the plant steps: plant
states at t_k, the reference at t_k, the torque the plant holds over [t_k, t_k + h] and the plant's
G1_true for it. (In Jacobi the controller's diagnostics in row k are those it computed at t_{k-1}.)

The hot loop calls the FMI functions through ctypes directly with pre-built argument arrays; every
FMU writes its outputs straight into one numpy vector, from which inputs are gathered with np.take
and rows are copied into a preallocated chunk that is handed to a sink (memory stays flat).
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference

try:
    from fmpy.fmi2 import calloc, free
except ImportError:  # pragma: no cover - FMPy layout differences
    from fmpy.fmi1 import calloc, free  # type: ignore[no-redef]
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

ROLE_ORDER = {"controller": 0, "plant": 1, "reference": 2}
ALGORITHMS = ("gauss-seidel", "jacobi")
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


class SimulationError(RuntimeError):
    """A co-simulation stopped: an FMU refused a call; the message names it, the call, the time and its log."""

    def __init__(self, message: str, time: float | None = None, instance: str | None = None) -> None:
        super().__init__(message)
        self.time = time
        self.instance = instance


@dataclass
class ComponentSpec:
    name: str
    fmu: Path
    role: str
    parameters: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    src: str  # "instance.variable"
    dst: str


@dataclass
class Column:
    name: str  # "instance.variable"
    unit: str
    instance: str
    variable: str


class _Extracted:
    """Unzip each FMU once per process (shared by its instances); removed at exit."""

    dirs: dict[Path, str] = {}

    @classmethod
    def get(cls, path: Path) -> str:
        key = path.resolve()
        d = cls.dirs.get(key)
        if d is None or not os.path.isdir(d):
            d = extract(str(key), unzipdir=tempfile.mkdtemp(prefix=f"qc_{key.stem}_"))
            cls.dirs[key] = d
        return d

    @classmethod
    def cleanup(cls) -> None:
        for d in cls.dirs.values():
            shutil.rmtree(d, ignore_errors=True)
        cls.dirs.clear()


import atexit  # noqa: E402

atexit.register(_Extracted.cleanup)


class Instance:
    """One FMU instance with its raw FMI functions and pre-built argument arrays."""

    def __init__(self, spec: ComponentSpec, log: list[str]) -> None:
        self.spec = spec
        self.name = spec.name
        self.role = spec.role
        self.md = read_model_description(str(spec.fmu))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = log
        unzip = _Extracted.get(spec.fmu)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=spec.name)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy.logging.addLoggerProxy: it keeps one global Python logger, so every instance's messages
        # would reach the last instance registered. pythonfmu passes plain messages (no printf arguments).
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.inputs = {v.name: v for v in self.md.modelVariables if v.causality == "input"}
        f = self.slave._functions
        self._do_step = None
        self._f = f
        self.instantiated = False

    def _logger(self, env, instance_name, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        who = instance_name.decode("utf-8", "replace") if instance_name else self.name
        if text.startswith(who + ": "):  # our FMUs already name the instance
            text = text[len(who) + 2:]
        self.log.append(f"[{STATUS[status] if 0 <= status < len(STATUS) else status}] {who}: {text}")

    def call(self, fname: str, *args) -> int:
        status = self._f[fname](*args)
        if status > 1:
            raise SimulationError(self.failure(fname, status), instance=self.name)
        return status

    def failure(self, fname: str, status: int, t: float | None = None) -> str:
        when = f" at t = {t:.6g} s" if t is not None else ""
        msgs = [m for m in self.log if f"] {self.name}:" in m]
        detail = ("; FMU log: " + " | ".join(msgs[-3:])) if msgs else ""
        return f"{self.name} ({self.md.modelName}): {fname} returned {STATUS[status] if status < len(STATUS) else status}{when}{detail}"

    def instantiate(self, t0: float, t_end: float) -> None:
        s = self.slave
        s.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.instantiated = True
        comp = s.component
        self.comp = comp
        self.call("fmi2SetupExperiment", comp, 0, 0.0, t0, 1, t_end)
        self.call("fmi2EnterInitializationMode", comp)
        for name, value in self.spec.parameters.items():
            v = self.vars[name]
            vr = (fmi2ValueReference * 1)(v.valueReference)
            if v.type == "Real":
                self.call("fmi2SetReal", comp, vr, 1, (fmi2Real * 1)(float(value)))
            elif v.type == "Integer":
                self.call("fmi2SetInteger", comp, vr, 1, (ctypes.c_int * 1)(int(value)))
            elif v.type == "Boolean":
                self.call("fmi2SetBoolean", comp, vr, 1, (ctypes.c_int * 1)(int(bool(value))))
        self.call("fmi2ExitInitializationMode", comp)

    def free(self) -> None:
        if self.instantiated:
            try:
                self._f["fmi2Terminate"](self.comp)
            finally:
                self._f["fmi2FreeInstance"](self.comp)
                self.slave.freeLibrary()
            self.instantiated = False


@dataclass
class RunResult:
    columns: list[Column]
    time: np.ndarray | None  # None when streamed only
    data: np.ndarray | None  # rows x columns; None when streamed only
    rows: int
    log: list[str]
    error: SimulationError | None = None


Sink = Callable[[np.ndarray, np.ndarray], None]  # (time chunk, data chunk)


class Master:
    """Builds instances and connections once; `run()` runs the fixed-step loop."""

    def __init__(self, components: list[ComponentSpec], connections: list[Connection], *, step: float,
                 start: float = 0.0, stop: float, algorithm: str = "gauss-seidel") -> None:
        if algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm {algorithm!r}: must be one of {ALGORITHMS}")
        self.components = components
        self.connections = connections
        self.step = step
        self.start = start
        self.stop = stop
        self.algorithm = algorithm
        self.n_steps = int(round((stop - start) / step))
        if not math.isclose(self.n_steps * step, stop - start, rel_tol=1e-9, abs_tol=1e-12):
            raise ValueError(f"stop - start = {stop - start} s is not a whole number of steps of {step} s")

    def run(self, sink: Sink | None = None, keep: bool = True, chunk: int = 8192,
            progress: Callable[[int], None] | None = None) -> RunResult:
        """Run the loop. Rows go to `sink` chunk by chunk and, if `keep`, into the returned arrays."""
        log: list[str] = []
        insts: list[Instance] = []
        # Ctrl-C would otherwise land inside an FMU's Python code, which pythonfmu turns into fmi2Fatal:
        # note it here and stop between steps instead.
        self._interrupted: list[int] = []
        previous = None
        if threading.current_thread() is threading.main_thread():
            previous = signal.signal(signal.SIGINT, lambda signum, frame: self._interrupted.append(signum))
        try:
            for spec in self.components:
                insts.append(Instance(spec, log))
            return self._run(insts, log, sink, keep, chunk, progress)
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
            for inst in insts:
                try:
                    inst.free()
                except Exception:  # pragma: no cover - freeing after a fatal FMU error
                    pass

    def _run(self, insts: list[Instance], log: list[str], sink: Sink | None, keep: bool, chunk: int,
             progress: Callable[[int], None] | None) -> RunResult:
        by_name = {i.name: i for i in insts}
        # Output vector: every Real output of every instance, instance by instance.
        columns: list[Column] = []
        offsets: dict[str, int] = {}
        for inst in insts:
            offsets[inst.name] = len(columns)
            for v in inst.outputs:
                columns.append(Column(f"{inst.name}.{v.name}", v.unit or (v.declaredType.unit if v.declaredType else "") or "",
                                      inst.name, v.name))
        index = {c.name: i for i, c in enumerate(columns)}
        if sink is not None and hasattr(sink, "set_columns"):
            sink.set_columns(columns)
        n_out = len(columns)
        cur = np.zeros(n_out)
        base = cur.ctypes.data
        dsize = ctypes.sizeof(ctypes.c_double)

        # Per instance: getReal of all its outputs straight into `cur`; gather + setReal of its inputs.
        plan = []
        for inst in insts:
            vrs = (fmi2ValueReference * len(inst.outputs))(*[v.valueReference for v in inst.outputs])
            out_ptr = ctypes.cast(base + offsets[inst.name] * dsize, ctypes.POINTER(fmi2Real))
            conns = [c for c in self.connections if c.dst.split(".", 1)[0] == inst.name]
            src_idx, dst_vrs = [], []
            for c in conns:
                if c.src not in index:
                    raise ValueError(f"connection {c.src} -> {c.dst}: {c.src} is not an output")
                dvar = c.dst.split(".", 1)[1]
                if dvar not in inst.inputs:
                    raise ValueError(f"connection {c.src} -> {c.dst}: {dvar} is not an input of {inst.name}")
                src_idx.append(index[c.src])
                dst_vrs.append(inst.inputs[dvar].valueReference)
            n_in = len(dst_vrs)
            in_buf = (fmi2Real * max(n_in, 1))()
            in_view = np.frombuffer(in_buf, dtype=np.float64, count=max(n_in, 1))[:n_in]
            plan.append({
                "inst": inst,
                "out_vrs": vrs, "n_outs": len(inst.outputs), "out_ptr": out_ptr,
                "src_idx": np.array(src_idx, dtype=np.intp), "in_vrs": (fmi2ValueReference * max(n_in, 1))(*dst_vrs),
                "n_in": n_in, "in_buf": in_buf, "in_view": in_view,
            })
        for c in self.connections:
            if c.dst.split(".", 1)[0] not in by_name:
                raise ValueError(f"connection {c.src} -> {c.dst}: no component {c.dst.split('.', 1)[0]!r}")

        for inst in insts:
            inst.instantiate(self.start, self.stop)
        for p in plan:
            p["inst"].call("fmi2GetReal", p["inst"].comp, p["out_vrs"], p["n_outs"], p["out_ptr"])

        order = sorted(plan, key=lambda p: ROLE_ORDER.get(p["inst"].role, 1))
        n = self.n_steps
        h = self.step
        t0 = self.start
        keep_time = np.empty(n) if keep else None
        keep_data = np.empty((n, n_out)) if keep else None
        buf_t = np.empty(chunk)
        buf = np.empty((chunk, n_out))
        fill = 0
        error: SimulationError | None = None
        gs = self.algorithm == "gauss-seidel"
        # Snapshot point in Gauss-Seidel: right before the first plant steps.
        snap_at = next((j for j, p in enumerate(order) if p["inst"].role == "plant"), len(order))
        take = np.take
        steps = [(p["inst"], p["inst"]._f["fmi2DoStep"], p["inst"]._f["fmi2GetReal"], p["inst"]._f["fmi2SetReal"],
                  p["inst"].comp, p["out_vrs"], p["n_outs"], p["out_ptr"], p["src_idx"], p["in_vrs"], p["n_in"],
                  p["in_buf"], p["in_view"], p["inst"].role == "plant") for p in order]
        direct = [s for s in steps if s[13]]  # plants: re-read outputs (G1_true depends on tau)
        every = max(1, n // 200)
        interrupted = self._interrupted
        k = 0
        try:
            for k in range(n):
                t = t0 + k * h
                if gs:
                    for j, (inst, do_step, get_real, set_real, comp, ovrs, nout, optr, sidx, ivrs, nin, ibuf, iview,
                            is_plant) in enumerate(steps):
                        if j == snap_at:
                            # Every plant takes its torque now (controllers have stepped), then the snapshot.
                            for d in direct:
                                if d[10]:
                                    take(cur, d[8], out=d[12])
                                    if d[3](d[4], d[9], d[10], d[11]) > 1:
                                        raise SimulationError(d[0].failure("fmi2SetReal", 3, t), t, d[0].name)
                            for d in direct:
                                d[2](d[4], d[5], d[6], d[7])
                            buf_t[fill] = t
                            buf[fill] = cur
                        elif nin and not is_plant:
                            take(cur, sidx, out=iview)
                            if set_real(comp, ivrs, nin, ibuf) > 1:
                                raise SimulationError(inst.failure("fmi2SetReal", 3, t), t, inst.name)
                        st = do_step(comp, t, h, 1)
                        if st > 1:
                            raise SimulationError(inst.failure("fmi2DoStep", st, t), t, inst.name)
                        if get_real(comp, ovrs, nout, optr) > 1:
                            raise SimulationError(inst.failure("fmi2GetReal", 3, t), t, inst.name)
                    if snap_at == len(steps):
                        buf_t[fill] = t
                        buf[fill] = cur
                else:
                    for inst, do_step, get_real, set_real, comp, ovrs, nout, optr, sidx, ivrs, nin, ibuf, iview, \
                            is_plant in steps:
                        if nin:
                            take(cur, sidx, out=iview)
                            if set_real(comp, ivrs, nin, ibuf) > 1:
                                raise SimulationError(inst.failure("fmi2SetReal", 3, t), t, inst.name)
                    for d in direct:
                        d[2](d[4], d[5], d[6], d[7])
                    buf_t[fill] = t
                    buf[fill] = cur
                    for inst, do_step, get_real, set_real, comp, ovrs, nout, optr, sidx, ivrs, nin, ibuf, iview, \
                            is_plant in steps:
                        st = do_step(comp, t, h, 1)
                        if st > 1:
                            raise SimulationError(inst.failure("fmi2DoStep", st, t), t, inst.name)
                    for inst, do_step, get_real, set_real, comp, ovrs, nout, optr, sidx, ivrs, nin, ibuf, iview, \
                            is_plant in steps:
                        get_real(comp, ovrs, nout, optr)
                fill += 1
                if interrupted:
                    raise KeyboardInterrupt
                if fill == chunk:
                    self._flush(buf_t, buf, fill, k + 1, keep_time, keep_data, sink)
                    fill = 0
                if progress is not None and (k + 1) % every == 0:
                    progress(k + 1)
            k = n
        except SimulationError as exc:
            error = exc
            # The row of the failed step was filled before the failing call only in part: drop it.
            fill = fill
        rows = k if error is None else k
        if error is not None:
            # Rows 0..k-1 are complete; row k (the failing step) is dropped.
            self._flush(buf_t, buf, fill, k, keep_time, keep_data, sink)
        elif fill:
            self._flush(buf_t, buf, fill, n, keep_time, keep_data, sink)
        if progress is not None:
            progress(rows)
        return RunResult(columns, keep_time[:rows] if keep else None, keep_data[:rows] if keep else None,
                         rows, log, error)

    @staticmethod
    def _flush(buf_t, buf, fill, end, keep_time, keep_data, sink) -> None:
        if fill <= 0:
            return
        if keep_time is not None:
            keep_time[end - fill:end] = buf_t[:fill]
            keep_data[end - fill:end] = buf[:fill]
        if sink is not None:
            sink(buf_t[:fill].copy(), buf[:fill].copy())
