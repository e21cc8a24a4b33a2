"""Fixed-step co-simulation master over FMI 2.0 and FMI 3.0 Co-Simulation FMUs: Gauss-Seidel and Jacobi orderings.

Orderings (docs/design.md section 4):

- Gauss-Seidel: sensor(s), controller(s), actuator(s), then plant(s), then reference(s); each FMU steps on
  the newest outputs of the others. The controller sees Theta_k (through the sensor, which samples it at
  t_k) and Theta_d(t_k) and publishes tau_k; the actuator turns it into the applied torque of t_k, which the
  plant holds over [t_k, t_k + h]: no delay in the loop, and a sensor and an actuator at their defaults
  change no bit. (The reference steps last because its outputs after fmi2DoStep(t_k, h) are Theta_d(t_k + h).)
- Jacobi: every FMU steps on the outputs of the previous exchange, as in OSP libcosim: the plant
  applies tau_{k-1} over [t_k, t_k + h], one step of delay in the loop; a sensor adds one more (the
  controller sees Theta_{k-1}) and an actuator one more (the plant applies tau_{k-2}).

Row k of the record is taken after the inputs of step k are set and before the plant steps: plant
states at t_k, the reference at t_k, the torque the plant holds over [t_k, t_k + h] and the plant's
G1_true for it. (In Jacobi the controller's diagnostics in row k are those it computed at t_{k-1}.)

The hot loop calls the FMI functions through ctypes directly with pre-built argument objects; every
FMU writes its outputs straight into one numpy vector; an FMU whose inputs are consecutive outputs
there reads them in place, the others get them copied block by block (memcpy) into their input
buffer. Rows are copied into a preallocated chunk that is handed to a sink (memory stays flat).

FMI 2.0 and FMI 3.0 FMUs (the version is read from each modelDescription.xml; one scenario may mix them) go
through the same loop: only the functions and the argument tuples differ (`_Api`): fmi2SetReal/GetReal(c, vr, n,
values) and fmi2DoStep(c, t, h, 1) against fmi3SetFloat64/GetFloat64(c, vr, n, values, nValues) and
fmi3DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint, &eventHandlingNeeded, &terminateSimulation, &earlyReturn,
&lastSuccessfulTime), whose out-arguments point into buffers of the instance built once.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import gc
import math
import os
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference

try:
    from fmpy.fmi2 import calloc, free
except ImportError:  # pragma: no cover - FMPy layout differences
    from fmpy.fmi1 import calloc, free  # type: ignore[no-redef]
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

from ..errors import InitializationError, SimulationError
from ..fmus.inspect import check_fmu
from .sink import Column, Sink

ROLE_ORDER = {"sensor": 0, "controller": 1, "actuator": 2, "plant": 3, "reference": 4}


def role_rank(role: str) -> int:
    """The place of a role in the Gauss-Seidel order (ROLE_ORDER); a role it does not name steps with the plants."""
    return ROLE_ORDER.get(role, ROLE_ORDER["plant"])


STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
REAL_TYPES = ("Real", "Float64")  # FMI 2 and FMI 3 names of the double-precision variables the master exchanges


@dataclass(frozen=True)
class _Api:
    """The names of one FMI version's functions the loop calls."""

    version: int
    set_real: str
    get_real: str
    do_step: str
    terminate: str
    free: str


FMI2_API = _Api(2, "fmi2SetReal", "fmi2GetReal", "fmi2DoStep", "fmi2Terminate", "fmi2FreeInstance")
FMI3_API = _Api(3, "fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep", "fmi3Terminate", "fmi3FreeInstance")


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


EXTRACT_PREFIX = "quadcosim-fmu-"  # <tmp>/quadcosim-fmu-<pid>-<model>-<random>/: an unpacked FMU of process <pid>


def clean_stale_extractions(tmp: str | None = None) -> list[str]:
    """Remove the unpacked FMU folders of processes that are gone (a SIGKILL leaves them); returns what went."""
    tmp = tmp or tempfile.gettempdir()
    gone = []
    try:
        names = os.listdir(tmp)
    except OSError:
        return gone
    for name in names:
        if not name.startswith(EXTRACT_PREFIX):
            continue
        pid = name[len(EXTRACT_PREFIX) :].partition("-")[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
            continue
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        shutil.rmtree(os.path.join(tmp, name), ignore_errors=True)
        gone.append(name)
    return gone


class ExtractedFmus:
    """Unzip each FMU once per process (shared by its instances), under EXTRACT_PREFIX and this pid; removed at exit
    (and after SIGTERM, which the master and the command line turn into a clean stop). The first extraction of a
    process removes those of dead processes."""

    dirs: dict[Path, str] = {}
    cleaned = False

    @classmethod
    def get(cls, path: Path) -> str:
        key = path.resolve()
        d = cls.dirs.get(key)
        if d is None or not os.path.isdir(d):
            if not cls.cleaned:
                cls.cleaned = True
                clean_stale_extractions()
            d = extract(str(key), unzipdir=tempfile.mkdtemp(prefix=f"{EXTRACT_PREFIX}{os.getpid()}-{key.stem}-"))
            cls.dirs[key] = d
        return d

    @classmethod
    def cleanup(cls) -> None:
        for d in cls.dirs.values():
            shutil.rmtree(d, ignore_errors=True)
        cls.dirs.clear()


import atexit  # noqa: E402

atexit.register(ExtractedFmus.cleanup)

_DEADLINE = threading.local()


@contextlib.contextmanager
def deadline(seconds: float | None) -> Iterator[None]:
    """Runs started by this thread inside the block stop after `seconds` of wall time: the loop checks the clock
    between chunks of steps (a few times a second) and ends with a SimulationError naming the limit. For runs
    in process (sweeps over native FMUs), where no child process can be killed at a timeout."""
    before = getattr(_DEADLINE, "at", None)
    _DEADLINE.at = None if seconds is None else (time.monotonic() + seconds, seconds)
    try:
        yield
    finally:
        _DEADLINE.at = before


class Instance:
    """One FMU instance with its raw FMI functions and pre-built argument arrays."""

    def __init__(self, spec: ComponentSpec, log: list[str]) -> None:
        self.spec = spec
        self.name = spec.name
        self.role = spec.role
        self.md = read_model_description(str(spec.fmu))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = log
        check_fmu(spec.fmu, self.md)  # FmuError naming the file before FMPy loads any of it
        unzip = ExtractedFmus.get(spec.fmu)
        self.api = FMI3_API if self.md.fmiVersion.startswith("3") else FMI2_API
        slave_class = FMU3Slave if self.api.version == 3 else FMU2Slave
        self.slave = slave_class(
            guid=self.md.guid, unzipDirectory=unzip, modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=spec.name
        )
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy.logging.addLoggerProxy: it keeps one global Python logger, so every instance's messages
        # would reach the last instance registered. pythonfmu passes plain messages (no printf arguments).
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output" and v.type in REAL_TYPES]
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
            text = text[len(who) + 2 :]
        self.log.append(f"[{STATUS[status] if 0 <= status < len(STATUS) else status}] {who}: {text}")

    def _logger3(self, env, status, category, message) -> None:
        """fmi3LogMessageCallback: no instance name (this instance's is used)."""
        self._logger(env, None, status, category, message)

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
        if self.api.version == 3:
            return self._instantiate3(t0, t_end)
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

    def _instantiate3(self, t0: float, t_end: float) -> None:
        """fmi3InstantiateCoSimulation (no event mode, no early return), initialization with the parameters."""
        s = self.slave
        try:
            s.instantiate(loggingOn=True, logMessage=self._logger3)
        except Exception:  # FMPy: "Failed to instantiate FMU" (the reason is in the FMU's log)
            raise SimulationError(self.failure("fmi3InstantiateCoSimulation", 3), instance=self.name) from None
        self.instantiated = True
        comp = s.component
        self.comp = comp
        self.call("fmi3EnterInitializationMode", comp, fmi3Boolean(False), 0.0, t0, fmi3Boolean(True), t_end)
        for name, value in self.spec.parameters.items():
            v = self.vars[name]
            vr = (fmi2ValueReference * 1)(v.valueReference)
            if v.type == "Float64":
                self.call("fmi3SetFloat64", comp, vr, 1, (fmi3Float64 * 1)(float(value)), 1)
            elif v.type == "Int32":
                self.call("fmi3SetInt32", comp, vr, 1, (ctypes.c_int32 * 1)(int(value)), 1)
            elif v.type == "Boolean":
                self.call("fmi3SetBoolean", comp, vr, 1, (fmi3Boolean * 1)(bool(value)), 1)
        self.call("fmi3ExitInitializationMode", comp)

    def free(self) -> None:
        if self.instantiated:
            try:
                self._f[self.api.terminate](self.comp)
            finally:
                self._f[self.api.free](self.comp)
                self.slave.freeLibrary()
            self.instantiated = False


# One call of the loop: (function, arguments, failure). `failure` = (instance, FMI call, status to report, or None
# for the one returned) for a call whose status is checked; None for a gather (memcpy, np.take), which has none.
Failure = tuple[str, str, int | None]
Call = tuple[Callable[..., Any], tuple, Failure | None]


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
        # (A native FMU does not need the GIL; PyDLL still saves the two lock round trips of a CDLL call.)
        lib = ctypes.PyDLL(inst.slave.dll._name, handle=inst.slave.dll._handle)
        api = self.api = inst.api
        self.do, self.get, self.set = getattr(lib, api.do_step), getattr(lib, api.get_real), getattr(lib, api.set_real)
        for f in (self.do, self.get, self.set):
            f.restype = ctypes.c_int
        self.comp = ctypes.c_void_p(inst.comp)
        if api.version == 3:
            # noSetFMUStatePriorToCurrentPoint = true (the master never goes back), then the four out-arguments:
            # eventHandlingNeeded, terminateSimulation, earlyReturn (false: not allowed), lastSuccessfulTime.
            self.flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
            self.step_tail: tuple = (fmi3Boolean(True), *(ctypes.pointer(f) for f in self.flags))
        else:
            self.step_tail = (1,)  # noSetFMUStatePriorToCurrentPoint = fmi2True
        self.set_args: tuple | None = None
        self.gather: tuple[tuple[Callable, tuple], ...] = ()  # (function, arguments): inputs into the set buffer
        self._keep: tuple = ()  # ctypes objects the argument tuples point into
        self.post: tuple[tuple, ...] = ()
        self.direct: tuple[tuple, ...] = ()

    def io_args(self, vrs: Any, n: int, values: Any) -> tuple:
        """The arguments of a get/set call: (c, vr, nvr, values) in FMI 2, plus nValues (= nvr, scalars) in FMI 3."""
        size = ctypes.c_size_t(n)
        return (self.comp, vrs, size, values) if self.api.version == 2 else (self.comp, vrs, size, values, size)

    def set_calls(self) -> list[Call]:
        """Its inputs: gathered into the input buffer (if not read in place), then one fmi2SetReal."""
        if self.set_args is None:
            return []
        return [*((fn, args, None) for fn, args in self.gather), (self.set, self.set_args, (self.name, self.api.set_real, 3))]

    def step_call(self, tc: ctypes.c_double, hc: ctypes.c_double) -> Call:
        """fmi2DoStep/fmi3DoStep(t, h, ...): the time in the shared c_double `tc`, updated once per step."""
        return (self.do, (self.comp, tc, hc, *self.step_tail), (self.name, self.api.do_step, None))

    def get_calls(self, which: tuple[tuple, ...]) -> list[Call]:
        """fmi2GetReal/fmi3GetFloat64 of the output blocks `which` (self.post or self.direct) into the output vector."""
        return [(self.get, args, (self.name, self.api.get_real, 3)) for args in which]

    def exchange(self, tc: ctypes.c_double, hc: ctypes.c_double, set_inputs: bool = True) -> list[Call]:
        """Its inputs (unless already set), its step, then its outputs."""
        return [*(self.set_calls() if set_inputs else ()), self.step_call(tc, hc), *self.get_calls(self.post)]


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
                columns.append(
                    Column(
                        f"{inst.name}.{v.name}",
                        v.unit or (v.declaredType.unit if v.declaredType else "") or "",
                        inst.name,
                        v.name,
                    )
                )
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
                    w.set_args = w.io_args(in_vrs, n_in, ctypes.c_void_p(base + src[0] * dsize))
                else:
                    in_buf = (fmi2Real * n_in)()
                    w.set_args = w.io_args(in_vrs, n_in, in_buf)
                    if len(runs) <= 4:  # a few blocks: one memcpy each
                        ops, at = [], 0
                        for run in runs:
                            ops.append(
                                (
                                    _MEMCPY,
                                    (
                                        ctypes.c_void_p(ctypes.addressof(in_buf) + at * dsize),
                                        ctypes.c_void_p(base + run[0] * dsize),
                                        ctypes.c_size_t(len(run) * dsize),
                                    ),
                                )
                            )
                            at += len(run)
                        w.gather = tuple(ops)
                    else:
                        view = np.frombuffer(in_buf, dtype=np.float64, count=n_in)
                        w.gather = ((functools.partial(np.take, self.cur, np.array(src, dtype=np.intp), out=view), ()),)
                w._keep = (in_vrs, w.set_args[3])
            direct = inst.direct_outputs() if w.is_plant else set()
            post = [j for j, v in enumerate(inst.outputs) if v.name not in direct or f"{inst.name}.{v.name}" in sources]
            snap = [j for j, v in enumerate(inst.outputs) if v.name in direct]

            def get_calls(positions: list[int], w: _Wired = w, inst: Instance = inst) -> tuple[tuple, ...]:
                out = []
                for run in _contiguous(positions):
                    vrs = (fmi2ValueReference * len(run))(*[inst.outputs[j].valueReference for j in run])
                    ptr = ctypes.c_void_p(base + (w.first + run[0]) * dsize)
                    out.append(w.io_args(vrs, len(run), ptr))
                return tuple(out)

            w.post, w.direct = get_calls(post), get_calls(snap)
            every = get_calls(list(range(len(inst.outputs))))
            for a in every:
                if w.get(*a) > 1:
                    raise self.failure((w.name, w.api.get_real, 3), 3, None)
            self.wired.append(w)
        self.order = sorted(self.wired, key=lambda w: role_rank(w.inst.role))

    def failure(self, fail: Failure, status: int, t: float | None) -> SimulationError:
        """The error of a refused call: `fail` names the instance and the call (and the status to report, if fixed)."""
        name, call, reported = fail
        return SimulationError(self.by_name[name].failure(call, status if reported is None else reported, t), t, name)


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


# -- the orderings: which calls come before the row of step k is taken, and which after --------------------------


def gauss_seidel(order: list[_Wired], tc: ctypes.c_double, hc: ctypes.c_double) -> tuple[list[Call], list[Call]]:
    """Each FMU steps on the newest outputs of the others, in role order. The FMUs before the first plant
    (the controllers) step on their inputs; then every plant takes its inputs and its direct-feedthrough
    outputs are read: the row is taken; then the plants and the rest step (the rest on inputs set right
    before their own step)."""
    snap = next((j for j, w in enumerate(order) if w.is_plant), len(order))
    plants = [w for w in order if w.is_plant]
    before = [c for w in order[:snap] for c in w.exchange(tc, hc)]
    before += [c for w in plants for c in w.set_calls()] + [c for w in plants for c in w.get_calls(w.direct)]
    after = [c for w in order[snap:] for c in w.exchange(tc, hc, set_inputs=not w.is_plant)]
    return before, after


def jacobi(order: list[_Wired], tc: ctypes.c_double, hc: ctypes.c_double) -> tuple[list[Call], list[Call]]:
    """Every FMU steps on the outputs of the previous exchange: all inputs are set and the plants'
    direct-feedthrough outputs read, the row is taken, then every FMU steps and every output is read."""
    plants = [w for w in order if w.is_plant]
    before = [c for w in order for c in w.set_calls()] + [c for w in plants for c in w.get_calls(w.direct)]
    after = [w.step_call(tc, hc) for w in order] + [c for w in order for c in w.get_calls(w.post)]
    return before, after


ORDERINGS: dict[str, Callable[[list[_Wired], ctypes.c_double, ctypes.c_double], tuple[list[Call], list[Call]]]] = {
    "gauss-seidel": gauss_seidel,
    "jacobi": jacobi,
}
ALGORITHMS = tuple(ORDERINGS)


class _Record:
    """The rows of a run: a preallocated chunk handed to the sink when full, and (keep) the whole record."""

    def __init__(
        self, n: int, n_out: int, keep: bool, chunk: int, sink: Sink | None, progress: Callable[[int], None] | None
    ) -> None:
        self.chunk = max(1, min(chunk, n))
        self.time = np.empty(self.chunk)
        self.data = np.empty((self.chunk, n_out))
        self.keep_time = np.empty(n) if keep else None
        self.keep_data = np.empty((n, n_out)) if keep else None
        self.sink = sink
        self.progress = progress

    def flush(self, fill: int, end: int) -> None:
        """The first `fill` rows of the chunk are rows end - fill .. end - 1 of the record."""
        if fill > 0:
            if self.keep_time is not None:
                self.keep_time[end - fill : end] = self.time[:fill]
                self.keep_data[end - fill : end] = self.data[:fill]
            if self.sink is not None:
                self.sink.write(self.time[:fill].copy(), self.data[:fill].copy())
        if self.progress is not None:
            self.progress(end)

    def kept(self, rows: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        if self.keep_time is None:
            return None, None
        return self.keep_time[:rows], self.keep_data[:rows]


class Master:
    """Builds instances and connections once; `run()` runs the fixed-step loop."""

    def __init__(
        self,
        components: list[ComponentSpec],
        connections: list[Connection],
        *,
        step: float,
        start: float = 0.0,
        stop: float,
        algorithm: str = "gauss-seidel",
    ) -> None:
        if algorithm not in ORDERINGS:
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

    def run(
        self, sink: Sink | None = None, keep: bool = True, chunk: int = 8192, progress: Callable[[int], None] | None = None
    ) -> RunResult:
        """Run the loop. Rows go to `sink` chunk by chunk and, if `keep`, into the returned arrays."""
        log: list[str] = []
        insts: list[Instance] = []
        # Ctrl-C would otherwise land inside an FMU's Python code, which pythonfmu turns into fmi2Fatal:
        # note it here and stop between steps instead.
        self._interrupted: list[int] = []
        # SIGTERM likewise: the same clean stop as Ctrl-C (the FMUs freed, their unpacked folders removed).
        previous: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                # (Left alone where it is ignored, as SIGINT for a background job.)
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    previous[signum] = signal.signal(signum, lambda signum, frame: self._interrupted.append(signum))
        try:
            for spec in self.components:
                insts.append(Instance(spec, log))
            return self._run(insts, log, sink, keep, chunk, progress)
        finally:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            for inst in insts:
                try:
                    inst.free()
                except Exception:  # pragma: no cover - freeing after a fatal FMU error
                    pass

    def _run(
        self,
        insts: list[Instance],
        log: list[str],
        sink: Sink | None,
        keep: bool,
        chunk: int,
        progress: Callable[[int], None] | None,
    ) -> RunResult:
        wiring = Wiring(insts, self.connections)
        if sink is not None:
            sink.set_columns(wiring.columns)
        for inst in insts:
            try:
                inst.instantiate(self.start, self.stop)
            except SimulationError as exc:
                given = ", ".join(f"{k} = {v!r}" for k, v in inst.spec.parameters.items()) or "none"
                raise InitializationError(
                    f"{exc}; {inst.name} refused its parameters at initialization (given: {given})", self.start, inst.name
                ) from None
        wiring.connect()
        # fmi2DoStep without argtypes: the time goes in one shared c_double, updated once per step.
        tc, hc = ctypes.c_double(self.start), ctypes.c_double(self.step)
        before, after = ORDERINGS[self.algorithm](wiring.order, tc, hc)
        record = _Record(self.n_steps, len(wiring.columns), keep, chunk, sink, progress)
        rows, error = self._loop(wiring, before, after, tc, record)
        return RunResult(wiring.columns, *record.kept(rows), rows, log, error)

    def _loop(
        self, wiring: Wiring, before: list[Call], after: list[Call], tc: ctypes.c_double, record: _Record
    ) -> tuple[int, SimulationError | None]:
        """The fixed-step loop: the calls before the row, the row, the calls after it, for every step; returns the
        number of rows recorded and the error that stopped the run, if any. This is the numeric hot loop (240 000
        FMI calls in the paper's 80 s): everything it touches is a local, every call's arguments are built once
        beforehand, and no helper function is called per step."""
        cur, buf_t, buf, chunk = wiring.cur, record.time, record.data, record.chunk
        n, h, t0 = self.n_steps, self.step, self.start
        interrupted = self._interrupted
        limit = getattr(_DEADLINE, "at", None)
        error: SimulationError | None = None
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
                    for fn, args, fail in before:
                        status = fn(*args)
                        if fail is not None and status > 1:
                            raise wiring.failure(fail, status, t)
                    buf_t[k - k0] = t
                    buf[k - k0] = cur
                    for fn, args, fail in after:
                        status = fn(*args)
                        if fail is not None and status > 1:
                            raise wiring.failure(fail, status, t)
                    if interrupted:
                        raise KeyboardInterrupt
                record.flush(k1 - k0, k1)
                k0 = k1
                if limit is not None and time.monotonic() > limit[0] and k0 < n:
                    k = k0  # every row so far is recorded
                    raise SimulationError(
                        f"the run exceeded the sweep's timeout of {limit[1]:g} s and was stopped", t0 + k0 * h, None
                    )
            k = n
        except SimulationError as exc:
            error = exc
            # Rows k0..k-1 of this chunk are complete; row k (the failing step) is dropped.
            record.flush(k - k0, k)
        finally:
            if gc_was_on:
                gc.enable()
        return k, error
