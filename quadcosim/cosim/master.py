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

Multi-rate (docs/design.md section 4): a component with a communication step of its own, m master steps
(ComponentSpec.step), makes its calls (inputs, step over its own step size, outputs) at the steps k with k % m == 0
only and holds its outputs in between; the orderings are otherwise the same. The Python loop runs the calls of phase
k % cycle (the least common multiple of the periods), the compiled one checks each call's period.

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

import fmpy
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference

try:
    from fmpy.fmi2 import calloc, free
except ImportError:  # pragma: no cover - FMPy layout differences
    from fmpy.fmi1 import calloc, free  # type: ignore[no-redef]
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

from ..engine import ENGINES
from ..errors import EngineError, InitializationError, SimulationError
from ..fmus.archive import check_archive
from ..fmus.catalog import ROLE_ORDER
from ..fmus.inspect import check_fmu
from ..lifetime import release_pythonfmu_at_exit
from .sink import Column, Sink


def role_rank(role: str) -> float:
    """The place of a role in the Gauss-Seidel order (ROLE_ORDER, from the registry's roles: plant_models/registry.py); a role
    it does not name steps with the plants."""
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
    """One FMU instance of a run: its name, file, role, parameters and its own communication step (`step`: a whole
    multiple of the master's; None: the master's)."""

    name: str
    fmu: Path
    role: str
    parameters: dict[str, float] = field(default_factory=dict)
    step: float | None = None


MAX_CYCLE = 10_000  # master steps: the least common multiple of the components' periods (the Python loop's phases)


def period(own: float | None, step: float, span: float) -> int:
    """How many master steps of `step` one step of a component of communication step `own` spans (1 for None): a
    ValueError with the reason when `own` is not a whole multiple of `step` or `span` (stop - start) not a whole
    number of its steps."""
    if own is None:
        return 1
    m = round(own / step) if math.isfinite(own) and own > 0 else 0
    if m < 1 or not math.isclose(m * step, own, rel_tol=1e-9, abs_tol=0.0):
        raise ValueError(f"{own!r} s is not a whole multiple of the communication step {step!r} s (1, 2, 3 ... times it)")
    n = round(span / own)
    if not math.isclose(n * own, span, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"{own!r} s: stop - start = {span:g} s is not a whole number of its steps")
    return m


def periods(components: list[ComponentSpec], step: float, span: float) -> dict[str, int]:
    """Every component's period (master steps per step of its own: `period`); a ValueError naming the component whose
    step is wrong, or saying that the periods repeat only after more than MAX_CYCLE master steps."""
    out = {}
    for c in components:
        try:
            out[c.name] = period(c.step, step, span)
        except ValueError as exc:
            raise ValueError(f"{c.name}: step = {exc}") from None
    if math.lcm(*out.values()) > MAX_CYCLE:
        raise ValueError(
            f"the components' steps repeat together only every {math.lcm(*out.values())} communication steps "
            f"(at most {MAX_CYCLE}): choose steps with a smaller common multiple"
        )
    return out


@dataclass(frozen=True)
class Connection:
    src: str  # "instance.variable"
    dst: str


EXTRACT_PREFIX = "quadcosim-fmu-"  # <tmp>/quadcosim-fmu-<pid>-<model>-<random>/: an unpacked FMU of process <pid>
# The binary folders an instance of this platform loads from (FMI 2's name and FMI 3's).
OWN_BINARIES = (f"binaries/{fmpy.platform}/", f"binaries/{fmpy.platform_tuple}/")


def needed_to_run(name: str) -> bool:
    """Whether an FMU's file `name` is one an instance here reads: not its C sources, its documentation or the
    binaries of other platforms (a native FMU's files are two thirds sources; unpacking them cost 20 ms a run)."""
    if name.startswith(("sources/", "documentation/")):
        return False
    return not name.startswith("binaries/") or name.startswith(OWN_BINARIES)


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
    def get(cls, path: Path, resolved: bool = False) -> str:
        """The folder `path` is unpacked into (`resolved`: the path is real already, no symbolic link in it)."""
        key = path if resolved else path.resolve()
        d = cls.dirs.get(key)
        if d is None or not os.path.isdir(d):
            if not cls.cleaned:
                cls.cleaned = True
                clean_stale_extractions()
            d = extract(
                str(key), unzipdir=tempfile.mkdtemp(prefix=f"{EXTRACT_PREFIX}{os.getpid()}-{key.stem}-"), include=needed_to_run
            )
            cls.dirs[key] = d
        return d

    @classmethod
    def cleanup(cls) -> None:
        _Slaves.clear()  # their libraries live in these folders
        for d in cls.dirs.values():
            shutil.rmtree(d, ignore_errors=True)
        cls.dirs.clear()


class _Slaves:
    """FMPy's slave objects of native FMUs, kept loaded between the runs of a process: making one loads the library
    and wraps every FMI function (about 10 ms; a sweep worker's every run needs three). A slave serves one instance at
    a time. Python FMUs are not kept: their library is unloaded after each run, as pythonfmu needs."""

    idle: dict[tuple, list[Any]] = {}
    lock = threading.Lock()

    @classmethod
    def take(cls, key: tuple, make: Callable[[], Any]) -> Any:
        with cls.lock:
            kept = cls.idle.get(key)
            if kept:
                return kept.pop()
        return make()

    @classmethod
    def give(cls, key: tuple, slave: Any) -> None:
        with cls.lock:
            cls.idle.setdefault(key, []).append(slave)

    @classmethod
    def clear(cls) -> None:
        with cls.lock:
            slaves = [s for kept in cls.idle.values() for s in kept]
            cls.idle.clear()
        for slave in slaves:
            slave.freeLibrary()


import atexit  # noqa: E402

atexit.register(ExtractedFmus.cleanup)

_DESCRIPTIONS: dict[tuple[str, int, int], Any] = {}


def model_description(fmu: Path, resolved: bool = False) -> Any:
    """FMPy's ModelDescription of `fmu`, read once per process and file version (path, size, modification time):
    a scenario's checks, every run and every sweep run of a worker share it (it is only read, never changed).
    `resolved`: the path is real already (no symbolic link in it)."""
    path = str(fmu) if resolved else os.path.realpath(fmu)
    st = os.stat(path)
    key = (path, st.st_size, st.st_mtime_ns)
    md = _DESCRIPTIONS.get(key)
    if md is None:
        check_archive(Path(path))  # paths, links and sizes, before FMPy reads any of it
        md = _DESCRIPTIONS[key] = read_model_description(path)
    return md


_DEADLINE = threading.local()


@contextlib.contextmanager
def deadline(seconds: float | None, what: str = "the sweep's timeout") -> Iterator[None]:
    """Runs started by this thread inside the block stop after `seconds` of wall time: the loop checks the clock
    between chunks of steps (a few times a second) and ends with a SimulationError naming the limit (`what`), every
    row so far recorded. A step that never returns never reaches the check: the process that waits for the run's
    child kills it at the limit (quadcosim.sweeps.isolation); this stop comes first when the steps do return, and keeps
    the child and the rows."""
    before = getattr(_DEADLINE, "at", None)
    _DEADLINE.at = None if seconds is None else (time.monotonic() + seconds, seconds, what)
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
        fmu = Path(os.path.realpath(spec.fmu))  # once: each of the three below would resolve it again
        self.md = model_description(fmu, resolved=True)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = log
        check_fmu(fmu, self.md, resolved=True)  # FmuError naming the file before FMPy loads any of it
        unzip = ExtractedFmus.get(fmu, resolved=True)
        self.api = FMI3_API if self.md.fmiVersion.startswith("3") else FMI2_API
        slave_class = FMU3Slave if self.api.version == 3 else FMU2Slave
        model = self.md.coSimulation.modelIdentifier

        def make() -> Any:
            return slave_class(guid=self.md.guid, unzipDirectory=unzip, modelIdentifier=model, instanceName=spec.name)

        self._pool_key = None if self.is_python_fmu else (unzip, model, spec.name, self.api.version, self.md.guid)
        self.slave = make() if self._pool_key is None else _Slaves.take(self._pool_key, make)
        if self.is_python_fmu:
            release_pythonfmu_at_exit(self.slave.dll)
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
        self._released = False

    @property
    def is_python_fmu(self) -> bool:
        """The FMU runs Python code (pythonfmu): its calls need the interpreter, so the compiled engine does not run it."""
        return (self.md.generationTool or "").startswith("PythonFMU")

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

    def failure(self, fname: str, status: int, t: float | None = None, h: float | None = None) -> str:
        """The message of a refused call: the instance, the call and its status, when, and the FMU's last log lines
        (a step is named by both ends, as the FMU's own messages give the time it reached)."""
        if t is None:
            when = ""
        elif h is not None and fname.endswith("DoStep"):
            when = f" in the step from t = {t:.6g} s to {t + h:.6g} s"
        else:
            when = f" at t = {t:.6g} s"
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
        """Terminate and free the instance; unload the library (a Python FMU) or keep it for the next run (_Slaves)."""
        if self._released:
            return
        was = self.instantiated
        self.instantiated, self._released = False, True
        try:
            if was:
                try:
                    self._f[self.api.terminate](self.comp)
                finally:
                    self._f[self.api.free](self.comp)
        finally:
            if self._pool_key is not None:
                _Slaves.give(self._pool_key, self.slave)
            elif was:
                self.slave.freeLibrary()


# (instance, FMI call, status to report, or None for the one returned): whose status a call's failure reports.
Failure = tuple[str, str, int | None]


@dataclass(frozen=True)
class Call:
    """One call of a step, as data. The Python loop calls `fn(*args)`; the compiled engine (quadcosim.engine) makes
    the same call in C from `kind`, the FMI version and the arguments' addresses; the native floor of the benchmark
    reads what it does from `inst`, `vrs` and `columns`.

    kind: "copy" (inputs gathered from the output vector into an input buffer: memcpy or np.take, no status),
    "set" (fmi2SetReal / fmi3SetFloat64 of inputs), "step" (fmi2DoStep / fmi3DoStep), "get" (fmi2GetReal /
    fmi3GetFloat64 of a block of outputs into the output vector). `fail`: whose status is checked (None for a copy)."""

    kind: str
    inst: str
    fn: Callable[..., Any]
    args: tuple
    fail: Failure | None
    version: int = 2
    vrs: tuple[int, ...] = ()  # set, get: the value references
    columns: tuple[int, ...] = ()  # copy: the positions gathered; set: the positions feeding each input; get: written
    dest: int = 0  # copy: the address it writes to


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
        self.in_vrs: tuple[int, ...] = ()  # the value references of its inputs, in the order they are set
        self.in_columns: tuple[int, ...] = ()  # the output-vector position feeding each of them
        self.gather: tuple[Call, ...] = ()  # the copies of its inputs into the set buffer
        self._keep: tuple = ()  # ctypes objects the argument tuples point into
        self.post: tuple[Call, ...] = ()  # the outputs read after its step
        self.direct: tuple[Call, ...] = ()  # a plant's direct-feedthrough outputs, read at the row
        self.hc: ctypes.c_double | None = None  # its own step size, when it steps slower than the master (multi-rate)

    def io_args(self, vrs: Any, n: int, values: Any) -> tuple:
        """The arguments of a get/set call: (c, vr, nvr, values) in FMI 2, plus nValues (= nvr, scalars) in FMI 3."""
        size = ctypes.c_size_t(n)
        return (self.comp, vrs, size, values) if self.api.version == 2 else (self.comp, vrs, size, values, size)

    def set_calls(self) -> list[Call]:
        """Its inputs: gathered into the input buffer (if not read in place), then one fmi2SetReal."""
        if self.set_args is None:
            return []
        fail = (self.name, self.api.set_real, 3)
        setter = Call("set", self.name, self.set, self.set_args, fail, self.api.version, self.in_vrs, self.in_columns)
        return [*self.gather, setter]

    def step_call(self, tc: ctypes.c_double, hc: ctypes.c_double) -> Call:
        """fmi2DoStep/fmi3DoStep(t, h, ...): the time in the shared c_double `tc`, updated once per step; h the
        master's `hc`, or its own step (`self.hc`) when it steps slower."""
        args = (self.comp, tc, hc if self.hc is None else self.hc, *self.step_tail)
        return Call("step", self.name, self.do, args, (self.name, self.api.do_step, None), self.api.version)

    def get_calls(self, which: tuple[Call, ...]) -> list[Call]:
        """fmi2GetReal/fmi3GetFloat64 of the output blocks `which` (self.post or self.direct) into the output vector."""
        return list(which)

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
        self.steps: dict[str, float] = {}  # the own step of each instance slower than the master (multi-rate)
        self.wired: list[_Wired] = []
        self.order: list[_Wired] = []

    def positions(self, names: list[str]) -> list[int]:
        """The positions in the output vector of the columns `names` ("instance.variable"); a ValueError names one
        that is not a Real output of an instance."""
        out = []
        for name in names:
            if name not in self.index:
                raise ValueError(f"record {name!r}: not a Real output of an instance; the outputs: {', '.join(self.index)}")
            out.append(self.index[name])
        return out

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
                w.in_vrs = tuple(inst.inputs[c.dst.split(".", 1)[1]].valueReference for c in conns)
                in_vrs = (fmi2ValueReference * n_in)(*w.in_vrs)
                src = [self.index[c.src] for c in conns]
                w.in_columns = tuple(src)
                runs = _contiguous(src)
                if len(runs) == 1:  # the sources are consecutive outputs: setReal reads them in place
                    w.set_args = w.io_args(in_vrs, n_in, ctypes.c_void_p(base + src[0] * dsize))
                else:
                    in_buf = (fmi2Real * n_in)()
                    w.set_args = w.io_args(in_vrs, n_in, in_buf)
                    if len(runs) <= 4:  # a few blocks: one memcpy each
                        ops, at = [], 0
                        for run in runs:
                            dest = ctypes.addressof(in_buf) + at * dsize
                            args = (
                                ctypes.c_void_p(dest),
                                ctypes.c_void_p(base + run[0] * dsize),
                                ctypes.c_size_t(len(run) * dsize),
                            )
                            ops.append(Call("copy", inst.name, _MEMCPY, args, None, columns=tuple(run), dest=dest))
                            at += len(run)
                        w.gather = tuple(ops)
                    else:
                        view = np.frombuffer(in_buf, dtype=np.float64, count=n_in)
                        take = functools.partial(np.take, self.cur, np.array(src, dtype=np.intp), out=view)
                        w.gather = (Call("copy", inst.name, take, (), None, columns=tuple(src), dest=ctypes.addressof(in_buf)),)
                w._keep = (in_vrs, w.set_args[3])
            direct = inst.direct_outputs() if w.is_plant else set()
            post = [j for j, v in enumerate(inst.outputs) if v.name not in direct or f"{inst.name}.{v.name}" in sources]
            snap = [j for j, v in enumerate(inst.outputs) if v.name in direct]

            def get_calls(positions: list[int], w: _Wired = w, inst: Instance = inst) -> tuple[Call, ...]:
                out = []
                fail = (w.name, w.api.get_real, 3)
                for run in _contiguous(positions):
                    refs = tuple(inst.outputs[j].valueReference for j in run)
                    vrs = (fmi2ValueReference * len(run))(*refs)
                    args = w.io_args(vrs, len(run), ctypes.c_void_p(base + (w.first + run[0]) * dsize))
                    out.append(Call("get", w.name, w.get, args, fail, w.api.version, refs, tuple(w.first + j for j in run)))
                return tuple(out)

            w.post, w.direct = get_calls(post), get_calls(snap)
            for c in get_calls(list(range(len(inst.outputs)))):
                if c.fn(*c.args) > 1:
                    raise self.failure(c.fail, 3, None)
            self.wired.append(w)
        self.order = sorted(self.wired, key=lambda w: role_rank(w.inst.role))

    def failure(self, fail: Failure, status: int, t: float | None, h: float | None = None) -> SimulationError:
        """The error of a refused call: `fail` names the instance and the call (and the status to report, if fixed);
        its time is the communication point t (the last row recorded), its message names the step [t, t + h]."""
        name, call, reported = fail
        h = self.steps.get(name, h) if h is not None else None
        return SimulationError(self.by_name[name].failure(call, status if reported is None else reported, t, h), t, name)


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
    columns: list[Column]  # the recorded columns (every output, or the ones chosen)
    time: np.ndarray | None  # None when streamed only
    data: np.ndarray | None  # rows x columns; None when streamed only
    rows: int  # rows recorded (the steps completed, unless decimated)
    log: list[str]
    error: SimulationError | None = None
    engine: str = "python"  # the loop that ran: "python" (this module) or "compiled" (quadcosim.engine)
    steps: int = 0  # steps completed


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
    """The rows of a run: a preallocated chunk handed to the sink when full, and (keep) the whole record.

    A row is the output vector at the row point of a step, or the positions `cols` of it, for every step k with
    k % every == 0. The loops write the chunk's rows into `time` and `data`; the Python loop writes whole rows of
    every step into `raw_time` and `raw` (the same arrays unless columns are chosen or rows decimated), which
    `select` reduces."""

    def __init__(
        self,
        n: int,
        n_out: int,
        keep: bool,
        chunk: int,
        sink: Sink | None,
        progress: Callable[[int], None] | None,
        cols: list[int] | None = None,
        every: int = 1,
    ) -> None:
        self.chunk = max(1, min(chunk, n))
        self.cols = None if cols is None else np.asarray(cols, dtype=np.int64)
        self.every = every
        n_rec = n_out if cols is None else len(cols)
        self.time = np.empty(self.chunk)
        self.data = np.empty((self.chunk, n_rec))
        whole = cols is None and every == 1
        self.raw_time = self.time if whole else np.empty(self.chunk)
        self.raw = self.data if whole else np.empty((self.chunk, n_out))
        total = -(-n // every)  # the rows of steps 0 .. n - 1
        self.keep_time = np.empty(total) if keep else None
        self.keep_data = np.empty((total, n_rec)) if keep else None
        self.rows = 0
        self.sink = sink
        self.progress = progress

    def select(self, k0: int, fill: int) -> int:
        """Reduce the whole rows of steps k0 .. k0 + fill - 1 in `raw` to the recorded rows in `data`; their number."""
        if self.raw is self.data:
            return fill
        first = -k0 % self.every
        picked = np.arange(first, fill, self.every)
        self.time[: len(picked)] = self.raw_time[picked]
        block = self.raw[picked]
        self.data[: len(picked)] = block if self.cols is None else block[:, self.cols]
        return len(picked)

    def flush(self, fill: int, steps: int) -> None:
        """The first `fill` rows of the chunk are the next rows of the record; `steps` steps are complete."""
        if fill > 0:
            end = self.rows + fill
            if self.keep_time is not None:
                self.keep_time[self.rows : end] = self.time[:fill]
                self.keep_data[self.rows : end] = self.data[:fill]
            if self.sink is not None:  # a view of the chunk's buffer: a sink that keeps rows copies them (Sink.write)
                self.sink.write(self.time[:fill], self.data[:fill])
            self.rows = end
        if self.progress is not None:
            self.progress(steps)

    def written(self, end: int, steps: int) -> None:
        """Rows self.rows .. end - 1 are in the kept record already (the compiled loop writes them there): hand them to
        the sink; `steps` steps are complete."""
        if end > self.rows and self.sink is not None:
            self.sink.write(self.keep_time[self.rows : end], self.keep_data[self.rows : end])
        self.rows = max(self.rows, end)
        if self.progress is not None:
            self.progress(steps)

    def kept(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        if self.keep_time is None:
            return None, None
        return self.keep_time[: self.rows], self.keep_data[: self.rows]


class Master:
    """Builds instances and connections once; `run()` runs the fixed-step loop.

    engine: "python" runs the loop below; "compiled" runs the same calls in C (quadcosim.engine, built with the C
    compiler on first use); "auto" (default) the compiled loop when no FMU is a Python FMU (pythonfmu) and a C
    compiler is there, else the Python loop. Both compute the same values bit for bit and stop with the same
    errors."""

    def __init__(
        self,
        components: list[ComponentSpec],
        connections: list[Connection],
        *,
        step: float,
        start: float = 0.0,
        stop: float,
        algorithm: str = "gauss-seidel",
        engine: str = "auto",
    ) -> None:
        if algorithm not in ORDERINGS:
            raise ValueError(f"algorithm {algorithm!r}: must be one of {ALGORITHMS}")
        if engine not in ENGINES:
            raise ValueError(f"engine {engine!r}: must be one of {', '.join(ENGINES)}")
        self.components = components
        self.connections = connections
        self.step = step
        self.start = start
        self.stop = stop
        self.algorithm = algorithm
        self.engine = engine
        self.n_steps = int(round((stop - start) / step))
        if not math.isclose(self.n_steps * step, stop - start, rel_tol=1e-9, abs_tol=1e-12):
            raise ValueError(f"stop - start = {stop - start} s is not a whole number of steps of {step} s")
        self.periods = periods(components, step, stop - start)  # master steps per step of each component
        self.cycle = math.lcm(*self.periods.values())  # after this many master steps the pattern repeats
        self._cancel = threading.Event()
        self._active: Any = None  # the compiled loop while it runs (cancel() stops it at once)

    def cancel(self) -> None:
        """Stop a run of this master (from any thread) before its next step, as Ctrl-C does (KeyboardInterrupt)."""
        self._cancel.set()
        loop = self._active
        if loop is not None:
            loop.cancel()

    def run(
        self,
        sink: Sink | None = None,
        keep: bool = True,
        chunk: int = 8192,
        progress: Callable[[int], None] | None = None,
        record: list[str] | None = None,
        every: int = 1,
    ) -> RunResult:
        """Run the loop. Rows go to `sink` chunk by chunk and, if `keep`, into the returned arrays: every output of
        every instance, or the columns named in `record` ("instance.variable", in that order), for every step k
        with k % every == 0."""
        if every < 1 or int(every) != every:
            raise ValueError(f"every = {every!r}: must be a whole number >= 1")
        log: list[str] = []
        insts: list[Instance] = []
        self._cancel.clear()
        # Ctrl-C would otherwise land inside an FMU's Python code, which pythonfmu turns into fmi2Fatal:
        # note it here and stop between steps instead.
        self._interrupted: list[int] = []
        # SIGTERM and SIGHUP likewise: the same clean stop as Ctrl-C (the FMUs freed, their unpacked folders removed).
        previous: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                # (Left alone where it is ignored, as SIGINT for a background job.)
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    previous[signum] = signal.signal(signum, lambda signum, frame: self._interrupted.append(signum))
        try:
            for spec in self.components:
                insts.append(Instance(spec, log))
            engine = self._engine(insts)
            return self._run(insts, log, sink, keep, chunk, progress, engine, record, int(every))
        finally:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            for inst in insts:
                try:
                    inst.free()
                except Exception:  # pragma: no cover - freeing after a fatal FMU error
                    pass

    def _engine(self, insts: list[Instance]) -> str:
        """The loop this run takes ("python" or "compiled"); the compiled one is built here on first use."""
        if self.engine == "python":
            return "python"
        from ..engine import compiled

        python = [i for i in insts if i.is_python_fmu]
        if self.engine == "auto":
            return "compiled" if not python and compiled.available() else "python"
        if python:
            raise EngineError(
                f'engine = "compiled": {python[0].name} ({python[0].spec.fmu}) is a Python FMU (pythonfmu); the compiled '
                'engine runs native FMUs only: use engine = "python" or "auto", or the native FMUs (fmus = "native-fmi2")'
            )
        compiled.load()  # raises EngineError, with what to do, when it cannot be built
        return "compiled"

    def _run(
        self,
        insts: list[Instance],
        log: list[str],
        sink: Sink | None,
        keep: bool,
        chunk: int,
        progress: Callable[[int], None] | None,
        engine: str,
        record: list[str] | None,
        every: int,
    ) -> RunResult:
        wiring = Wiring(insts, self.connections)
        cols = None if record is None else wiring.positions(record)
        columns = wiring.columns if cols is None else [wiring.columns[i] for i in cols]
        if sink is not None:
            sink.set_columns(columns)
        before, after, tc = self._prepare(insts, wiring)
        rec = _Record(self.n_steps, len(wiring.columns), keep, chunk, sink, progress, cols, every)
        loop = self._compiled_loop if engine == "compiled" else self._loop
        steps, error = loop(wiring, before, after, tc, rec)
        return RunResult(columns, *rec.kept(), rec.rows, log, error, engine, steps)

    def _prepare(self, insts: list[Instance], wiring: Wiring) -> tuple[list[Call], list[Call], ctypes.c_double]:
        """Instantiate and initialize every instance with its parameters, wire them, and arrange the calls of a step
        (the ordering): the calls before the row, those after it, and the step's time they read."""
        for inst in insts:
            try:
                inst.instantiate(self.start, self.stop)
            except SimulationError as exc:
                given = ", ".join(f"{k} = {v!r}" for k, v in inst.spec.parameters.items()) or "none"
                raise InitializationError(
                    f"{exc}; {inst.name} refused its parameters at initialization (given: {given})", self.start, inst.name
                ) from None
        wiring.connect()
        for w, spec in zip(wiring.wired, self.components, strict=True):
            if self.periods[w.name] > 1:  # its doStep takes its own step, as the scenario gives it
                w.hc = ctypes.c_double(float(spec.step))  # type: ignore[arg-type]
                wiring.steps[w.name] = w.hc.value
        # fmi2DoStep without argtypes: the time goes in one shared c_double, updated once per step.
        tc, hc = ctypes.c_double(self.start), ctypes.c_double(self.step)
        before, after = ORDERINGS[self.algorithm](wiring.order, tc, hc)
        return before, after, tc

    @contextlib.contextmanager
    def program(self) -> Iterator[tuple[Wiring, list[Call], list[Call], ctypes.c_double]]:
        """The run's instances initialized and wired, and its calls (before the row, after it, the time they read),
        without running them: for tools that time or translate the calls (quadcosim.perf). Freed at the end. A
        multi-rate run (a component with a step of its own) is refused: these tools run every call at every step."""
        if self.cycle > 1:
            slow = next(c.name for c in self.components if self.periods[c.name] > 1)
            raise ValueError(f"{slow} steps every {self.periods[slow]} communication steps: this tool runs single-rate loops")
        log: list[str] = []
        insts: list[Instance] = []
        try:
            for spec in self.components:
                insts.append(Instance(spec, log))
            wiring = Wiring(insts, self.connections)
            yield (wiring, *self._prepare(insts, wiring))
        finally:
            for inst in insts:
                inst.free()

    def _stop_check(self, k: int) -> None:
        """Between chunks: Ctrl-C, SIGTERM or cancel() stops the run (KeyboardInterrupt); so does the deadline of
        `deadline()` (a SimulationError at the time of step k, every row before it recorded)."""
        if self._interrupted or self._cancel.is_set():
            raise KeyboardInterrupt
        limit = getattr(_DEADLINE, "at", None)
        if limit is not None and time.monotonic() > limit[0] and k < self.n_steps:
            raise SimulationError(
                f"the run exceeded {limit[2]} of {limit[1]:g} s and was stopped", self.start + k * self.step, None
            )

    def _loop(
        self, wiring: Wiring, before: list[Call], after: list[Call], tc: ctypes.c_double, record: _Record
    ) -> tuple[int, SimulationError | None]:
        """The fixed-step loop: the calls before the row, the row, the calls after it, for every step; returns the
        number of steps completed and the error that stopped the run, if any. This is the numeric hot loop (720 000
        FMI calls in the paper's 80 s): everything it touches is a local, every call's arguments are built once
        beforehand, and no helper function is called per step."""
        cur, buf_t, buf, chunk = wiring.cur, record.raw_time, record.raw, record.chunk
        n, h, t0 = self.n_steps, self.step, self.start
        interrupted = self._interrupted
        phases, cycle = self._phases(before, after), self.cycle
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
                    calls_before, calls_after = phases[k % cycle]
                    for fn, args, fail in calls_before:
                        status = fn(*args)
                        if fail is not None and status > 1:
                            raise wiring.failure(fail, status, t, h)
                    buf_t[k - k0] = t
                    buf[k - k0] = cur
                    for fn, args, fail in calls_after:
                        status = fn(*args)
                        if fail is not None and status > 1:
                            raise wiring.failure(fail, status, t, h)
                    if interrupted:
                        raise KeyboardInterrupt
                record.flush(record.select(k0, k1 - k0), k1)
                k0 = k = k1  # every row so far is recorded
                self._stop_check(k0)
            k = n
        except SimulationError as exc:
            error = exc
            # Rows k0..k-1 of this chunk are complete; row k (the failing step) is dropped.
            record.flush(record.select(k0, k - k0), k)
        finally:
            if gc_was_on:
                gc.enable()
        return k, error

    def _phases(self, before: list[Call], after: list[Call]) -> list[tuple[list[tuple], list[tuple]]]:
        """The calls of step k, for k % self.cycle = 0, 1, ...: those of the instances whose period divides it (every
        call at every step in a single-rate run), as (function, arguments, failure)."""
        per = self.periods

        def at(calls: list[Call], p: int) -> list[tuple]:
            return [(c.fn, c.args, c.fail) for c in calls if p % per[c.inst] == 0]

        return [(at(before, p), at(after, p)) for p in range(self.cycle)]

    def _compiled_loop(
        self, wiring: Wiring, before: list[Call], after: list[Call], tc: ctypes.c_double, record: _Record
    ) -> tuple[int, SimulationError | None]:
        """The same loop in C (quadcosim.engine): the same calls in the same order, chunk by chunk into the same
        record (straight into the kept rows when the record is kept: no copy); between two returns of the C loop (at
        least every YIELD_S seconds) the same checks as above."""
        from ..engine import compiled

        calls = before + after
        in_place = record.keep_data is not None
        rec_t, rec = (record.keep_time, record.keep_data) if in_place else (record.time, record.data)
        loop = compiled.Loop(
            [_engine_op(c, self.periods[c.inst]) for c in calls],
            len(before),
            wiring.cur,
            self.start,
            self.step,
            record.cols,
            record.every,
            rec_t,
            rec,
        )

        def deliver(rows: int, steps: int) -> None:
            record.written(rows, steps) if in_place else record.flush(rows, steps)

        n, chunk = self.n_steps, record.chunk
        k = k0 = rows = 0
        error: SimulationError | None = None
        self._active = loop
        if self._cancel.is_set():
            loop.cancel()
        try:
            while k0 < n:
                k1 = min(k0 + chunk, n)
                rows = record.rows if in_place else 0
                while k < k1:
                    k, rows, failed, status = loop.run(k, k1, rows, YIELD_S)
                    if failed is not None:
                        t = self.start + k * self.step
                        deliver(rows, k)
                        return k, wiring.failure(calls[failed].fail, status, t, self.step)
                    if k < k1:
                        self._stop_check(k)
                deliver(rows, k1)
                k0, rows = k1, record.rows if in_place else 0  # delivered: a stop below hands on nothing twice
                self._stop_check(k0)
        except SimulationError as exc:  # the deadline: every row so far is recorded
            error = exc
            deliver(rows, k)
        finally:
            self._active = None
        return k, error


YIELD_S = 0.05  # the compiled loop hands back to Python at least this often (Ctrl-C, deadline, cancel)


def _engine_op(call: Call, every: int = 1) -> Any:
    """The compiled engine's form of one call: its kind, function and arguments as addresses; made at the steps k
    with k % every == 0 only (its instance's period), a step of a slower instance with its own step size."""
    from ..engine import compiled

    if call.kind == "copy":
        op = compiled.copy_op(call.dest, call.columns)
    else:
        comp = call.args[0].value
        fn = ctypes.cast(call.fn, ctypes.c_void_p).value
        if call.kind == "step":
            op = compiled.step_op(call.version, fn, comp, call.args[2].value if every > 1 else 0.0)
        else:
            values = call.args[3]
            address = values.value if isinstance(values, ctypes.c_void_p) else ctypes.addressof(values)
            op = compiled.io_op(call.kind, call.version, fn, comp, ctypes.addressof(call.args[1]), address, len(call.vrs))
    op[0].period = every
    return op
