"""The embedded build: a controller's C (the same cores as its native FMU, from `core_sources`, without any FMI layer)
with the test firmware, cross-compiled for a target, and what it occupies: flash, RAM and the linked files.

    python build_fmu.py --target cortex-m7        # every controller: without and with messages, float32

Each controller is linked with `--gc-sections` from objects compiled with `-ffunction-sections -fdata-sections`, so
it carries its own estimator only (checked: no function of another estimator is in its image) and no global state
of the cores (checked: the core objects put nothing in .data or .bss). The sizes come from the linker's map.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from dataclasses import asdict, dataclass
from pathlib import Path

from fmu_src.control.controllers import CONTROLLERS
from fmu_src.control.laws import N_IN, N_OUT

from ..catalog import PROJECT
from ..native import codegen
from ..native.build import core_sources
from ..native.common import NativeBuildError
from . import guarantees
from .targets import COMMON_CFLAGS, EXTRA_WARNINGS, TARGET_SRC, Target, target

TARGET_DIR = PROJECT / "build" / "target"  # <target>/<Model>.elf (no messages), <Model>-messages.elf, sizes.json
FIRMWARE_COMMON = ("qc_fw_main.c", "qc_fw_probe.c")
# Double only, not compiled in the float32 build: the plant's, the reference's, the sensor's and the actuator's cores
# (it builds the controllers), the realistic loop's (docs/realistic.md: simulation models, and an attitude estimator
# written in double, not qc_real) and the portable math (the float cores take the C library's sinf, cosf, expf, powf:
# qc_real.h).
DOUBLE_ONLY = (
    *("qc_quadrotor.c", "qc_reference.c", "qc_sensor.c", "qc_noise.c", "qc_actuator.c", "qc_math.c"),
    *("qc_multirotor.c", "qc_rotors.c", "qc_rotation.c", "qc_mixer.c", "qc_imu.c", "qc_attitude_estimator.c"),
)
# The native build's warnings and the static analysis's: every one an error.
WARNINGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror", *EXTRA_WARNINGS)
_MAP_LINE = re.compile(r"^\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$")


class TargetBuildError(NativeBuildError):
    """An embedded build failed (the target, the controller and the reason in the message)."""


@dataclass
class Sizes:
    """Bytes of one firmware image. flash: code and constants; ram: static data. `controller_*` counts the
    controller's own objects (the cores and qc_ctrl_<key>.c), `library_*` what libc, libm and libgcc add for them,
    `firmware_*` the test harness (start-up, channel, protocol). `instance` = sizeof(qc_ctrl_<key>), the memory the
    caller provides; `params` = sizeof(qc_ctrl_<key>_params)."""

    controller_flash: int
    library_flash: int
    firmware_flash: int
    controller_ram: int
    firmware_ram: int
    image_text: int  # what `size` reports for the whole image (text, data, bss without the stack region)
    image_data: int
    image_bss: int


def _run(cmd: list[str], cwd: Path, what: str) -> str:
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)
    except FileNotFoundError:
        raise TargetBuildError(f"{what}: {cmd[0]} is not installed") from None
    if proc.returncode != 0:
        raise TargetBuildError(f"{what}: {' '.join(cmd[:1])} failed:\n{(proc.stderr or proc.stdout).strip()}")
    return proc.stdout


def stage_firmware(model: str, stage: Path) -> list[str]:
    """The controller's C without any FMI layer (the cores of `core_sources` and its generated C API, from the registry)
    and the test firmware, flat in `stage`; the .c files of the controller to compile."""
    core_sources({}, stage)
    for kind in CONTROLLERS.values():  # every estimator core is compiled (the linker keeps this one's)
        for group in kind.parameter_groups:
            name, text = codegen.group_header(group)
            (stage / name).write_text(text)
    for name, text in codegen.controller_api(CONTROLLERS[model]).items():
        (stage / name).write_text(text)
    for f in TARGET_SRC.iterdir():
        if f.suffix in (".c", ".h", ".ld") and f.name != "qc_count_plugin.c":
            shutil.copyfile(f, stage / f.name)
    return sorted(p.name for p in stage.glob("qc_*.c") if not p.name.startswith("qc_fw_") and p.name != "qc_count_plugin.c")


def _sizes(map_text: str, size_out: str, core_objs: set[str], firmware_objs: set[str]) -> Sizes:
    """Flash and RAM per origin from the linker map (only the sections kept: the map after 'Linker script and memory
    map'); the image totals from `size`."""
    text = map_text.split("Linker script and memory map", 1)[-1]
    acc = {"controller_flash": 0, "library_flash": 0, "firmware_flash": 0, "controller_ram": 0, "firmware_ram": 0}
    pending: str | None = None
    for line in text.splitlines():
        head = re.match(r"^ (\.[^\s]+)(.*)$", line)
        if head:
            pending = head.group(1)
            rest = head.group(2)
            if not rest.strip():
                continue
            line = rest
        m = _MAP_LINE.match(line)
        if not m or pending is None:
            continue
        section, size, origin = pending, int(m.group(2), 16), m.group(3).strip()
        pending = None
        if size == 0 or int(m.group(1), 16) == 0 and section.startswith(".debug"):
            continue
        obj = Path(origin.split("(")[0]).name
        constant = section.startswith((".text", ".rodata", ".data.rel.ro"))  # (.data.rel.ro: constants relocated once)
        is_ram = not constant and (section.startswith((".data", ".bss", ".tbss", ".tdata")) or section == "COMMON")
        is_flash = constant or section.startswith(".data")
        if not (is_ram or is_flash):
            continue
        who = "controller" if obj in core_objs else "firmware" if obj in firmware_objs else "library"
        if is_flash:
            acc[f"{who}_flash" if who != "library" else "library_flash"] += size
        if is_ram and who != "library":
            acc[f"{who}_ram"] += size
    fields = size_out.splitlines()[-1].split()
    return Sizes(**acc, image_text=int(fields[0]), image_data=int(fields[1]), image_bss=int(fields[2]))


def _check_own_estimator(model: str, nm_out: str, what: str) -> None:
    """The image holds no function of another controller's estimator (qc_<estimator>_...)."""
    mine = codegen.own_core(CONTROLLERS[model])
    others = {codegen.own_core(k) for k in CONTROLLERS.values()} - {mine}
    names = {line.split()[-1] for line in nm_out.splitlines() if line.strip()}
    foreign = sorted(n for n in names for o in others if n.startswith(f"qc_{o}_") and not n.startswith(f"qc_{mine}_"))
    if foreign:
        raise TargetBuildError(f"{what}: linked the functions of another estimator: {', '.join(foreign[:5])}")


def check_flight_image(tgt: Target, stage: Path, core_objs: list[str], elf: Path, nm_out: str, what: str) -> None:
    """Refuse an image without messages that breaks a guarantee of guarantees.py: a core calling outside the allowed
    C library functions, a message literal of a core in an object or the image, or (bare metal) a symbol of a
    forbidden family anywhere in the image."""
    nm = tgt.cc.replace("gcc", "nm")
    objs = [f"obj/{o}" for o in core_objs]
    undefined = guarantees.undefined_by_object(_run([nm, "-u", *objs], stage, f"{what}: nm -u"))
    defined = guarantees.defined_symbols(_run([nm, *objs], stage, f"{what}: nm"))
    problems = guarantees.foreign_references(undefined, defined)
    sources = [f for f in sorted(stage.glob("qc_*.[ch]")) if not f.name.startswith("qc_fw_")]
    literals = guarantees.message_literals(sources)
    for obj in objs:
        problems += [f"{Path(obj).name} holds the message text {s!r}" for s in guarantees.literals_in(stage / obj, literals)]
    if tgt.bare_metal:  # (a Linux program's C library has texts of its own: "offset", "delay")
        problems += [f"the image holds the message text {s!r}" for s in guarantees.literals_in(elf, literals)]
        problems += [f"the image links {s}" for s in guarantees.forbidden_in_image(nm_out, (stage / "image.map").read_text())]
    if problems:
        raise TargetBuildError(f"{what}: without messages, {guarantees.summary(problems)}")


@dataclass
class Firmware:
    """A built test firmware: its image and sizes."""

    model: str
    target: str
    messages: bool
    elf: Path
    sizes: Sizes


def build_firmware(model: str, tgt: Target, out_dir: Path, messages: bool = False, float32: bool = False) -> Firmware:
    """Build `out_dir`/<model>.elf (<model>-messages.elf, <model>-float32.elf) for `tgt`: the controller through its
    C API served by the test firmware (native/target/qc_fw_main.c); `float32`: the cores' real type is float
    (qc_real.h; no messages)."""
    if model not in CONTROLLERS:
        raise TargetBuildError(f"{model}: not a controller of the registry ({', '.join(CONTROLLERS)})")
    if messages and float32:
        raise TargetBuildError(f"{model}: the float32 build has no messages (qc_real.h)")
    what = f"{model} ({tgt.name}{', messages' if messages else ''}{', float32' if float32 else ''})"
    missing = tgt.missing_tools()
    if missing:
        raise TargetBuildError(f"{what}: {', '.join(missing)} not found; on Debian or Ubuntu: {tgt.install_hint()}")
    kind = CONTROLLERS[model]
    out_dir.mkdir(parents=True, exist_ok=True)
    name = f"{model}{'-messages' if messages else ''}{'-float32' if float32 else ''}"
    stage = out_dir / f".{name}"
    shutil.rmtree(stage, ignore_errors=True)
    c_files = [c for c in stage_firmware(model, stage) if not (float32 and c in DOUBLE_ONLY)]
    (stage / "obj").mkdir()
    defines = [f"-DQC_CTRL=qc_ctrl_{kind.key}", f'-DQC_CTRL_HEADER="qc_ctrl_{kind.key}.h"']
    # The sizes of its step's inputs and of its outputs (the standard ones, then its law's own: laws.py).
    defines += [f"-DQC_CTRL_N_IN={N_IN + len(kind.law.inputs)}", f"-DQC_CTRL_N_OUT={N_OUT + len(kind.law.outputs)}"]
    if not messages:
        defines.append("-DQC_NO_MESSAGES")
    if float32:
        defines += ["-DQC_FLOAT32", "-fsingle-precision-constant"]
    sources = [*c_files, *FIRMWARE_COMMON, *tgt.firmware_sources]
    _run(  # one compiler run for every file (in obj/, each object named after its source)
        [tgt.cc, *COMMON_CFLAGS, *tgt.cflags, *WARNINGS, *defines, "-I..", "-c", *[f"../{c}" for c in sources]],
        stage / "obj",
        f"{what}: compiling",
    )
    extra = ["-u", "_printf_float"] if messages and "--specs=nano.specs" in tgt.ldflags else []
    elf = out_dir / f"{name}.elf"
    objs = [f"obj/{c[:-2]}.o" for c in sources]
    _run(
        [tgt.cc, *tgt.cflags, *tgt.ldflags, *extra, "-Wl,-Map=image.map", "-o", str(elf), *objs, "-lm"], stage, f"{what}: linking"
    )
    nm_out = _run([tgt.cc.replace("gcc", "nm"), str(elf)], stage, f"{what}: nm")
    _check_own_estimator(model, nm_out, what)
    core_objs = {f"{c[:-2]}.o" for c in c_files}
    if not messages:
        check_flight_image(tgt, stage, sorted(core_objs), elf, nm_out, what)
    sizes = _sizes(
        (stage / "image.map").read_text(),
        _run([tgt.size_tool, str(elf)], stage, f"{what}: size"),
        core_objs,
        {f"{c[:-2]}.o" for c in (*FIRMWARE_COMMON, *tgt.firmware_sources)},
    )
    if sizes.controller_ram:
        raise TargetBuildError(f"{what}: the cores put {sizes.controller_ram} bytes in .data/.bss (global state)")
    shutil.rmtree(stage)
    return Firmware(model, tgt.name, messages, elf, sizes)


def build_target(name: str, out_root: Path = TARGET_DIR, models: list[str] | None = None) -> list[Firmware]:
    """Every controller (or `models`) for target `name`, without and with messages and as float32, into
    `out_root`/<name>/, and their
    sizes into `out_root`/<name>/sizes.json (one entry per image, kept across builds)."""
    try:
        tgt = target(name)
    except ValueError as exc:
        raise TargetBuildError(str(exc)) from None
    out = out_root / name
    variants = ((False, False), (True, False), (False, True))  # (messages, float32)
    built = [build_firmware(m, tgt, out, msg, f32) for m in (models or list(CONTROLLERS)) for msg, f32 in variants]
    path = out / "sizes.json"
    try:
        table = json.loads(path.read_text())  # the images built before, updated with these
    except (OSError, ValueError):
        table = {}
    table.update({fw.elf.stem: asdict(fw.sizes) for fw in built})
    path.write_text(json.dumps(table, indent=1) + "\n")
    return built
