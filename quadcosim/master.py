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

The hot loop calls the FMI functions through ctypes directly with pre-built argument objects; every
FMU writes its outputs straight into one numpy vector; an FMU whose inputs are consecutive outputs
there reads them in place, the others get them copied block by block (memcpy) into their input
buffer. Rows are copied into a preallocated chunk that is handed to a sink (memory stays flat).
"""

from __future__ import annotations

import ctypes
import functools
import gc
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

from .errors import SimulationError

ROLE_ORDER = {"controller": 0, "plant": 1, "reference": 2}
ALGORITHMS = ("gauss-seidel", "jacobi")
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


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

    def direct_outputs(self) -> set[str]:
        """Names of the Real outputs that depend directly on an input (ModelStructure; unknown counts as direct)."""
        if not self.inputs:
            return set()
        deps = {u.variable.name: u.dependencies for u in self.md.outputs}
        return {v.name for v in self.outputs if deps.get(v.name) is None or len(deps[v.name]) > 0}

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
        code = STATUS[status] if status < len(STATUS) else status
        return f"{self.name} ({self.md.modelName}): {fname} returned {code}{when}{detail}"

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


class _Wired:
    """One instance in the loop: raw FMI functions and every argument of its calls, built once.

    The functions are fresh ctypes function objects on the FMU's library, without argtypes, called with
    ctypes objects only (pointers, sizes, the step's c_double times), which ctypes passes as they are."""

    def __init__(self, inst: Instance, first: int) -> None:
        self.inst = inst
        self.name = inst.name
        self.is_plant = inst.role == "plant"
        self.first = first  # index of its first output in the output vector
        # PyDLL: the GIL stays held across the call; pythonfmu's wrapper takes it again right away, so
        # releasing it in between (CDLL) only costs two lock round trips per call.
        lib = ctypes.PyDLL(inst.slave.dll._name, handle=inst.slave.dll._handle)
        self.do, self.get, self.set = lib.fmi2DoStep, lib.fmi2GetReal, lib.fmi2SetReal
        for f in (self.do, self.get, self.set):
            f.restype = ctypes.c_int
        self.comp = ctypes.c_void_p(inst.comp)
        self.set_args: tuple | None = None
        self.gather: tuple[tuple[Callable, tuple], ...] = ()  # (function, arguments): inputs into the set buffer
        self._keep: tuple = ()  # ctypes objects the argument tuples point into
        self.post: tuple[tuple, ...] = ()
        self.direct: tuple[tuple, ...] = ()

    def call_args(self, set_inputs: bool = True) -> tuple:
        return (self.name, self.set, self.set_args if set_inputs else None, self.gather, self.do, self.comp,
                self.get, self.post)


class Wiring:
    """The output vector (every Real output of every instance, instance by instance: the record's columns)
    and, per instance, the getReal calls that fill it and the gather + setReal of its inputs.

    A plant's outputs with direct feedthrough (ModelStructure dependencies on an input, or unknown) are
    read at the snapshot, after its inputs are set; after its fmi2DoStep only the other outputs are read,
    plus any direct one another FMU is connected to. The rest read every output after their step."""

    def __init__(self, insts: list[Instance], connections: list[Connection]) -> None:
        self.insts = insts
        self.by_name = {i.name: i for i in insts}
        self.connections = connections
        columns: list[Column] = []
        offsets: dict[str, int] = {}
        for inst in insts:
            offsets[inst.name] = len(columns)
            for v in inst.outputs:
                columns.append(Column(f"{inst.name}.{v.name}", v.unit or (v.declaredType.unit if v.declaredType else "") or "",
                                      inst.name, v.name))
        self.columns = columns
        self.offsets = offsets
        self.index = {c.name: i for i, c in enumerate(columns)}
        for c in connections:
            if c.dst.split(".", 1)[0] not in self.by_name:
                raise ValueError(f"connection {c.src} -> {c.dst}: no component {c.dst.split('.', 1)[0]!r}")
            if c.src not in self.index:
                raise ValueError(f"connection {c.src} -> {c.dst}: {c.src} is not an output")
            inst = self.by_name[c.dst.split(".", 1)[0]]
            if c.dst.split(".", 1)[1] not in inst.inputs:
                raise ValueError(f"connection {c.src} -> {c.dst}: {c.dst.split('.', 1)[1]} is not an input of {inst.name}")
        self.cur = np.zeros(len(columns))
        self.wired: list[_Wired] = []
        self.order: list[_Wired] = []

    def connect(self) -> None:
        """Build every call's arguments (after instantiation) and read the initial outputs."""
        base = self.cur.ctypes.data
        dsize = ctypes.sizeof(ctypes.c_double)
        sources = {c.src for c in self.connections}
        for inst in self.insts:
            w = _Wired(inst, self.offsets[inst.name])
            conns = [c for c in self.connections if c.dst.split(".", 1)[0] == inst.name]
            if conns:
                n_in = len(conns)
                in_vrs = (fmi2ValueReference * n_in)(*[inst.inputs[c.dst.split(".", 1)[1]].valueReference for c in conns])
                src = [self.index[c.src] for c in conns]
                runs = _contiguous(src)
                if len(runs) == 1:  # the sources are consecutive outputs: setReal reads them in place
                    w.set_args = (w.comp, in_vrs, ctypes.c_size_t(n_in), ctypes.c_void_p(base + src[0] * dsize))
                else:
                    in_buf = (fmi2Real * n_in)()
                    w.set_args = (w.comp, in_vrs, ctypes.c_size_t(n_in), in_buf)
                    if len(runs) <= 4:  # a few blocks: one memcpy each
                        ops, at = [], 0
                        for run in runs:
                            ops.append((_MEMCPY, (ctypes.c_void_p(ctypes.addressof(in_buf) + at * dsize),
                                                  ctypes.c_void_p(base + run[0] * dsize), ctypes.c_size_t(len(run) * dsize))))
                            at += len(run)
                        w.gather = tuple(ops)
                    else:
                        view = np.frombuffer(in_buf, dtype=np.float64, count=n_in)
                        w.gather = ((functools.partial(np.take, self.cur, np.array(src, dtype=np.intp), out=view), ()),)
                w._keep = (in_vrs, w.set_args[3])
            direct = inst.direct_outputs() if w.is_plant else set()
            post = [j for j, v in enumerate(inst.outputs)
                    if v.name not in direct or f"{inst.name}.{v.name}" in sources]
            snap = [j for j, v in enumerate(inst.outputs) if v.name in direct]

            def get_calls(positions: list[int], w: _Wired = w, inst: Instance = inst) -> tuple[tuple, ...]:
                out = []
                for run in _contiguous(positions):
                    vrs = (fmi2ValueReference * len(run))(*[inst.outputs[j].valueReference for j in run])
                    ptr = ctypes.c_void_p(base + (w.first + run[0]) * dsize)
                    out.append((w.comp, vrs, ctypes.c_size_t(len(run)), ptr))
                return tuple(out)

            w.post, w.direct = get_calls(post), get_calls(snap)
            every = get_calls(list(range(len(inst.outputs))))
            for a in every:
                if w.get(*a) > 1:
                    raise self.failure(w.name, "fmi2GetReal", 3, None)
            self.wired.append(w)
        self.order = sorted(self.wired, key=lambda w: ROLE_ORDER.get(w.inst.role, 1))

    def failure(self, name: str, call: str, status: int, t: float | None) -> SimulationError:
        return SimulationError(self.by_name[name].failure(call, status, t), t, name)


_MEMCPY = ctypes.CDLL(None).memcpy
_MEMCPY.restype = None


def _contiguous(positions: list[int]) -> list[list[int]]:
    """[0, 1, 2, 5, 6] -> [[0, 1, 2], [5, 6]]"""
    out: list[list[int]] = []
    for j in positions:
        if out and out[-1][-1] == j - 1:
            out[-1].append(j)
        else:
            out.append([j])
    return out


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
        # (Left alone where SIGINT is ignored, as for a background job.)
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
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
        wiring = Wiring(insts, self.connections)
        columns = wiring.columns
        if sink is not None and hasattr(sink, "set_columns"):
            sink.set_columns(columns)
        for inst in insts:
            inst.instantiate(self.start, self.stop)
        wiring.connect()
        cur = wiring.cur
        n_out = len(columns)
        n = self.n_steps
        h = self.step
        t0 = self.start
        keep_time = np.empty(n) if keep else None
        keep_data = np.empty((n, n_out)) if keep else None
        chunk = max(1, min(chunk, n))
        buf_t = np.empty(chunk)
        buf = np.empty((chunk, n_out))
        error: SimulationError | None = None
        interrupted = self._interrupted
        order = wiring.order
        plants = [w for w in order if w.is_plant]
        # Gauss-Seidel: the FMUs before the first plant step on their inputs; then every plant takes its
        # inputs and its direct-feedthrough outputs are read: the row is taken; then the plants and the
        # rest step (the rest on inputs set right before their own step).
        snap_at = next((j for j, w in enumerate(order) if w.is_plant), len(order))
        before = [w.call_args() for w in order[:snap_at]]
        after = [w.call_args(set_inputs=not w.is_plant) for w in order[snap_at:]]
        take_in = [w.call_args() for w in plants]
        direct = [(w.name, w.get, a) for w in plants for a in w.direct]
        everyone = [w.call_args() for w in order]
        gs = self.algorithm == "gauss-seidel"
        # fmi2DoStep without argtypes: the time goes in one shared c_double, updated once per step.
        tc, hc = ctypes.c_double(t0), ctypes.c_double(h)
        # No cyclic garbage collection in the loop: a step allocates only acyclic objects (lists, floats),
        # which reference counting frees, while the collector's periodic full passes over every object of
        # the process cost about a tenth of the loop (measured).
        gc_was_on = gc.isenabled()
        gc.disable()
        k = k0 = 0
        try:
            while k0 < n:
                k1 = min(k0 + chunk, n)
                for k in range(k0, k1):
                    t = t0 + k * h
                    tc.value = t
                    if gs:
                        for name, set_real, args, gather, do_step, comp, get_real, post in before:
                            if args is not None:
                                for fn, a in gather:
                                    fn(*a)
                                if set_real(*args) > 1:
                                    raise wiring.failure(name, "fmi2SetReal", 3, t)
                            st = do_step(comp, tc, hc, 1)
                            if st > 1:
                                raise wiring.failure(name, "fmi2DoStep", st, t)
                            for a in post:
                                if get_real(*a) > 1:
                                    raise wiring.failure(name, "fmi2GetReal", 3, t)
                        for name, set_real, args, gather, _, _, _, _ in take_in:
                            if args is not None:
                                for fn, a in gather:
                                    fn(*a)
                                if set_real(*args) > 1:
                                    raise wiring.failure(name, "fmi2SetReal", 3, t)
                        for name, get_real, a in direct:
                            if get_real(*a) > 1:
                                raise wiring.failure(name, "fmi2GetReal", 3, t)
                        buf_t[k - k0] = t
                        buf[k - k0] = cur
                        for name, set_real, args, gather, do_step, comp, get_real, post in after:
                            if args is not None:
                                for fn, a in gather:
                                    fn(*a)
                                if set_real(*args) > 1:
                                    raise wiring.failure(name, "fmi2SetReal", 3, t)
                            st = do_step(comp, tc, hc, 1)
                            if st > 1:
                                raise wiring.failure(name, "fmi2DoStep", st, t)
                            for a in post:
                                if get_real(*a) > 1:
                                    raise wiring.failure(name, "fmi2GetReal", 3, t)
                    else:
                        for name, set_real, args, gather, _, _, _, _ in everyone:
                            if args is not None:
                                for fn, a in gather:
                                    fn(*a)
                                if set_real(*args) > 1:
                                    raise wiring.failure(name, "fmi2SetReal", 3, t)
                        for name, get_real, a in direct:
                            if get_real(*a) > 1:
                                raise wiring.failure(name, "fmi2GetReal", 3, t)
                        buf_t[k - k0] = t
                        buf[k - k0] = cur
                        for name, _, _, _, do_step, comp, _, _ in everyone:
                            st = do_step(comp, tc, hc, 1)
                            if st > 1:
                                raise wiring.failure(name, "fmi2DoStep", st, t)
                        for name, _, _, _, _, _, get_real, post in everyone:
                            for a in post:
                                if get_real(*a) > 1:
                                    raise wiring.failure(name, "fmi2GetReal", 3, t)
                    if interrupted:
                        raise KeyboardInterrupt
                self._flush(buf_t, buf, k1 - k0, k1, keep_time, keep_data, sink)
                k0 = k1
                if progress is not None:
                    progress(k1)
            k = n
        except SimulationError as exc:
            error = exc
            # Rows k0..k-1 of this chunk are complete; row k (the failing step) is dropped.
            self._flush(buf_t, buf, k - k0, k, keep_time, keep_data, sink)
            if progress is not None:
                progress(k)
        finally:
            if gc_was_on:
                gc.enable()
        rows = k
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
