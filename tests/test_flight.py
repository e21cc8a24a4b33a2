"""The delivered library and its flight API (docs/embedded.md, "The delivered library", "The flight API"): the
headers, archives, CMake and pkg-config files of `build_library`; a firmware built from them alone (examples/firmware,
CMake) runs the paper scenario's closed loop under QEMU bit for bit as the Python core; the flight policy (rejected
inputs held, faults latched with zero outputs until a reset, refused parameters) in the middle of a closed loop.

Without the toolchains, QEMU and CMake these tests skip with the reason; in CI they never skip."""

from __future__ import annotations

import json
import math
import shlex
import shutil
import signal
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmu_src.control.controllers import CONTROLLERS
from plant_models.quadrotor import PlantParams, QuadrotorCore
from plant_models.reference import ReferenceCore, ReferenceParams
from quadcosim.fmus.embedded.example import build_example
from quadcosim.fmus.embedded.firmware import FirmwareProcess
from quadcosim.fmus.embedded.flight import api_name
from quadcosim.fmus.embedded.library import build_library, stage_library
from quadcosim.fmus.embedded.loop import compare, param_vector, python_controller, run_loop, run_on_target, signals
from quadcosim.fmus.embedded.targets import COMMON_CFLAGS, TARGETS

from .test_target import CI, require

pytestmark = pytest.mark.integration

M7 = TARGETS["cortex-m7"]
ROOT = Path(__file__).resolve().parent.parent
OK, FAIL, REJECTED, FAULT = 0, -1, -3, -4
STEPS = 2000


def require_cmake() -> None:
    """Skip without CMake (a failure in CI)."""
    if shutil.which("cmake") is None:
        if CI:
            pytest.fail("cmake is not installed: .ci/run should have installed it")
        pytest.skip("cmake is not installed (Debian: apt-get install -y cmake)")


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """The Cortex-M7 library of every controller (double), built once for the module."""
    require("cortex-m7")
    return build_library(M7, tmp_path_factory.mktemp("library"))


@pytest.fixture(scope="module")
def example(library, tmp_path_factory):
    """The example firmware of a controller, built with CMake from the library alone (once per controller)."""
    require_cmake()
    cache: dict[str, Path] = {}

    def get(model: str) -> Path:
        if model not in cache:
            cache[model] = build_example(M7, library.prefix, CONTROLLERS[model].key, tmp_path_factory.mktemp(model))
        return cache[model]

    return get


def test_library_holds_one_header_and_archive_per_controller_and_the_package_files(library) -> None:
    """include/qc_<key>.h and lib/libqc_<key>.a for every controller, the CMake package config, its version and
    toolchain files and the pkg-config file; the archives hold no object of another controller's estimator."""
    p = library.prefix
    for kind in CONTROLLERS.values():
        api = api_name(kind)
        assert (p / "include" / f"{api}.h").is_file() and (p / "lib" / f"lib{api}.a").is_file()
        members = subprocess.run(["arm-none-eabi-ar", "t", str(p / "lib" / f"lib{api}.a")], capture_output=True, text=True)
        names = set(members.stdout.split())
        assert f"{api}_flight.o" in names and f"qc_ctrl_{kind.key}.o" in names
        assert not {f"qc_ctrl_{k.key}.o" for k in CONTROLLERS.values() if k is not kind} & names
    for f in ("quadcosimConfig.cmake", "quadcosimConfigVersion.cmake", "toolchain.cmake"):
        assert (p / "lib" / "cmake" / "quadcosim" / f).is_file()
    pc = (p / "lib" / "pkgconfig" / "quadcosim.pc").read_text()
    assert "Libs: -L${libdir} " + " ".join(f"-lqc_{k.key}" for k in CONTROLLERS.values()) in pc


@pytest.mark.parametrize("model", list(CONTROLLERS))
def test_firmware_from_the_library_alone_equals_the_host_bit_for_bit(example, library, model: str) -> None:
    """examples/firmware built by CMake (find_package, one target_link_libraries line) from the library and the board
    support only, with no folder of the project on its include path, runs the paper scenario's loop under QEMU equal
    in every signal at every step to the loop with the Python core."""
    elf = example(model)
    commands = json.loads((elf.parent / "cmake" / "compile_commands.json").read_text())
    includes = set()
    for c in commands:
        words = shlex.split(c["command"])
        includes |= {w[2:] for w in words if w.startswith("-I")}
        includes |= {b for a, b in zip(words, words[1:], strict=False) if a == "-isystem"}
    assert Path(library.prefix / "include") in {Path(i) for i in includes}
    assert not [i for i in includes if Path(i).resolve().is_relative_to(ROOT)], includes
    run = run_on_target(model, M7, elf, STEPS)
    host = run_loop(python_controller(CONTROLLERS[model]), STEPS)
    assert run.rows.shape == host.shape  # every output of the flight API, the law's own included
    assert {k: v for k, v in compare(run.rows, host, signals(CONTROLLERS[model])).items() if v["differing"]} == {}


def test_pkg_config_gives_what_links_a_firmware(library, example, tmp_path: Path) -> None:
    """`pkg-config --cflags --libs quadcosim` on the delivered .pc compiles and links the example's main.c with the
    board support into a firmware that runs its first steps as the CMake-built one does."""
    if shutil.which("pkg-config") is None:
        if CI:
            pytest.fail("pkg-config is not installed: .ci/run should have installed it")
        pytest.skip("pkg-config is not installed (Debian: apt-get install -y pkg-config)")
    board = example("AdaptiveUSDEController").parent / "board"
    env = {"PKG_CONFIG_PATH": str(library.prefix / "lib" / "pkgconfig"), "PATH": "/usr/bin:/bin"}
    flags = subprocess.run(["pkg-config", "--cflags", "--libs", "quadcosim"], capture_output=True, text=True, env=env, check=True)
    target = subprocess.run(["pkg-config", "--variable=target_cflags", "quadcosim"], capture_output=True, text=True, env=env)
    elf = tmp_path / "pc.elf"
    cmd = ["arm-none-eabi-gcc", "-std=c99", "-O2", *target.stdout.split(), "-DQC_KEY=adaptive_usde"]
    cmd += ["-DQC_KEY_UPPER=ADAPTIVE_USDE", '-DQC_HEADER="qc_adaptive_usde.h"', f"-I{board}", "-nostartfiles"]
    cmd += [f"-T{board}/qc_fw_mps2.ld", "--specs=nano.specs", "--specs=nosys.specs", "-Wl,--gc-sections", "-o", str(elf)]
    cmd += [str(ROOT / "examples" / "firmware" / "main.c"), *(str(board / f) for f in ("qc_fw_probe.c", "qc_fw_startup.c"))]
    cmd += [str(board / "qc_fw_io_semihost.c"), *flags.stdout.split()]
    subprocess.run(cmd, check=True, capture_output=True)
    a = run_on_target("AdaptiveUSDEController", M7, elf, 50, count=False)
    b = run_on_target("AdaptiveUSDEController", M7, example("AdaptiveUSDEController"), 50, count=False)
    assert np.array_equal(a.rows.view(np.uint64), b.rows.view(np.uint64))


# -- the flight policy in a closed loop ----------------------------------------------------------------------------

SNAN = struct.unpack("<d", struct.pack("<Q", 0x7FF0000000000001))[0]  # a signalling NaN
ZEROS = (0.0,) * 12


def _outputs(ctrl) -> tuple[float, ...]:
    return (*ctrl.tau, *ctrl.e_theta, *ctrl.theta_used, *ctrl.lumped_hat)


class Policy:
    """The flight policy as docs/embedded.md states it, over the Python core: what the firmware must answer."""

    def __init__(self, model: str) -> None:
        self.kind, self.values = CONTROLLERS[model], {}
        self.start()

    def start(self) -> tuple[int, tuple[float, ...]]:
        self.ctrl, self.running = self.kind.build(self.values), True
        self.last = _outputs(self.ctrl)
        return OK, self.last

    def step(self, t: float, h: float, u: list[float]) -> tuple[int, tuple[float, ...]]:
        if not self.running:
            return FAULT, ZEROS
        if not all(math.isfinite(x) for x in (t, h, *u)) or not h > 0.0:
            return REJECTED, self.last
        try:
            self.ctrl.step(t, h, u[0:3], u[3:6], u[6:9], u[9:12], u[12:15], u[15:18])
        except (ArithmeticError, ValueError):
            self.running = False
            return FAULT, ZEROS
        self.last = _outputs(self.ctrl)
        return OK, self.last

    def configure(self, changes: dict[str, float], applied: tuple[float, ...]) -> tuple[int, tuple[float, ...]]:
        new = {**self.values, **changes}
        defaults = {p.name: p.default for p in self.kind.parameters()}
        fixed = {p.name for p in self.kind.parameters() if not p.tunable}
        try:
            self.kind.build(new)  # the validation of init
        except ValueError:
            return FAIL, self.outputs()
        if any(new.get(n, defaults[n]) != self.values.get(n, defaults[n]) for n in fixed):
            return FAIL, self.outputs()
        if not all(math.isfinite(x) for x in applied):
            return REJECTED, self.outputs()
        if self.running:
            self.ctrl.catch_up(applied)
            self.kind.retune(self.ctrl, new)
        self.values = new
        return OK, self.outputs()

    def outputs(self) -> tuple[float, ...]:
        return _outputs(self.ctrl) if self.running else ZEROS


def _same(reply, expected: tuple[int, tuple[float, ...]], where: str) -> None:
    status, outputs = expected
    assert reply.status == status, f"{where}: status {reply.status}, documented {status}"
    assert np.array_equal(np.array(reply.outputs).view(np.uint64), np.array(outputs).view(np.uint64)), where


# Step -> what the host does to that step's inputs (t, h, u) or, for configure and reset, before it.
def _bad(index: int, value: float):
    def change(t: float, h: float, u: list[float]) -> tuple[float, float, list[float]]:
        v = list(u)
        v[index] = value
        return t, h, v

    return change


INPUT_EVENTS = {
    300: _bad(4, math.nan),  # a body rate NaN
    301: _bad(7, math.inf),  # the reference +Inf
    302: lambda t, h, u: (t, 0.0, u),  # h = 0
    303: lambda t, h, u: (t, -h, u),  # h < 0
    304: lambda t, h, u: (math.nan, h, u),  # t NaN
    305: _bad(0, SNAN),  # a signalling NaN: rejected by its bits, no floating-point operation on it
    306: _bad(16, -math.inf),  # the applied torque, unused with tau_source = 0, is still an input
    400: lambda t, h, u: (t, h, [*u[0:3], 1e308, 1e308, 1e308, *u[6:9], -1e308, -1e308, -1e308, *u[12:]]),  # overflow
}
CONFIGURE_EVENTS = {
    310: ({"k_Omega": 12.0}, (0.0, 0.0, 0.0)),  # tunable: taken
    320: ({"tau_source": 1}, (0.0, 0.0, 0.0)),  # fixed: refused
    330: ({"k_Theta": math.nan}, (0.0, 0.0, 0.0)),  # not finite: refused
    331: ({"k_Theta": -1.0}, (0.0, 0.0, 0.0)),  # out of range: refused
    332: ({"k_Omega": 9.0}, (math.nan, 0.0, 0.0)),  # the applied torque not finite: rejected
    450: ({"k_Omega": 11.0}, (0.0, 0.0, 0.0)),  # while FAILED: kept for the reset
}


@pytest.mark.parametrize("model", ["AdaptiveUSDEController", "RBFNNController"])
def test_flight_policy_in_the_middle_of_a_closed_loop(example, model: str) -> None:
    """Under QEMU, in the paper scenario's loop: non-finite inputs, h <= 0 and a signalling NaN are rejected with the
    outputs held and the loop goes on bit for bit as if the sample had not come; configure takes a tunable gain and
    refuses a fixed, a non-finite or an out-of-range one; an overflowing step is a FAULT with zero torque and every
    later step stays one, a configure then is kept, and reset starts a fresh controller with it; a refused init
    leaves the firmware answering FAULT until a good init. Every status and output is the documented one."""
    kind = CONTROLLERS[model]
    policy = Policy(model)
    plant, ref = QuadrotorCore(PlantParams()), ReferenceCore(ReferenceParams())
    h, seen = 0.001, {}
    with FirmwareProcess(example(model), M7) as fw:
        _same(fw.init(param_vector(kind)), (OK, policy.last), "init")
        for k in range(600):
            t = k * h
            if k in CONFIGURE_EVENTS:
                changes, applied = CONFIGURE_EVENTS[k]
                vector = fmu_param_vector(kind, {**policy.values, **changes})
                reply = fw.configure(vector, applied)
                _same(reply, policy.configure(changes, applied), f"configure at step {k}")
                seen[f"configure {k}"] = reply.status
            if k == 451:
                _same(fw.reset(), policy.start(), "reset")
            r, dr, ddr = ref.outputs()
            u = [*plant.x, *r, *dr, *ddr, 0.0, 0.0, 0.0]
            tt, hh, uu = INPUT_EVENTS.get(k, lambda *a: a)(t, h, u)
            reply = fw.step(tt, hh, uu)
            _same(reply, policy.step(tt, hh, uu), f"step {k}")
            seen[k] = reply.status
            plant.step(t, h, tuple(reply.outputs[0:3]))
            ref.t = t + h
        assert [seen[k] for k in range(300, 307)] == [REJECTED] * 7 and seen[299] == seen[307] == OK
        assert {seen[k] for k in range(400, 451)} == {FAULT} and {seen[k] for k in range(451, 600)} == {OK}
        assert [seen[f"configure {k}"] for k in CONFIGURE_EVENTS] == [OK, FAIL, FAIL, FAIL, REJECTED, OK]
        assert all(math.isfinite(x) for x in plant.x)
        assert max(abs(x) for x in plant.x[0:3]) < 0.5
        bad = fmu_param_vector(kind, {"k_Theta": math.nan})
        assert (fw.validate(bad).status, fw.validate(param_vector(kind)).status) == (FAIL, OK)
        assert fw.step(0.6, h, u).status == OK  # validate changed nothing
        assert fw.init(bad).status == FAIL
        assert (fw.step(0.6, h, u).status, fw.step(0.6, h, u).outputs) == (FAULT, ZEROS)
        assert fw.reset().status == FAIL  # a refused init leaves no parameters in use
        assert fw.init(param_vector(kind)).status == OK


def fmu_param_vector(kind, values: dict[str, float]) -> list[float]:
    """The flat parameter vector of `values` (the defaults elsewhere) in the firmware's index order."""
    from fmu_src.pil import param_vector as vector

    return vector(kind.parameter_groups, values)


# -- the floating-point environment --------------------------------------------------------------------------------

TRAPS = Path(__file__).resolve().parent / "flight_traps.py"


@pytest.fixture(scope="module")
def trap_library(tmp_path_factory) -> Path:
    """Every controller's flight API built for the host (gcc, the library's flags, no messages) with
    tests/c_host/trap_shim.c, which turns the traps on around every call: a shared library for ctypes."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc not found")
    tmp = tmp_path_factory.mktemp("traps")
    stage = tmp / "stage"
    sources = stage_library(stage, float32=False)
    shutil.copyfile(Path(__file__).resolve().parent / "c_host" / "trap_shim.c", stage / "trap_shim.c")
    lines = [f'#include "qc_{k.key}.h"\nSHIM({k.key}, {k.key.upper()})\n' for k in CONTROLLERS.values()]
    (stage / "trap_models.h").write_text("".join(lines))
    lib = tmp / "libtraps.so"
    cmd = ["gcc", *COMMON_CFLAGS, "-fPIC", "-shared", "-DQC_NO_MESSAGES", f"-I{stage}", "-o", str(lib)]
    subprocess.run([*cmd, *map(str, sources), str(stage / "trap_shim.c"), "-lm"], check=True, capture_output=True)
    return lib


def _trapped(lib: Path, model: str, seconds: float, events: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(TRAPS), str(lib), model, str(seconds), events], capture_output=True, text=True, cwd=ROOT
    )


@pytest.mark.parametrize("model", list(CONTROLLERS))
def test_a_build_that_traps_flies_and_rejects_non_finite_inputs_without_a_trap(trap_library: Path, model: str) -> None:
    """With the traps of invalid operation, division by zero and overflow on, 10 s of the paper scenario's loop run
    without one (the steps raise at most inexact and underflow), and a NaN, a signalling NaN and an -Inf input are
    rejected (tested by their bits, no floating-point operation on them) without a trap."""
    run = _trapped(trap_library, model, 10.0, "none")
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["statuses"] == {str(OK): 10000} and set(result["flags"]) <= {"inexact", "underflow"}, result
    run = _trapped(trap_library, model, 0.2, "inputs")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["statuses"] == {str(OK): 197, str(REJECTED): 3}


def test_an_overflowing_step_traps_in_a_build_that_traps(trap_library: Path) -> None:
    """The library does not mask the environment's traps: with overflow trapping on, the step whose arithmetic
    overflows (the inputs that make a FAULT without traps) ends the process with SIGFPE instead of returning."""
    run = _trapped(trap_library, "AdaptiveUSDEController", 0.2, "overflow")
    assert run.returncode == -signal.SIGFPE, (run.returncode, run.stdout, run.stderr)
