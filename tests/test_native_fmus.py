"""Native FMUs (C, FMI 2.0 and FMI 3.0 Co-Simulation): built from the Python FMUs, validated, described like
them, computing the same doubles, refusing misuse with fmiXError and the Python FMU's messages, with FMU state,
reset, many instances per process, source compilation by FMPy and a plain C host (integration tier)."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import fmpy
import fmpy.validation  # (a submodule: `import fmpy` alone does not load it)
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

from fmu_src.control.backstepping import APPLIED_TORQUE_INPUTS
from quadcosim.fmus.native import (
    CFLAGS,
    WARNINGS,
    NativeBuildError,
    build_native,
    check_binary,
    check_elf,
    cross_platforms,
    expected_exports,
    fmi_headers_dir,
    native_models,
    zig_cc,
)
from tests.fmi_helpers import named_times

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parent.parent
MODELS = native_models()
CONTROLLERS = [m for m in MODELS if m.endswith("Controller")]
VERSIONS = (2, 3)
H = 1e-3


def native(native_dir: Path, version: int, model: str) -> Path:
    return native_dir / f"fmi{version}" / f"{model}.fmu"


class Instance:
    """One FMU instance (FMI 2 or 3) driven through FMPy; every log line kept as (status, category, instance, text)."""

    def __init__(
        self,
        fmu: Path,
        name: str = "inst",
        params: dict | None = None,
        start: float = 0.0,
        init: bool = True,
        logger: bool = True,
        logging_on: bool = False,
    ) -> None:
        self.md = read_model_description(str(fmu))
        self.version = int(self.md.fmiVersion[0])
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.type = {v.name: v.type for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        self.unzip = extract(str(fmu))
        self.log: list[tuple[int, str, str, str]] = []
        ident = self.md.coSimulation.modelIdentifier
        if self.version == 2:
            self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip, modelIdentifier=ident, instanceName=name)
            self._cb = fmi2CallbackFunctions()
            if logger:
                # (pythonfmu passes category NULL: kept as None, which the native FMUs never do)
                self._cb.logger = fmi2CallbackLoggerTYPE(
                    lambda env, inst, status, cat, msg: self.log.append(
                        (status, cat and cat.decode(), inst and inst.decode(), msg.decode())
                    )
                )
            else:
                self._cb.logger = fmi2CallbackLoggerTYPE()
            self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.slave.instantiate(callbacks=self._cb, loggingOn=logging_on)
        else:
            self.slave = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzip, modelIdentifier=ident, instanceName=name)
            if logger:
                self.slave.instantiate(
                    loggingOn=logging_on,
                    logMessage=lambda env, status, cat, msg: self.log.append((status, cat and cat.decode(), name, msg.decode())),
                )
            else:
                self._instantiate3_without_logger(name, logging_on)
        if init:
            self.initialize(start, params)

    def _instantiate3_without_logger(self, name: str, logging_on: bool) -> None:
        """fmi3InstantiateCoSimulation with a NULL logMessage (FMPy always passes one)."""
        from fmpy.fmi3 import fmi3Boolean, fmi3IntermediateUpdateCallback, fmi3ValueReference

        s = self.slave
        s.logMessage, s.intermediateUpdate = fmi3LogMessageCallback(), fmi3IntermediateUpdateCallback()
        s.component = s.fmi3InstantiateCoSimulation(
            name.encode(),
            self.md.guid.encode(),
            b"",
            fmi3Boolean(False),
            fmi3Boolean(logging_on),
            fmi3Boolean(False),
            fmi3Boolean(False),
            (fmi3ValueReference * 0)(),
            0,
            None,
            s.logMessage,
            s.intermediateUpdate,
        )
        assert s.component, "fmi3InstantiateCoSimulation returned NULL"

    def initialize(self, start: float = 0.0, params: dict | None = None) -> None:
        if self.version == 2:
            self.slave.setupExperiment(startTime=start)
            self.slave.enterInitializationMode()
        else:
            self.slave.enterInitializationMode(startTime=start)
        for k, v in (params or {}).items():
            assert self.set(k, v) == 0, self.log
        assert self.call("exitInitializationMode") == 0, self.log

    def call(self, method: str, *args) -> int:
        """Status of one FMPy call (0 OK .. 4 Fatal) instead of an exception."""
        try:
            getattr(self.slave, method)(*args)
        except FMICallException as exc:
            return exc.status
        return 0

    def _real(self) -> tuple[str, str]:
        return ("getReal", "setReal") if self.version == 2 else ("getFloat64", "setFloat64")

    def _int(self) -> tuple[str, str]:
        return ("getInteger", "setInteger") if self.version == 2 else ("getInt32", "setInt32")

    def set(self, name: str, value: float) -> int:
        integer = self.type[name] in ("Integer", "Int32")
        return self.call((self._int() if integer else self._real())[1], [self.vr[name]], [int(value) if integer else value])

    def set_many(self, names: list[str], values: list[float]) -> int:
        return self.call(self._real()[1], [self.vr[n] for n in names], list(values))

    def get(self, *names: str) -> list[float]:
        return list(getattr(self.slave, self._real()[0])([self.vr[n] for n in names]))

    def get_status(self, method_kind: str, vrs: list[int]) -> int:
        return self.call(self._real()[0] if method_kind == "real" else self._int()[0], vrs)

    def step(self, t: float, h: float = H) -> int:
        return self.call("doStep", t, h)

    def errors(self) -> list[str]:
        """The error-level log texts (each naming the time; fmi_helpers.named_times), without the line pythonfmu's C
        wrapper adds after a Python exception."""
        fatal = "Fatal py exception encountered"
        return named_times([text for status, _, _, text in self.log if status >= 3 and not text.startswith(fatal)])

    def free(self) -> None:
        self.call("terminate")
        self.slave.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


def drive(inst: Instance, steps: int, k0: int = 0) -> np.ndarray:
    """Step with synthetic inputs (small sinusoids, one per input) and record every output after each step."""
    rows = []
    for k in range(k0, k0 + steps):
        if inst.inputs:
            u = [0.05 * math.sin(0.01 * k + j) for j in range(len(inst.inputs))]
            assert inst.set_many(inst.inputs, u) == 0, inst.errors()
        assert inst.step(k * H) == 0, inst.errors()
        rows.append(inst.get(*inst.outputs))
    return np.array(rows)


# -- build, validation, model descriptions ---------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model", MODELS)
def test_native_fmu_validates_and_exports_only_fmi(native_dir, model, version):
    """fmpy validate finds 0 problems; the binary exports exactly the standard's functions and needs only libc and libm."""
    fmu = native(native_dir, version, model)
    assert fmpy.validation.validate_fmu(str(fmu)) == []
    unzip = Path(extract(str(fmu)))
    plat = "linux64" if version == 2 else "x86_64-linux"
    so = unzip / "binaries" / plat / f"{model}.so"
    check_elf(so, version, model)
    md = read_model_description(str(fmu))
    assert md.coSimulation.needsExecutionTool is False
    names = set(zipfile.ZipFile(fmu).namelist())
    assert "documentation/index.html" in names
    if version == 2:
        assert md.buildConfigurations[0].sourceFileSets[0].sourceFiles, "no <SourceFiles>"
    else:
        assert "sources/buildDescription.xml" in names
    shutil.rmtree(unzip)


def test_exports_follow_the_headers():
    """The expected exports are every function of fmi2Functions.h (44) and fmi3Functions.h (75)."""
    assert len(expected_exports(2)) == 44 and "fmi2DoStep" in expected_exports(2)
    assert len(expected_exports(3)) == 75 and "fmi3DoStep" in expected_exports(3)


def _signature(md, version: int) -> dict:
    """What must agree between the Python and native model descriptions, by variable name."""
    out = {}
    for v in md.modelVariables:
        if v.causality == "independent":
            continue
        out[v.name] = (
            v.valueReference,
            v.causality,
            v.variability,
            v.initial if v.causality == "output" else None,
            {"Float64": "Real", "Int32": "Integer"}.get(v.type, v.type),
            v.unit if v.type in ("Real", "Float64") else None,
            v.min,
            v.max,
            v.start,
            v.description,
        )
    return out


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model", MODELS)
def test_model_description_matches_the_python_fmu(fmu_dir, native_dir, model, version):
    """Names, value references, causality, variability, type, unit, range, start, description, unit definitions,
    default experiment and output dependencies equal the Python FMU's; initial unknowns declare their dependencies."""
    py = read_model_description(str(fmu_dir / f"{model}.fmu"))
    nat = read_model_description(str(native(native_dir, version, model)))
    assert nat.modelName == py.modelName == model
    assert nat.description == py.description
    assert _signature(nat, version) == _signature(py, 2)
    py_units = {
        u.name: (u.baseUnit.kg, u.baseUnit.m, u.baseUnit.s, u.baseUnit.rad) if u.baseUnit else None for u in py.unitDefinitions
    }
    nat_units = {
        u.name: (u.baseUnit.kg, u.baseUnit.m, u.baseUnit.s, u.baseUnit.rad) if u.baseUnit else None for u in nat.unitDefinitions
    }
    assert {k: nat_units[k] for k in py_units} == py_units
    for key in ("startTime", "stopTime", "stepSize"):
        assert getattr(nat.defaultExperiment, key) == getattr(py.defaultExperiment, key)

    def deps(unknowns):
        return {u.variable.name: None if u.dependencies is None else sorted(d.name for d in u.dependencies) for u in unknowns}

    assert deps(nat.outputs) == deps(py.outputs)
    params = sorted(v.name for v in py.modelVariables if v.causality == "parameter")
    direct = deps(py.outputs)
    for name, d in deps(nat.initialUnknowns).items():
        given = deps(py.initialUnknowns)[name]
        assert d == (given if given is not None else sorted(set(direct[name]) | set(params))), name


@pytest.mark.parametrize("version", VERSIONS)
def test_layers_compile_warning_free_over_any_model(version, tmp_path):
    """The FMI layer and the shared instance compile with the builder's flags and warnings (every warning an error)
    over a tiny model of their own (native/tests/Gain.c), and the library exports exactly the standard's functions."""
    native_root = ROOT / "native"
    so = tmp_path / "Gain.so"
    cmd = [
        "gcc",
        *CFLAGS,
        *WARNINGS,
        "-shared",
        "-I",
        str(native_root / "include"),
        "-I",
        str(native_root / "src" / "common"),
        "-I",
        str(native_root / "src" / "core"),
        "-I",
        str(native_root / "tests"),
        "-I",
        str(fmi_headers_dir()),
        str(native_root / "src" / f"fmi{version}" / f"qc_fmi{version}.c"),
        str(native_root / "src" / "common" / "qc_instance.c"),
        str(native_root / "src" / "core" / "qc_fmt.c"),
        str(native_root / "tests" / "Gain.c"),
        "-o",
        str(so),
        "-lm",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    check_elf(so, version, "Gain")


def test_build_errors_name_the_model_and_the_reason(fmu_dir, tmp_path):
    """A wrong FMI version, an unknown model, a Python FMU of another model: NativeBuildError saying which."""
    with pytest.raises(NativeBuildError, match=r"QuadrotorPlant: FMI version 4 is not 2 or 3"):
        build_native("QuadrotorPlant", 4, tmp_path, fmu_dir / "QuadrotorPlant.fmu")
    with pytest.raises(NativeBuildError, match=r"Nope: no native model"):
        build_native("Nope", 2, tmp_path, fmu_dir / "QuadrotorPlant.fmu")
    with pytest.raises(
        NativeBuildError, match=r"QuadrotorPlant \(FMI 2\): .*AttitudeReference.*not the Python FMU of QuadrotorPlant"
    ):
        build_native("QuadrotorPlant", 2, tmp_path, fmu_dir / "AttitudeReference.fmu")
    with pytest.raises(NativeBuildError, match=r"cannot read the Python FMU"):
        build_native("QuadrotorPlant", 2, tmp_path, tmp_path / "missing.fmu")


@pytest.mark.parametrize("version", VERSIONS)
def test_cross_built_binaries(fmu_dir, native_dir, version, tmp_path):
    """With zig installed: the Windows, aarch64 Linux (FMI 3) and macOS binaries beside the Linux one, each for its
    platform's CPUs with exactly the FMI exports, the archive still valid and deterministic, the Linux binary the same
    as without them (tests/test_platforms.py reads them further)."""
    if zig_cc() is None:
        pytest.skip("zig is not installed (pip install ziglang)")
    fmus = [build_native("AttitudeReference", version, tmp_path / "a", fmu_dir / "AttitudeReference.fmu")]
    fmus.append(build_native("AttitudeReference", version, tmp_path / "b", fmu_dir / "AttitudeReference.fmu", cache=False))
    assert fmus[0].read_bytes() == fmus[1].read_bytes()
    assert fmpy.validation.validate_fmu(str(fmus[0])) == []
    linux = "linux64" if version == 2 else "x86_64-linux"
    with zipfile.ZipFile(fmus[0]) as zf, zipfile.ZipFile(native(native_dir, version, "AttitudeReference")) as plain:
        plats = {n.split("/")[1]: n for n in zf.namelist() if n.startswith("binaries/")}
        assert set(plats) == {linux, *cross_platforms(version)}
        assert zf.read(plats[linux]) == plain.read(f"binaries/{linux}/AttitudeReference.so")
        for plat, name in plats.items():
            (tmp_path / plat).mkdir()
            lib = tmp_path / plat / Path(name).name
            lib.write_bytes(zf.read(name))
            check_binary(lib, version, plat, "AttitudeReference")


def test_the_build_is_deterministic(fmu_dir, native_dir, tmp_path):
    """Building again from the same sources gives a byte-identical FMU."""
    again = build_native("AttitudeReference", 3, tmp_path, fmu_dir / "AttitudeReference.fmu", validate=False, cross=False)
    assert again.read_bytes() == native(native_dir, 3, "AttitudeReference").read_bytes()


# -- same results --------------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model", ["QuadrotorPlant", "AttitudeReference"])
def test_simulate_fmu_alone_equals_the_python_fmu(fmu_dir, native_dir, model, version):
    """fmpy.simulate_fmu of the plant (inputs at their start values) and the reference: every output equal, 3 s."""
    kw = {"stop_time": 3.0, "step_size": H, "output_interval": H}
    py = fmpy.simulate_fmu(str(fmu_dir / f"{model}.fmu"), **kw)
    nat = fmpy.simulate_fmu(str(native(native_dir, version, model)), **kw)
    assert nat.shape == py.shape and len(py) == 3001
    for name in py.dtype.names:
        assert np.array_equal(nat[name], py[name]), name


def closed_loop(fmus: dict[str, Path], stop: float, names: dict[str, str] | None = None) -> np.ndarray:
    """Gauss-Seidel controller -> plant -> reference, every input but the optional applied torque wired to the output
    of the same name; row k is
    taken after the plant's inputs are set at t_k (plant and reference at t_k, the torque it holds, G1_true for it)."""
    insts = {role: Instance(path, name=(names or {}).get(role, role)) for role, path in fmus.items()}
    try:
        cur: dict[str, float] = {}
        for inst in insts.values():
            cur.update(zip(inst.outputs, inst.get(*inst.outputs), strict=True))
        rows = []
        for k in range(int(round(stop / H))):
            t = k * H
            for role in ("controller", "plant", "reference"):
                inst = insts[role]
                wired = [n for n in inst.inputs if n not in APPLIED_TORQUE_INPUTS]  # optional: left at their start
                if wired:
                    assert inst.set_many(wired, [cur[n] for n in wired]) == 0, inst.errors()
                if role == "plant":
                    cur.update(zip(inst.outputs, inst.get(*inst.outputs), strict=True))
                    rows.append([t, *cur.values()])
                assert inst.step(t) == 0, (role, t, inst.errors())
                cur.update(zip(inst.outputs, inst.get(*inst.outputs), strict=True))
        return np.array(rows)
    finally:
        for inst in insts.values():
            inst.free()


_PYTHON_LOOPS: dict[str, np.ndarray] = {}


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_closed_loop_equals_the_python_fmus_bit_for_bit(fmu_dir, native_dir, controller, version):
    """Plant + reference + each controller, 3 s through FMPy: every recorded signal of the native loop equals the
    Python loop exactly (maximum absolute difference 0)."""
    roles = {"controller": controller, "plant": "QuadrotorPlant", "reference": "AttitudeReference"}
    if controller not in _PYTHON_LOOPS:
        _PYTHON_LOOPS[controller] = closed_loop({r: fmu_dir / f"{m}.fmu" for r, m in roles.items()}, 3.0)
    py = _PYTHON_LOOPS[controller]
    nat = closed_loop({r: native(native_dir, version, m) for r, m in roles.items()}, 3.0)
    assert nat.shape == py.shape == (3000, py.shape[1])
    assert np.isfinite(py).all() and np.abs(py[:, 1:]).max() > 0.0
    assert float(np.abs(nat - py).max()) == 0.0


@pytest.mark.parametrize("version", VERSIONS)
def test_many_instances_of_many_fmus_in_one_process(native_dir, version):
    """Two plants, two references and two controllers alive at once, stepped interleaved, each equal to a solo run."""
    setups = [
        ("QuadrotorPlant", {"roll0": 0.1}),
        ("QuadrotorPlant", {"roll0": -0.2}),
        ("AttitudeReference", {"amp_roll": 0.3}),
        ("AttitudeReference", {"mode": 1}),
        ("AdaptiveUSDEController", {}),
        ("ESOController", {}),
    ]
    solo = []
    for model, params in setups:
        inst = Instance(native(native_dir, version, model), params=params)
        solo.append(drive(inst, 200))
        inst.free()
    insts = [Instance(native(native_dir, version, m), name=f"i{j}", params=p) for j, (m, p) in enumerate(setups)]
    chunks: list[list[np.ndarray]] = [[] for _ in insts]
    for k0 in range(0, 200, 50):
        for j, inst in enumerate(insts):
            chunks[j].append(drive(inst, 50, k0))
    for j, inst in enumerate(insts):
        assert np.array_equal(np.vstack(chunks[j]), solo[j]), setups[j]
        inst.free()
    assert not np.array_equal(solo[0], solo[1]) and not np.array_equal(solo[2], solo[3])


@pytest.mark.parametrize("version", VERSIONS)
def test_feedthrough_output_follows_the_input_without_a_step(fmu_dir, native_dir, version):
    """The plant's G1_true depends directly on the torque: after setting it, reading G1_true gives the Python value."""
    values = []
    for fmu in (fmu_dir / "QuadrotorPlant.fmu", native(native_dir, version, "QuadrotorPlant")):
        inst = Instance(fmu)
        drive(inst, 10)
        before = inst.get("G1_true_x", "G1_true_y", "G1_true_z")
        assert inst.set_many(["tau_x", "tau_y", "tau_z"], [0.3, -0.2, 0.1]) == 0
        after = inst.get("G1_true_x", "G1_true_y", "G1_true_z")
        values.append((before, after))
        inst.free()
    assert values[0] == values[1]
    assert values[1][0] != values[1][1]


@pytest.mark.parametrize("version", VERSIONS)
def test_only_a_read_of_the_feedthrough_output_recomputes_it(fmu_dir, native_dir, version):
    """As in the Python FMU, G1_true is recomputed when it is read, not when another output is: with a torque for which
    it overflows, reading the state is OK and only reading G1_true is an error (the same statuses in both FMUs)."""
    statuses = []
    for fmu in (fmu_dir / "QuadrotorPlant.fmu", native(native_dir, version, "QuadrotorPlant")):
        inst = Instance(fmu, logging_on=True)
        drive(inst, 3)
        state = [inst.vr[n] for n in ("roll", "pitch", "yaw", "p", "q", "r", "J_x", "D_x")]
        got = [inst.set_many(["tau_x", "tau_y", "tau_z"], [1.7e308] * 3), inst.get_status("real", state)]
        quiet = not inst.errors()
        # the Python FMU serves the last finite value and logs the error; the native one returns fmiXError and logs it
        status = inst.get_status("real", [inst.vr["G1_true_x"]])
        statuses.append((got, quiet, status != 0 or bool(inst.errors())))
        inst.free()
    assert statuses[0] == statuses[1] == ([0, 0], True, True), statuses


# -- misuse: fmiXError, the Python FMU's messages -------------------------------------------------------------

Misuse = Callable[[Instance], list[int]]


def _to_fmi3(text: str) -> str:
    for a, b in (
        ("fmi2GetReal", "fmi3GetFloat64"),
        ("fmi2SetReal", "fmi3SetFloat64"),
        ("fmi2GetInteger", "fmi3GetInt32"),
        ("fmi2SetInteger", "fmi3SetInt32"),
        ("fmi2", "fmi3"),
        ("a Real variable", "a Float64 variable"),
        ("an Integer variable", "an Int32 variable"),
        ("not Real", "not Float64"),
        ("not Integer", "not Int32"),
    ):
        text = text.replace(a, b)
    return text


def _plant_nan_input(i: Instance) -> list[int]:
    return [i.set("tau_x", math.nan), i.step(0.0)]


def _plant_inf_parameter(i: Instance) -> list[int]:
    return [i.set("J_x0", math.inf)]


def _plant_fixed_parameter_after_init(i: Instance) -> list[int]:
    return [i.set("J_x0", 0.3), i.step(0.0)]


def _plant_fixed_integer_after_init(i: Instance) -> list[int]:
    return [i.set("substeps", 4)]


def _step_size(h: float) -> Misuse:
    return lambda i: [i.step(0.0, h)]


def _wrong_time(i: Instance) -> list[int]:
    return [i.step(0.0), i.step(0.5)]


def _after_terminate(i: Instance) -> list[int]:
    return [i.call("terminate"), i.step(0.0)]


def _unknown_reference(i: Instance) -> list[int]:
    return [i.get_status("real", [1000])]


def _wrong_type(i: Instance) -> list[int]:
    return [i.get_status("real", [i.vr["substeps"]])]


def _wrong_type_int(i: Instance) -> list[int]:
    return [i.get_status("int", [i.vr["roll"]])]


def _set_output(i: Instance) -> list[int]:
    return [i.set("roll", 1.0)]


def _singularity(i: Instance) -> list[int]:
    statuses = [i.set("tau_y", 5.0)]
    for k in range(400):
        statuses.append(i.step(k * H))
        if statuses[-1]:
            break
    return statuses


def _tunable_out_of_range(i: Instance) -> list[int]:
    return [i.step(0.0), i.set("omega_roll", -1.0), i.step(H)]


def _g1_overflow(i: Instance) -> list[int]:
    return [i.set_many(["tau_x", "tau_y", "tau_z"], [1.7e308] * 3), i.get_status("real", [i.vr["G1_true_x"]]), i.step(0.0)]


# (case, model, parameters, misuse, index of the first call refused)
MISUSES = [
    ("nan-input", "QuadrotorPlant", {}, _plant_nan_input, 0),
    ("fixed-after-init", "QuadrotorPlant", {}, _plant_fixed_parameter_after_init, 0),
    ("fixed-integer-after-init", "QuadrotorPlant", {}, _plant_fixed_integer_after_init, 0),
    ("zero-step", "QuadrotorPlant", {}, _step_size(0.0), 0),
    ("negative-step", "QuadrotorPlant", {}, _step_size(-1e-3), 0),
    ("nan-step", "QuadrotorPlant", {}, _step_size(math.nan), 0),
    ("inf-step", "AttitudeReference", {}, _step_size(math.inf), 0),
    ("wrong-time", "AttitudeReference", {}, _wrong_time, 1),
    ("after-terminate", "AttitudeReference", {}, _after_terminate, 1),
    ("unknown-reference", "QuadrotorPlant", {}, _unknown_reference, 0),
    ("wrong-type", "QuadrotorPlant", {}, _wrong_type, 0),
    ("wrong-type-integer", "QuadrotorPlant", {}, _wrong_type_int, 0),
    ("set-output", "QuadrotorPlant", {}, _set_output, 0),
    ("singularity", "QuadrotorPlant", {"pitch0": 1.5, "roll0": 0.0}, _singularity, -1),
    ("tunable-out-of-range", "AttitudeReference", {}, _tunable_out_of_range, 2),
    ("g1-overflow", "QuadrotorPlant", {}, _g1_overflow, 1),
]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize(("case", "model", "params", "misuse", "refused"), MISUSES, ids=[m[0] for m in MISUSES])
def test_misuse_is_an_error_with_the_python_fmu_message(fmu_dir, native_dir, case, model, params, misuse, refused, version):
    """Each misuse after initialization: fmiXError (not Fatal) at the call the Python FMU refuses, the calls before
    it OK, the same error log text as the Python FMU's (FMI 3 function and type names in FMI 3), outputs finite."""
    py = Instance(fmu_dir / f"{model}.fmu", params=params, logging_on=True)
    py_statuses = misuse(py)
    py_errors = py.errors()
    py.free()
    nat = Instance(native(native_dir, version, model), params=params)
    statuses = misuse(nat)
    n = len(statuses) + refused if refused < 0 else refused
    assert statuses[:n] == [0] * n and statuses[n] == 3, (statuses, nat.log)
    assert py_statuses[n] in (2, 3, 4) or (py_statuses[n] == 0 and py_errors), py_statuses
    expected = py_errors if version == 2 else [_to_fmi3(e) for e in py_errors]
    if case == "unknown-reference" and version == 3:  # FMI 3 adds the time variable at value reference n
        expected = [e.replace("0..37", "0..38") for e in expected]
    assert nat.errors()[: len(expected)] == expected, (nat.errors(), expected)
    assert all(cat == "logStatusError" and inst == "inst" for s, cat, inst, _ in nat.log if s >= 3)
    assert all(math.isfinite(x) for x in nat.get(*nat.outputs))
    nat.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_after_an_error_the_instance_refuses_steps_and_keeps_finite_outputs(native_dir, version):
    """A core failure (pitch past its limit): fmiXError, the outputs keep their last finite values, later steps are
    refused with the first error repeated, and fmiXReset makes the instance usable again."""
    inst = Instance(native(native_dir, version, "QuadrotorPlant"), params={"pitch0": 1.5, "roll0": 0.0})
    inst.set("tau_y", 5.0)
    last = None
    for k in range(400):
        before = inst.get(*inst.outputs)
        if inst.step(k * H):
            last = before
            break
    assert last is not None, "the pitch never passed its limit"
    assert inst.get(*inst.outputs) == last and all(map(math.isfinite, last))
    first = inst.errors()[0]
    assert "pitch" in first and "pitch_limit" in first
    assert inst.step((k + 1) * H) == 3 and inst.errors()[-1].startswith(first + " (instance stopped at t = ")
    assert inst.call("reset") == 0
    inst.initialize()
    assert inst.step(0.0) == 0
    inst.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_calls_in_the_wrong_state_are_errors(native_dir, version):
    """doStep before initialization, a getter before initialization, a parameter set after terminate: fmiXError."""
    fmi = f"fmi{version}"
    inst = Instance(native(native_dir, version, "AttitudeReference"), init=False)
    assert inst.step(0.0) == 3
    assert inst.errors()[-1] == f"inst: {fmi}DoStep called before initialization ({fmi}ExitInitializationMode); step refused"
    inst.call("reset")
    assert inst.get_status("real", [0]) == 3
    get = "fmi2GetReal" if version == 2 else "fmi3GetFloat64"
    assert inst.errors()[-1] == f"inst: {get} called before {fmi}EnterInitializationMode; call refused"
    inst.call("reset")
    inst.initialize()
    assert inst.call("terminate") == 0
    assert inst.set("amp_roll", 0.1) == 3
    assert inst.errors()[-1] == f"inst: {get.replace('Get', 'Set')} called after {fmi}Terminate; value refused"
    inst.slave.freeInstance()


def enter_initialization(inst: Instance) -> None:
    if inst.version == 2:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
    else:
        inst.slave.enterInitializationMode(startTime=0.0)


@pytest.mark.parametrize("version", VERSIONS)
def test_parameter_checks_at_initialization(fmu_dir, native_dir, version):
    """Out of [min, max] (Real and Integer), refused by the model's own validation, non-finite: fmiXError at the
    set or at fmiXExitInitializationMode, with the Python FMU's text."""
    fmi = f"fmi{version}"
    cases = [
        ({"J_x0": -1.0}, "inst: parameter J_x0 = -1.0 kg.m2: outside [0.0, None]"),
        ({"substeps": 0}, "inst: parameter substeps = 0 1: outside [1, 1000]"),
        ({"pitch_limit": 2.0}, "inst: parameter pitch_limit = 2.0 rad: outside [0.0, 1.5707963267948966]"),
    ]
    for params, text in cases:
        inst = Instance(native(native_dir, version, "QuadrotorPlant"), init=False)
        enter_initialization(inst)
        for k, v in params.items():
            assert inst.set(k, v) == 0
        assert inst.call("exitInitializationMode") == 3
        assert inst.errors() == [text]
        inst.slave.freeInstance()
    inst = Instance(native(native_dir, version, "QuadrotorPlant"), init=False)
    enter_initialization(inst)
    assert inst.set("J_y0", math.inf) == 3
    assert inst.errors() == ["inst: t = 0 s: non-finite value inf at J_y0; value refused"]
    assert inst.call("exitInitializationMode") == 3
    assert inst.errors()[-1].startswith("inst: t = 0 s: non-finite value inf at J_y0; value refused (instance stopped")
    assert fmi in inst.errors()[-1]
    inst.slave.freeInstance()


INIT_REFUSALS = [
    ("QuadrotorPlant", {"J_x0": 0.0}),  # inside [0, inf) but not > 0: the core's validation
    ("QuadrotorPlant", {"pitch0": 1.56}),  # beyond pitch_limit
    ("AttitudeReference", {"t_rise": 0.0}),
    ("AttitudeReference", {"amp_roll": 1e300, "omega_roll": 1e10}),  # valid, but the initial outputs overflow
]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize(("model", "params"), INIT_REFUSALS)
def test_initialization_refusals_match_the_python_fmu(fmu_dir, native_dir, model, params, version):
    """Parameters the model itself refuses at fmiXExitInitializationMode: fmiXError and the Python FMU's text."""
    texts = []
    for fmu in (fmu_dir / f"{model}.fmu", native(native_dir, version, model)):
        inst = Instance(fmu, init=False, logging_on=True)
        enter_initialization(inst)
        for k, v in params.items():
            assert inst.set(k, v) == 0
        texts.append((inst.call("exitInitializationMode"), inst.errors()))
        inst.slave.freeInstance()
    (py_status, py_errors), (status, errors) = texts
    assert py_status in (3, 4) and status == 3 and len(errors) == 1
    assert errors == (py_errors if version == 2 else [_to_fmi3(e) for e in py_errors])


@pytest.mark.parametrize("version", VERSIONS)
def test_logger_gets_names_and_categories_and_a_null_logger_is_fine(native_dir, version):
    """With logging on, every message has the instance name and a declared category; with a NULL logger the
    same misuse returns fmiXError and nothing crashes."""
    inst = Instance(native(native_dir, version, "AttitudeReference"), name="ref1", logging_on=True)
    inst.step(0.0, -1.0)
    inst.call("reset")
    cats = {c.name for c in read_model_description(str(native(native_dir, version, "AttitudeReference"))).logCategories}
    assert inst.log and all(name == "ref1" and cat in cats for _, cat, name, _ in inst.log)
    assert {s for s, *_ in inst.log} >= {0, 3}
    inst.free()
    quiet = Instance(native(native_dir, version, "AttitudeReference"), logger=False)
    assert quiet.step(0.0, -1.0) == 3 and quiet.set("amp_roll", math.nan) == 3
    assert quiet.log == []
    quiet.slave.freeInstance()


@pytest.mark.parametrize("version", VERSIONS)
def test_what_the_fmus_do_not_provide_is_refused_with_a_reason(native_dir, version):
    """Input derivatives, output derivatives, Event Mode, Model Exchange calls: fmiXError saying why; the status
    queries FMI 2 defines answer (last successful time) or return fmi2Discard."""
    fmu = native(native_dir, version, "QuadrotorPlant")
    inst = Instance(fmu)
    if version == 2:
        assert inst.call("setRealInputDerivatives", [0], [1], [0.1]) == 3
        assert "fmi2SetRealInputDerivatives is not supported: canInterpolateInputs is false" in inst.errors()[-1]
        fresh = Instance(fmu)
        fresh.step(0.0)
        assert fresh.slave.getRealStatus(2) == H  # fmi2LastSuccessfulTime
        assert fresh.call("getStatus", 0) == 2 and fresh.step(H) == 0  # Discard: the instance goes on
        assert fresh.call("getRealOutputDerivatives", [3], [1]) == 3
        assert "maxOutputDerivativeOrder is 0" in fresh.errors()[-1]
        fresh.free()
    else:
        assert inst.call("enterEventMode") == 3
        assert "fmi3EnterEventMode is not supported: hasEventMode is false" in inst.errors()[-1]
        fresh = Instance(fmu)
        assert fresh.call("getOutputDerivatives", [3], [1]) == 3
        assert "fmi3GetOutputDerivatives is not supported: maxOutputDerivativeOrder is 0" in fresh.errors()[-1]
        fresh.free()
        md = read_model_description(str(fmu))
        unzip = extract(str(fmu))
        log: list[str] = []
        slave = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="QuadrotorPlant", instanceName="ev")
        with pytest.raises(Exception, match="Failed to instantiate"):
            slave.instantiate(eventModeUsed=True, logMessage=lambda env, status, cat, msg: log.append(msg.decode()))
        assert log == [
            "ev: fmi3InstantiateCoSimulation: eventModeUsed = true refused: hasEventMode is false "
            "(the instance is in Step Mode from fmi3ExitInitializationMode on)"
        ]
        shutil.rmtree(unzip)
    inst.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_instantiation_with_a_wrong_token_is_refused(native_dir, version):
    """A GUID / instantiation token that is not the FMU's: instantiation returns NULL after an error log."""
    fmu = native(native_dir, version, "AttitudeReference")
    md = read_model_description(str(fmu))
    unzip = extract(str(fmu))
    log: list[str] = []
    if version == 2:
        slave = FMU2Slave(guid="{wrong}", unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: log.append(msg.decode()))
        cb.allocateMemory, cb.freeMemory = fmi2CallbackAllocateMemoryTYPE(calloc), fmi2CallbackFreeMemoryTYPE(free)
        with pytest.raises(Exception, match="Failed to instantiate"):
            slave.instantiate(callbacks=cb)
    else:
        slave = FMU3Slave(guid="{wrong}", unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
        with pytest.raises(Exception, match="Failed to instantiate"):
            slave.instantiate(logMessage=lambda env, status, cat, msg: log.append(msg.decode()))
    assert len(log) == 1 and "{wrong} does not match this FMU's " + md.guid in log[0]
    shutil.rmtree(unzip)


# -- FMU state and reset -----------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model", MODELS)
def test_fmu_state_restores_bit_identical_and_across_instances(native_dir, model, version):
    """Get/set and serialize/deserialize an FMU state mid-run: the continuation is bit-identical, in the same
    instance and in another one; a state restored twice gives the same run twice."""
    fmu = native(native_dir, version, model)
    a = Instance(fmu, name="a")
    drive(a, 150)
    state = a.slave.getFMUState()
    blob = a.slave.serializeFMUState(state)
    reference = drive(a, 150, 150)
    a.slave.setFMUState(state)
    assert np.array_equal(drive(a, 150, 150), reference)
    b = Instance(fmu, name="b", params={})
    b.slave.setFMUState(b.slave.deserializeFMUState(blob))
    assert np.array_equal(drive(b, 150, 150), reference)
    assert a.errors() == [] and b.errors() == []
    a.free()
    b.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_a_state_of_another_model_or_build_is_refused(native_dir, version):
    """A plant's serialized state into a reference, an FMI 2 state into the FMI 3 FMU, garbage: fmiXError, named."""
    fmi = f"fmi{version}"
    plant = Instance(native(native_dir, version, "QuadrotorPlant"))
    blob = plant.slave.serializeFMUState(plant.slave.getFMUState())
    ref = Instance(native(native_dir, version, "AttitudeReference"))
    deserialize = "fmi2DeSerializeFMUstate" if version == 2 else "fmi3DeserializeFMUState"
    assert ref.call("deserializeFMUState", blob) == 3
    assert ref.errors() == [f"inst: {deserialize}: the state was saved by a QuadrotorPlant instance, not AttitudeReference"]
    other = Instance(native(native_dir, 5 - version, "QuadrotorPlant"))
    other_blob = other.slave.serializeFMUState(other.slave.getFMUState())
    plant2 = Instance(native(native_dir, version, "QuadrotorPlant"))
    assert plant2.call("deserializeFMUState", other_blob) == 3
    assert "another build of QuadrotorPlant" in plant2.errors()[0] and fmi in plant2.errors()[0]
    plant3 = Instance(native(native_dir, version, "QuadrotorPlant"))
    assert plant3.call("deserializeFMUState", b"\x00" * 40) == 3
    assert f"40 bytes are not an FMU state of QuadrotorPlant (it has {len(blob)} bytes)" in plant3.errors()[0]
    plant4 = Instance(native(native_dir, version, "QuadrotorPlant"))
    assert plant4.call("deserializeFMUState", blob[:-8]) == 3
    assert f"the FMU state has {len(blob) - 8} bytes, an FMU state of QuadrotorPlant has {len(blob)}" in plant4.errors()[0]
    for inst in (plant, ref, other, plant2, plant3, plant4):
        inst.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_reset_gives_a_fresh_instance(native_dir, version):
    """fmiXReset after a run (and after an error): the next run equals a fresh instance's."""
    fmu = native(native_dir, version, "AdaptiveUSDEController")
    fresh = Instance(fmu)
    expected = drive(fresh, 100)
    fresh.free()
    inst = Instance(fmu)
    drive(inst, 50)
    inst.step(1.0)  # wrong time: an error
    assert inst.call("reset") == 0
    inst.initialize()
    assert np.array_equal(drive(inst, 100), expected)
    inst.free()


# -- other importers ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
def test_fmpy_compiles_the_sources_to_the_same_result(native_dir, version, tmp_path):
    """The FMU's sources compiled by FMPy (cmake) after its binary is removed give the same simulation."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake not found")
    from fmpy.build import build_platform_binary

    fmu = native(native_dir, version, "QuadrotorPlant")
    unzip = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzip)
    shutil.rmtree(unzip / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzip, build_dir=tmp_path / "cmake")
    assert any((unzip / "binaries").rglob("QuadrotorPlant.so"))
    kw = {"stop_time": 2.0, "step_size": H, "output_interval": H, "start_values": {"tau_y": 0.01}}
    original = fmpy.simulate_fmu(str(fmu), **kw)
    compiled = fmpy.simulate_fmu(str(unzip), **kw)
    for name in original.dtype.names:
        assert np.array_equal(compiled[name], original[name]), name


def test_fmu_container_of_native_fmus_equals_one_of_python_fmus(fmu_dir, native_dir, tmp_path):
    """fmu-manipulation-toolbox's FMU container (its own C importer, sequential controller -> plant -> reference,
    links by name) run by FMPy for 2 s: every exposed signal of the native container equals the Python one's."""
    pytest.importorskip("fmu_manipulation_toolbox", reason="pip install fmu-manipulation-toolbox")
    from fmu_manipulation_toolbox.container import FMUContainer

    models = ("AdaptiveUSDEController", "QuadrotorPlant", "AttitudeReference")
    results = []
    for kind, source in (("native", lambda m: native(native_dir, 2, m)), ("python", lambda m: fmu_dir / f"{m}.fmu")):
        d = tmp_path / kind
        d.mkdir()
        for m in models:
            shutil.copyfile(source(m), d / f"{m}.fmu")
        c = FMUContainer("loop", d, fmi_version=2)
        for m in models:
            c.get_fmu(f"{m}.fmu")
        for n in ("roll", "pitch", "yaw", "p", "q", "r", "G1_true_x", "D_x"):
            c.add_output("QuadrotorPlant.fmu", n, f"plant_{n}")
        for n in ("tau_x", "tau_y", "tau_z", "theta_hat_x", "G1_hat_y"):
            c.add_output("AdaptiveUSDEController.fmu", n, f"controller_{n}")
        c.add_output("AttitudeReference.fmu", "pitch_ref", "reference_pitch_ref")
        c.add_implicit_rule(auto_input=False, auto_output=False, auto_link=True)
        c.make_fmu("loop.fmu", step_size=H, sequential=True)
        results.append(fmpy.simulate_fmu(str(d / "loop.fmu"), stop_time=2.0, step_size=H, output_interval=H))
    nat, py = results
    assert len(nat) == len(py) == 2001
    for name in py.dtype.names:
        assert np.array_equal(nat[name], py[name]), name
    assert np.abs(py["controller_tau_y"]).max() > 0.0


def _ecos_loop(fmu_dir: Path, models: dict[str, str], steps: int) -> np.ndarray:
    """Plant, reference and controller in Ecos (ecospy), connected by name; the plant states and torques per step."""
    from ecospy import EcosSimulation, EcosSimulationStructure

    ss = EcosSimulationStructure()
    for inst, m in models.items():
        ss.add_model(inst, str(fmu_dir / f"{m}.fmu"))
    for a in ("roll", "pitch", "yaw", "p", "q", "r"):
        ss.make_real_connection(f"plant::{a}", f"controller::{a}")
    for a in ("roll", "pitch", "yaw"):
        for suffix in ("_ref", "_ref_dot", "_ref_ddot"):
            ss.make_real_connection(f"reference::{a}{suffix}", f"controller::{a}{suffix}")
    for a in "xyz":
        ss.make_real_connection(f"controller::tau_{a}", f"plant::tau_{a}")
    names = [f"plant::{a}" for a in ("roll", "pitch", "yaw", "p", "q", "r")] + [f"controller::tau_{a}" for a in "xyz"]
    rows = []
    with EcosSimulation(structure=ss, step_size=H) as sim:
        sim.init()
        for _ in range(steps):
            sim.step()
            rows.append([sim.get_real(n) for n in names])
        sim.terminate()
    return np.array(rows)


def test_ecos_runs_the_native_fmus_like_the_python_fmus(fmu_dir, native_dir, tmp_path):
    """Ecos (PyPI ecospy, its own C++ FMI 2 importer and master) runs the native closed loop for 2 s: plant states
    and torques equal the same Ecos run over the Python FMUs."""
    try:
        import ecospy  # noqa: F401
    except (ImportError, OSError) as exc:  # OSError: its library needs Debian's libtbb12
        pytest.skip(f"ecospy unavailable: {exc}")
    models = {"controller": "AdaptiveUSDEController", "plant": "QuadrotorPlant", "reference": "AttitudeReference"}
    nat = _ecos_loop(native_dir / "fmi2", models, 2000)
    py = _ecos_loop(fmu_dir, models, 2000)
    assert nat.shape == py.shape == (2000, 9)
    assert np.isfinite(py).all() and np.abs(py[:, 7]).max() > 0.0
    assert float(np.abs(nat - py).max()) == 0.0


def _clean_environment() -> dict[str, str]:
    """No Python in the environment: no PYTHON* variables, no LD_PRELOAD, no virtual environment on PATH."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON") and k not in ("LD_PRELOAD", "VIRTUAL_ENV")}
    env["PATH"] = os.defpath
    return env


def test_c_host_runs_the_native_fmus_with_no_environment(fmu_dir, native_dir, tmp_path):
    """The project's C host (tests/c_host/host.c) runs native plant, reference and controller with no LD_PRELOAD and
    no Python variables, and writes the same CSV as with the Python FMUs (which need the libpython recipe)."""
    from tests.test_c_host import HOST_SOURCE, host_environment, libpython

    gcc = shutil.which("gcc")
    exe = tmp_path / "host"
    subprocess.run(
        [
            gcc,
            "-std=c99",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            f"-I{Path(fmpy.__file__).parent / 'c-code'}",
            str(HOST_SOURCE),
            "-o",
            str(exe),
            "-ldl",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    models = ("QuadrotorPlant", "AttitudeReference", "AdaptiveUSDEController")

    def unpack(fmus: list[Path], where: Path) -> list[str]:
        dirs = []
        for fmu in fmus:
            d = where / fmu.stem
            with zipfile.ZipFile(fmu) as zf:
                zf.extractall(d)
            for so in (d / "binaries" / "linux64").glob("*.so"):
                so.chmod(0o755)
            dirs.append(str(d))
        return dirs

    nat_dirs = unpack([native(native_dir, 2, m) for m in models], tmp_path / "native")
    proc = subprocess.run(
        [str(exe), "--libpython", "libm.so.6", *nat_dirs, "0.5", "0.001", str(tmp_path / "native.csv")],
        env=_clean_environment(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    if not libpython().is_file():
        pytest.skip("no shared libpython for the Python FMUs' run")
    py_dirs = unpack([fmu_dir / f"{m}.fmu" for m in models], tmp_path / "python")
    proc = subprocess.run(
        [str(exe), "--libpython", str(libpython()), *py_dirs, "0.5", "0.001", str(tmp_path / "python.csv")],
        env=host_environment(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "native.csv").read_bytes() == (tmp_path / "python.csv").read_bytes()


def test_a_tampered_fmu_state_cannot_crash_the_host_or_make_nan(native_dir):
    """A fixed-seed fuzzer (tests/native_state_fuzz.py, in a child process) hands every native FMI 2 FMU 270 mutated states
    (byte flips with and without the checksum recomputed, truncations, extensions, NaN and Inf over a variable, a
    changed format, another model's state) and a sweep of its core (a huge int32 at every 4-byte position, a NaN at
    every 8-byte one, re-checksummed; the delay lines of the sensor and the actuator sampled every 1000 bytes). The
    child never crashes or hangs, an accepted state never gives a non-finite output or a log message that is not
    text, and everything but the re-checksummed flips and core values (padding and values that stay in range are
    taken) is refused."""
    fmus = [str(native_dir / "fmi2" / f"{m}.fmu") for m in native_models()]
    run = subprocess.run(
        [sys.executable, "-m", "tests.native_state_fuzz", "20261217", "270", *fmus],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    reports = [json.loads(line) for line in run.stdout.splitlines()]
    assert len(reports) == len(fmus)
    for r in reports:
        assert r["bad"] == [], r
        counts = r["accepted_refused"]
        for kind in ("flip", "truncate", "extend", "nonfinite", "format", "other"):
            assert counts[kind][0] == 0, (r["fmu"], kind, counts)  # never accepted
        assert sum(counts["flip_fixed"]) == 90 and sum(counts["core_int"]) > 0 and counts["core_nan"][1] > 0, r
    rbf = next(r for r in reports if r["fmu"] == "RBFNNController.fmu")["accepted_refused"]
    assert rbf["core_int"][1] > 0  # the table of shared centres (and the flags) refused when out of range


def test_a_second_free_and_a_call_after_free_do_not_crash(native_dir):
    """fmi2FreeInstance twice, then fmi2DoStep on the freed instance (in a child process): no abort, no crash; the
    call after the free returns fmi2Error."""
    code = f"""
import ctypes
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = {str(native_dir / "fmi2" / "AdaptiveUSDEController.fmu")!r}
md = read_model_description(fmu)
s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier)
s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
c = s.component
s.fmi2FreeInstance(c)
s.fmi2FreeInstance(c)
s.dll.fmi2DoStep.restype = ctypes.c_int
print(s.dll.fmi2DoStep(c, ctypes.c_double(0.0), ctypes.c_double(0.001), 1))
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "3"  # fmi2Error
