"""The embedded build (docs/embedded.md): the controllers' C API cross-compiled for Cortex-M7, Cortex-M4F and aarch64
Linux with the test firmware, run under QEMU: sizes, one estimator per image, messages optional, the closed loop bit
for bit against the Python core, exact and repeatable instruction counts, and clear errors from the emulator.

Without the toolchains and QEMU (Debian: gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm qemu-user
gcc-aarch64-linux-gnu libc6-dev-arm64-cross) these tests skip with the reason; in CI (.ci/run installs them and sets
QUADCOSIM_CI=1) they never skip."""

from __future__ import annotations

import dataclasses
import os
import subprocess

import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.fmus.target.build import build_firmware
from quadcosim.fmus.target.firmware import FirmwareProcess, TargetError
from quadcosim.fmus.target.loop import compare, param_vector, python_controller, run_loop, run_on_target
from quadcosim.fmus.target.targets import TARGETS

pytestmark = pytest.mark.integration

CI = os.environ.get("QUADCOSIM_CI") == "1"
STEPS = 2000  # 2 s of the paper scenario: the adaptive law, the USDE filters and the RBF network all active
# the paper's controller (sin, cos, exp in the law and the estimator) and the RBF network (exp at every step)
LOOP_MODELS = ("AdaptiveUSDEController", "RBFNNController")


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

    def get(model: str, tgt_name: str, messages: bool = False):
        require(tgt_name)
        key = (model, tgt_name, messages)
        if key not in cache:
            cache[key] = build_firmware(model, TARGETS[tgt_name], out / tgt_name, messages)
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
    assert {k: v for k, v in compare(run.rows, host).items() if v["differing"]} == {}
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
