"""The embedded build (docs/embedded.md): the controllers' C API cross-compiled for Cortex-M7, Cortex-M4F and aarch64
Linux with the test firmware, run under QEMU: sizes, one estimator per image, messages optional, the closed loop bit
for bit against the Python core, exact and repeatable instruction counts, clear errors from the emulator; and the
processor-in-the-loop FMU in our master.

Without the toolchains and QEMU (Debian: gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm qemu-user
gcc-aarch64-linux-gnu libc6-dev-arm64-cross) these tests skip with the reason; in CI (.ci/run installs them and sets
QUADCOSIM_CI=1) they never skip."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.cosim import scenario as S
from quadcosim.errors import InitializationError
from quadcosim.fmus.embedded.build import TargetBuildError, build_firmware
from quadcosim.fmus.embedded.firmware import FirmwareProcess, TargetError
from quadcosim.fmus.embedded.guarantees import family
from quadcosim.fmus.embedded.library import ENTRY_POINTS, build_library
from quadcosim.fmus.embedded.loop import (
    compare,
    float32_effect,
    param_vector,
    python_controller,
    run_loop,
    run_on_target,
    signals,
)
from quadcosim.fmus.embedded.pil import build_pil
from quadcosim.fmus.embedded.targets import TARGETS

pytestmark = pytest.mark.integration

CI = os.environ.get("QUADCOSIM_CI") == "1"
STEPS = 2000  # 2 s of the paper scenario: the adaptive law, the USDE filters and the RBF network all active
# the paper's controller (sin, cos, exp in the law and the estimator), the RBF network (exp at every step) and the
# three laws that fly (each its own law: quaternions, atan2 and sqrt, Butterworth filters, rotation matrices)
LOOP_MODELS = ("AdaptiveUSDEController", "RBFNNController", "CascadePIDController", "INDIController", "GeometricController")


def require(tgt_name: str) -> None:
    """Skip with the reason when a tool of the target is missing; in CI that is a failure."""
    missing = TARGETS[tgt_name].missing_tools()
    if missing:
        why = f"{tgt_name}: {', '.join(missing)} not installed ({TARGETS[tgt_name].install_hint()})"
        if CI:
            pytest.fail(f"{why}: .ci/run should have installed it")
        pytest.skip(why)


@pytest.fixture(scope="module")
def firmware(tmp_path_factory):
    """Build (once per module) the test firmware of a controller for a target, with or without messages."""
    out = tmp_path_factory.mktemp("target")
    cache: dict[tuple[str, str, bool], object] = {}

    def get(model: str, tgt_name: str, messages: bool = False, float32: bool = False):
        require(tgt_name)
        key = (model, tgt_name, messages, float32)
        if key not in cache:
            cache[key] = build_firmware(model, TARGETS[tgt_name], out / tgt_name, messages, float32)
        return cache[key]

    return get


@pytest.mark.parametrize("tgt_name", list(TARGETS))
def test_each_image_links_its_own_estimator_only_and_no_global_state(firmware, tgt_name: str) -> None:
    """The adaptive-USDE image holds the adaptive and USDE cores and no function of the ESO or the RBF network, and
    the cores put nothing in .data or .bss (the builder refuses otherwise; nm shows it independently)."""
    fw = firmware("AdaptiveUSDEController", tgt_name)
    nm = subprocess.run(
        [TARGETS[tgt_name].cc.replace("gcc", "nm"), str(fw.elf)], capture_output=True, text=True, check=True
    ).stdout
    names = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    assert "qc_ctrl_adaptive_usde_step" in names and "qc_adaptive_usde_estimator_advance" in names
    assert not [n for n in names if n.startswith(("qc_eso_", "qc_rbf_"))]
    assert fw.sizes.controller_ram == 0


def test_adaptive_usde_fits_16_kb_flash_and_2_kb_ram_on_the_m7(firmware) -> None:
    """Without messages the paper's controller on the Cortex-M7 needs at most 16 KB of flash (its code and constants
    with what it takes from the C library) and 2 KB of RAM (its instance and the deepest stack of a step)."""
    fw = firmware("AdaptiveUSDEController", "cortex-m7")
    assert fw.sizes.controller_flash + fw.sizes.library_flash <= 16 * 1024, fw.sizes
    recorded = json.loads(FIGURES.read_text())["sizes"]["cortex-m7"]["AdaptiveUSDEController"]
    assert dataclasses.asdict(fw.sizes) == recorded, "docs/embedded-figures.json is stale: see its module's docstring"
    run = run_on_target("AdaptiveUSDEController", TARGETS["cortex-m7"], fw.elf, 50)
    assert run.instance_bytes + run.stack_bytes <= 2048, (run.instance_bytes, run.stack_bytes)


def test_messages_compiled_out_keep_the_status_and_drop_the_text(firmware) -> None:
    """A parameter the controller refuses fails init in both builds; with messages the text is the Python core's,
    without (QC_NO_MESSAGES) it is empty and the image is smaller."""
    kind = CONTROLLERS["AdaptiveUSDEController"]
    params = param_vector(kind)
    params[0] = -1.0  # k_Theta, the first gain: must be > 0
    with pytest.raises(ValueError) as expected:
        kind.build({"k_Theta": -1.0})
    texts = {}
    for messages in (False, True):
        fw = firmware("AdaptiveUSDEController", "cortex-m7", messages)
        with FirmwareProcess(fw.elf, TARGETS["cortex-m7"]) as proc:
            reply = proc.init(params)
        assert reply.status == -1
        texts[messages] = reply.text
    assert texts == {False: "", True: str(expected.value)}
    assert (
        firmware("AdaptiveUSDEController", "cortex-m7").sizes.image_text
        < firmware("AdaptiveUSDEController", "cortex-m7", True).sizes.image_text
    )


@pytest.mark.parametrize("tgt_name", list(TARGETS))
@pytest.mark.parametrize("model", LOOP_MODELS)
def test_closed_loop_on_the_target_equals_the_host_bit_for_bit(firmware, tgt_name: str, model: str) -> None:
    """The paper scenario's loop with the controller in the firmware under QEMU equals the loop with its Python core
    (which the native FMUs equal) in every signal at every step: the portable math gives the same doubles on the
    Cortex-M7's FPU, on the Cortex-M4F's software doubles and on aarch64."""
    fw = firmware(model, tgt_name)
    run = run_on_target(model, TARGETS[tgt_name], fw.elf, STEPS)
    host = run_loop(python_controller(CONTROLLERS[model]), STEPS)
    names = signals(CONTROLLERS[model])  # the test firmware sends a law's own outputs after the 12 standard ones
    assert run.rows.shape == host.shape == (STEPS, len(names))
    assert {k: v for k, v in compare(run.rows, host, names).items() if v["differing"]} == {}
    assert len(run.counts) == STEPS and min(run.counts) > 100


def test_instruction_counts_are_exact_and_repeat(firmware) -> None:
    """Two runs of the same firmware on the same inputs count the same instructions at every step."""
    fw = firmware("AdaptiveUSDEController", "cortex-m4f")
    a = run_on_target("AdaptiveUSDEController", TARGETS["cortex-m4f"], fw.elf, 200)
    b = run_on_target("AdaptiveUSDEController", TARGETS["cortex-m4f"], fw.elf, 200)
    assert a.counts == b.counts


def test_a_missing_emulator_a_stall_and_a_crash_are_clear_errors(firmware) -> None:
    """No emulator, an emulator that never answers (started halted) and a firmware that ends mid-exchange each raise a
    TargetError naming what happened, within the timeout, never a hang."""
    fw = firmware("ESOController", "cortex-m7")
    m7 = TARGETS["cortex-m7"]
    with pytest.raises(TargetError, match="not installed"):
        FirmwareProcess(fw.elf, dataclasses.replace(m7, emulator=("qemu-system-none",)))
    with pytest.raises(TargetError, match=r"did not open its channel within 1\.0 s|no answer within 1\.0 s"):
        FirmwareProcess(fw.elf, dataclasses.replace(m7, emulator=(*m7.emulator, "-S")), timeout=1.0)
    with FirmwareProcess(fw.elf, m7) as proc:
        proc._send(b"?", "an unknown command")  # the firmware answers an unknown command by exiting with status 4
        with pytest.raises(TargetError, match="ended during the step at t = 0.0 s with status 4"):
            proc.step(0.0, 0.001, [0.0] * 18)


# -- processor-in-the-loop FMUs ---------------------------------------------------------------------------------

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper.toml"
FIGURES = Path(__file__).resolve().parent.parent / "docs" / "embedded-figures.json"  # the record of docs/embedded.md


@pytest.fixture(scope="module")
def pil_kind(native_dir: Path, tmp_path_factory):
    """A complete kind folder per target (built once per module): the PIL FMU of the paper's controller beside the
    native FMI 2 plant and reference."""
    cache: dict[str, Path] = {}

    def get(tgt_name: str) -> Path:
        require(tgt_name)
        if tgt_name not in cache:
            out = tmp_path_factory.mktemp(f"pil-{tgt_name}")
            build_pil("AdaptiveUSDEController", tgt_name, out)
            for model in ("QuadrotorPlant", "AttitudeReference"):
                shutil.copyfile(native_dir / "fmi2" / f"{model}.fmu", out / f"{model}.fmu")
            cache[tgt_name] = out
        return cache[tgt_name]

    return get


@pytest.fixture
def pil_dir(pil_kind) -> Path:
    """The Cortex-M7's kind folder."""
    return pil_kind("cortex-m7")


def _paper(fmu_dir: Path, stop: float) -> S.Scenario:
    return S.load(PAPER, fmu_dir).with_settings(stop=stop)


def test_pil_fmu_validates_and_declares_no_fmu_state(pil_dir: Path) -> None:
    """The PIL FMU passes fmpy validate with zero problems, carries its firmware and command line in resources/, and
    its model description says it cannot get or set its FMU state (that lives in the emulated target)."""
    from fmpy.validation import validate_fmu

    fmu = pil_dir / "AdaptiveUSDEController.fmu"
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as zf:
        names = set(zf.namelist())
        md = zf.read("modelDescription.xml").decode()
        spec = json.loads(zf.read("resources/pil.json"))
    assert {"resources/firmware.elf", "resources/pil.json"} <= names
    assert spec["emulator"][0] == "qemu-system-arm" and spec["target"] == "cortex-m7"
    assert 'canGetAndSetFMUstate="false"' in md


@pytest.mark.parametrize("tgt_name", list(TARGETS))
def test_pil_closed_loop_equals_the_native_one_bit_for_bit(pil_kind, native_dir: Path, tgt_name: str) -> None:
    """The paper scenario through our master with the controller's PIL FMU (the target under QEMU) records the same
    doubles in every column and row as with the native FMI 2 controller."""
    pil = _paper(pil_kind(tgt_name), 1.0).master().run()
    native = _paper(native_dir / "fmi2", 1.0).master().run()
    assert pil.error is None and native.error is None, (pil.error, native.error)
    assert [c.name for c in pil.columns] == [c.name for c in native.columns]
    assert pil.rows == native.rows == 1000
    assert np.array_equal(pil.data.view(np.uint64), native.data.view(np.uint64))


FLYING = ("CascadePIDController", "INDIController", "GeometricController")


def test_pil_fmus_of_the_laws_that_fly_equal_the_native_ones_bit_for_bit(native_dir: Path, tmp_path: Path) -> None:
    """The paper scenario of each law that flies (scenarios/paper_<key>.toml) with its PIL FMU on the Cortex-M7
    records the native FMI 2 loop's doubles in every column, the law's own outputs included (the test firmware sends
    them after the 12 standard ones), and a law without the applied-torque inputs steps without them."""
    require("cortex-m7")
    for model in ("QuadrotorPlant", "AttitudeReference"):
        shutil.copyfile(native_dir / "fmi2" / f"{model}.fmu", tmp_path / f"{model}.fmu")
    for model in FLYING:
        build_pil(model, "cortex-m7", tmp_path)
        path = PAPER.with_name(f"paper_{CONTROLLERS[model].key}.toml")
        pil = S.load(path, tmp_path).with_settings(stop=0.5).master().run()
        native = S.load(path, native_dir / "fmi2").with_settings(stop=0.5).master().run()
        assert pil.error is None and native.error is None, (model, pil.error, native.error)
        own = {f"controller.{v.name}" for v in CONTROLLERS[model].law.outputs}
        assert own and own <= {c.name for c in pil.columns}, (model, own)
        assert [c.name for c in pil.columns] == [c.name for c in native.columns] and pil.rows == native.rows == 500
        assert np.array_equal(pil.data.view(np.uint64), native.data.view(np.uint64)), model


def _with_spec(src: Path, dest: Path, **changes) -> None:
    """A copy of the PIL FMU at `src` whose resources/pil.json has `changes`."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/pil.json":
                data = json.dumps({**json.loads(data), **changes}).encode()
            zout.writestr(item, data)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"emulator": ["qemu-system-none"]}, "the emulator qemu-system-none is not installed"),
        ({"firmware": "missing.elf"}, "no firmware at"),
        ({"emulator": ["qemu-system-arm", "-M", "mps2-an500", "-S", "-display", "none"], "timeout_s": 1.0}, "within 1.0 s"),
    ],
)
def test_pil_fmu_start_up_failures_are_clear_fmi_errors(pil_dir: Path, tmp_path: Path, changes: dict, message: str) -> None:
    """A missing emulator, a missing firmware and an emulator that never answers (started halted) each fail the run at
    initialization with a message naming the cause, within the timeout: never a hang."""
    folder = tmp_path / "kind"
    shutil.copytree(pil_dir, folder)
    _with_spec(pil_dir / "AdaptiveUSDEController.fmu", folder / "AdaptiveUSDEController.fmu", **changes)
    with pytest.raises(InitializationError) as refused:
        _paper(folder, 0.01).master().run()
    assert "fmi2ExitInitializationMode failed: PilError" in str(refused.value)
    assert message in str(refused.value)


def test_cost_verdict_follows_the_instruction_counts_per_target() -> None:
    """The report's cost verdict is read from the instruction counts of each target: the USDE cheaper than both on
    one target holds, dearer than the ESO on the other holds only against the RBF network."""
    from quadcosim.study.findings import instruction_verdict

    counts = {
        "cortex-m7": {"USDEController": {"mean": 700.0}, "ESOController": {"mean": 750.0}, "RBFNNController": {"mean": 2000.0}},
        "cortex-m4f": {
            "USDEController": {"mean": 13000.0},
            "ESOController": {"mean": 12500.0},
            "RBFNNController": {"mean": 27000.0},
        },
    }
    text = instruction_verdict(counts, "counted")
    assert "on the cortex-m7 it holds (700 vs 750 and 2000 instructions)" in text
    assert "on the cortex-m4f it holds against RBFNN but not ESO (13000 vs 12500 and 27000 instructions)" in text


def test_float32_build_stays_close_to_double_and_runs_far_fewer_instructions_on_the_m4f(firmware) -> None:
    """The float32 build (qc_real = float, the same sources) of the paper's controller on the Cortex-M4F: no double
    arithmetic left in its step (only conversions at the API), a closed loop within 1e-3 N.m of the double one over
    2 s, and at most a fifth of the double build's instructions per step."""
    m4f = TARGETS["cortex-m4f"]
    f32 = firmware("AdaptiveUSDEController", "cortex-m4f", float32=True)
    dump = subprocess.run(["arm-none-eabi-objdump", "-d", str(f32.elf)], capture_output=True, text=True, check=True).stdout
    called = {line.split("<")[-1].rstrip(">") for line in dump.splitlines() if "bl\t" in line and "<__aeabi_d" in line}
    assert called <= {"__aeabi_d2f"}, called
    effect = float32_effect("AdaptiveUSDEController", m4f, f32.elf, STEPS)
    assert effect["max_abs_tau_difference_Nm"] < 1e-3
    double = run_on_target("AdaptiveUSDEController", m4f, firmware("AdaptiveUSDEController", "cortex-m4f").elf, 200)
    assert effect["instructions_per_step"]["mean"] * 5 < double.count_summary()["mean"]


# -- the flight guarantees of a no-messages image ---------------------------------------------------------------

TAMPERED_CALL = '\nint qc_tamper_with_rbf(char *b);\nint qc_tamper_with_rbf(char *b) { return snprintf(b, 8, "%d", 1); }\n'


def _tampered(monkeypatch, change) -> None:
    """build_firmware's stage with `change(stage)` applied to the staged cores before they are compiled."""
    import quadcosim.fmus.embedded.build as B

    original = B.stage_firmware

    def stage(model: str, folder: Path) -> list[str]:
        original(model, folder)
        change(folder)
        return sorted(p.name for p in folder.glob("qc_*.c") if not p.name.startswith("qc_fw_") and p.name != "qc_count_plugin.c")

    monkeypatch.setattr(B, "stage_firmware", stage)


def _reach_snprintf(folder: Path) -> None:
    """The RBF network's step formats a number (what qc_pymath.h's snprintf did before the messages switch)."""
    src = folder / "qc_rbfnn.c"
    text = src.read_text().replace('#include "qc_rbfnn.h"', '#include "qc_rbfnn.h"\n#include <stdio.h>', 1)
    formats = '    char b[8];\n    (void)snprintf(b, sizeof b, "%d", (int)acc[0]);\n    acc[0] += b[0];\n'
    text = text.replace("    memcpy(out, acc, sizeof acc);", formats + "    memcpy(out, acc, sizeof acc);")
    src.write_text(text)


def _estimator_formats(folder: Path) -> None:
    """The realistic loop's attitude estimator core formats a number (its object is checked as every core's is)."""
    src = folder / "qc_attitude_estimator.c"
    tamper = "\n#include <stdio.h>\nint qc_attitude_estimator_tamper(char *b);\n"
    tamper += 'int qc_attitude_estimator_tamper(char *b) { return snprintf(b, 8, "%d", 1); }\n'
    src.write_text(src.read_text() + tamper)


def _estimator_says(folder: Path) -> None:
    """The attitude estimator core keeps a message text in the no-messages build."""
    src = folder / "qc_attitude_estimator.c"
    tamper = "\nconst char *qc_attitude_estimator_tamper(void);\n"
    tamper += 'const char *qc_attitude_estimator_tamper(void) { return "the estimator diverged"; }\n'
    src.write_text(src.read_text() + tamper)


@pytest.mark.parametrize(
    ("tgt_name", "change", "refusal"),
    [
        ("cortex-m7", _reach_snprintf, r"qc_rbfnn\.o calls snprintf \(formatting\).*the image links snprintf \(formatting, in "
         r"libc_nano\.a\(lib_a-snprintf\.o\), pulled in by qc_rbfnn\.o \(snprintf\)\)"),
        ("aarch64-linux", _reach_snprintf, r"qc_rbfnn\.o calls snprintf \(formatting\)"),
        ("cortex-m4f", lambda d: (d / "qc_tamper.c").write_text(
            '#include <stdlib.h>\nvoid *qc_tamper(void);\nvoid *qc_tamper(void) { return malloc(8); }\n'),
         r"qc_tamper\.o calls malloc \(heap\)"),
        ("cortex-m7", lambda d: (d / "qc_tamper.c").write_text(
            'const char *qc_tamper(void);\nconst char *qc_tamper(void) { return "a message left in the image"; }\n'),
         r"qc_tamper\.o holds the message text 'a message left in the image'"),
        ("cortex-m7", lambda d: (d / "qc_tamper.c").write_text(
            '#include <stdlib.h>\nvoid qc_tamper(void);\nvoid qc_tamper(void) { exit(1); }\n'),
         r"qc_tamper\.o calls exit \(exit\)"),
        ("cortex-m7", _estimator_formats, r"qc_attitude_estimator\.o calls snprintf \(formatting\)"),
        ("cortex-m7", _estimator_says, r"qc_attitude_estimator\.o holds the message text 'the estimator diverged'"),
    ],
)  # fmt: skip
def test_a_tampered_core_is_refused_naming_what_it_links(monkeypatch, tmp_path: Path, tgt_name, change, refusal) -> None:
    """A core that formats in a step (the RBF network's snprintf before the messages switch), a new core file that
    allocates, keeps a message text or exits (found because the build compiles every core it finds), and the realistic
    loop's attitude estimator core formatting or keeping a message, are each refused by the no-messages build, naming
    the object, the symbol, its family and (bare metal) what pulled it in; the build with messages is allowed to
    format."""
    require(tgt_name)
    _tampered(monkeypatch, change)
    with pytest.raises(TargetBuildError, match=refusal):
        build_firmware("RBFNNController", TARGETS[tgt_name], tmp_path)
    if change is _reach_snprintf:
        assert build_firmware("RBFNNController", TARGETS[tgt_name], tmp_path, messages=True).elf.is_file()


@pytest.mark.parametrize("tgt_name", list(TARGETS))
@pytest.mark.parametrize("float32", [False, True], ids=["double", "float32"])
def test_every_controllers_library_meets_the_flight_guarantees(tmp_path: Path, tgt_name: str, float32: bool) -> None:
    """The delivered library of every controller, on every target, in double and float32, builds: its objects call
    only the allowed C library functions and hold no message text, and on bare metal each archive linked with all its
    entry points defines no formatting, heap, exit or file I/O symbol (the build refuses otherwise; nm agrees); every
    entry point of its flight API has a worst-case stack (stack.json)."""
    require(tgt_name)
    tgt = TARGETS[tgt_name]
    lib = build_library(tgt, tmp_path, float32)
    assert set(lib.archives) == {k.key for k in CONTROLLERS.values()}
    bounds = json.loads((lib.prefix / "stack.json").read_text())  # and every entry point has a stack bound
    recorded = json.loads(FIGURES.read_text())["stack"][tgt_name]["float32" if float32 else "double"]
    assert bounds == recorded, "docs/embedded-figures.json's stack bounds are stale: see its module's docstring"
    assert {k: set(v) for k, v in bounds.items()} == {k.key: set(ENTRY_POINTS) for k in CONTROLLERS.values()}
    assert all(b["path"][0] == f"qc_{k}_{e}" and b["bytes"] > 0 for k, v in bounds.items() for e, b in v.items() if e == "step")
    if tgt.bare_metal:
        for image in sorted((lib.prefix / "image").glob("*.elf")):
            nm = subprocess.run([tgt.cc.replace("gcc", "nm"), str(image)], capture_output=True, text=True, check=True).stdout
            assert not [line for line in nm.splitlines() if family(line.split()[-1])], image.name
