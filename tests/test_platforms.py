"""The native FMUs compute the same doubles on every platform they carry a binary for.

One C host (tests/c_host/platform_loop.c) runs the closed loop (plant, reference and a controller: 5 s of
the paper scenario with the inertia switch moved to 2.5 s) over the Linux x86_64 binaries natively, the
Windows x86_64 ones under wine and the aarch64 Linux ones under qemu-user, FMI 2 and FMI 3, and every
signal of every row equals our master over the Python FMUs bit for bit. The binaries the FMUs carry are read
against docs/platforms.md (folders, CPUs and slices, exports, minimum macOS, libraries, glibc versions), with
LLVM's tools as a second reader where they read the format, and crafted binaries show that the build's checks
refuse. The portable math alone runs under wine, qemu-aarch64 and qemu-arm (32-bit Arm, soft and VFP doubles).

Outside CI, a platform whose runner, compiler or reader is missing (wine; qemu-user and Debian's aarch64 C
library; zig; llvm) is skipped with the reason; in CI (.ci/run installs them and sets QUADCOSIM_CI=1) nothing
skips.
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from quadcosim.cosim import scenario as S
from quadcosim.fmus.native import (
    MACHO_LINKER_SYMBOLS,
    NativeBuildError,
    build_native,
    check_binary,
    elf_machine,
    expected_exports,
    fmi_headers_dir,
    glibc_needs,
    macho_exports,
    macho_libraries,
    macho_min_macos,
    macho_slices,
    pe_exports,
    pe_imports,
    universal_macho,
    zig_cc,
)

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parent.parent
HOST = ROOT / "tests" / "c_host" / "platform_loop.c"
CI = os.environ.get("QUADCOSIM_CI") == "1"
STOP = 5.0
T_SWITCH = 2.5  # the inertia switch inside the run
# the paper's controller (backstepping, USDE, adaptive law: sin, cos, exp), the RBF network (exp, x^2), the ESO
CONTROLLERS = ("AdaptiveUSDEController", "RBFNNController", "ESOController")
MODELS = ("QuadrotorPlant", "AttitudeReference", *CONTROLLERS)
ROLE_ORDER = {"controller": 0, "plant": 1, "reference": 2}  # Gauss-Seidel, as the master steps them
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")  # Debian's libc6-arm64-cross: the C library qemu-aarch64 runs with

# (platform label, FMI version, binaries folder, library suffix, host): every binary a native FMU carries that
# something here can run
RUNS = [
    ("linux-x86_64", 2, "linux64", ".so", "native"),
    ("linux-x86_64", 3, "x86_64-linux", ".so", "native"),
    ("windows-x86_64", 2, "win64", ".dll", "wine"),
    ("windows-x86_64", 3, "x86_64-windows", ".dll", "wine"),
    ("linux-aarch64", 3, "aarch64-linux", ".so", "qemu"),
]


def require(ok: bool, why: str) -> None:
    """Skip with the reason outside CI; in CI a missing tool is a failure (.ci/run installs every one)."""
    if not ok:
        if CI:
            pytest.fail(f"{why}: .ci/run should have installed it")
        pytest.skip(why)


@pytest.fixture(scope="module")
def platform_fmus(fmu_dir: Path, tmp_path_factory) -> Path:
    """The native FMUs of MODELS with every cross-built binary (zig): <dir>/fmi2 and <dir>/fmi3."""
    require(zig_cc() is not None, "zig is not installed (pip install ziglang): no binaries for other platforms")
    out = tmp_path_factory.mktemp("platform_fmus")
    for model in MODELS:
        for version in (2, 3):
            build_native(model, version, out / f"fmi{version}", fmu_dir / f"{model}.fmu", validate=False, cross=True)
    return out


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> dict[str, list[str]]:
    """platform_loop.c compiled for each host: {host: the command that runs it}."""
    out = tmp_path_factory.mktemp("platform_hosts")
    flags = [
        "-std=c99",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Werror",
        "-isystem",
        str(fmi_headers_dir()),
    ]  # (the standard headers: not ours to warn about)
    made: dict[str, list[str]] = {}
    gcc = shutil.which("gcc")
    if gcc is not None:
        subprocess.run([gcc, *flags, str(HOST), "-o", str(out / "loop"), "-ldl"], check=True, capture_output=True, text=True)
        made["native"] = [str(out / "loop")]
    zig = zig_cc()
    if zig is not None:
        for target, exe, libs in (("x86_64-windows-gnu", "loop.exe", []), ("aarch64-linux-gnu.2.17", "loop_aarch64", ["-ldl"])):
            run = subprocess.run(
                [*zig, "-target", target, *flags, str(HOST), "-o", str(out / exe), *libs], capture_output=True, text=True
            )
            assert run.returncode == 0, f"zig cc -target {target}: {run.stderr}"
        made["wine"] = ["wine", str(out / "loop.exe")]
        made["qemu"] = ["qemu-aarch64", "-L", str(AARCH64_SYSROOT), str(out / "loop_aarch64")]
    return made


def runner_missing(host: str) -> str | None:
    """Why `host` cannot run here, or None."""
    if host == "native":
        return None if shutil.which("gcc") else "gcc is not on PATH"
    if host == "wine":
        return None if shutil.which("wine") else "wine is not installed (Debian: apt-get install wine wine64)"
    if shutil.which("qemu-aarch64") is None:
        return "qemu-aarch64 is not installed (Debian: apt-get install qemu-user)"
    if not (AARCH64_SYSROOT / "lib" / "ld-linux-aarch64.so.1").exists():
        return f"no aarch64 C library in {AARCH64_SYSROOT} (Debian: apt-get install libc6-arm64-cross)"
    return None


def scenario(controller: str, fmu_dir: Path) -> S.Scenario:
    """The paper scenario with `controller`, STOP seconds long, the inertia switch at T_SWITCH."""
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir).with_settings(stop=STOP)
    ctrl = sc.controller
    ctrl.model = controller
    ctrl.fmu = fmu_dir / f"{controller}.fmu"
    sc.role("plant").parameters["t_switch"] = T_SWITCH
    return sc


@pytest.fixture(scope="module")
def python_runs(fmu_dir: Path) -> dict[str, tuple[list[str], np.ndarray]]:
    """Our master over the Python FMUs (the reference implementation): {controller: (columns, rows)}."""
    out = {}
    for controller in CONTROLLERS:
        result = scenario(controller, fmu_dir).master().run(keep=True)
        assert result.error is None, result.error
        out[controller] = ([c.name for c in result.columns], result.data.copy())
    return out


def write_plan(sc: S.Scenario, fmus: Path, version: int, folder: str, suffix: str, work: Path) -> list[str]:
    """The binaries of `folder` next to the plan file of platform_loop.c; the record's column names."""
    real = "Real" if version == 2 else "Float64"
    comps = list(sc.components.values())
    mds = {c.name: read_model_description(str(fmus / f"fmi{version}" / f"{c.model}.fmu")) for c in comps}
    columns: list[str] = []
    first: dict[str, int] = {}
    for c in comps:  # the master's column order: instance by instance, in scenario order
        first[c.name] = len(columns)
        columns += [f"{c.name}.{v.name}" for v in mds[c.name].modelVariables if v.causality == "output" and v.type == real]
    index = {n: j for j, n in enumerate(columns)}
    steps = int(round((sc.stop - sc.start) / sc.step))
    lines = [f"fmi {version} steps {steps} step {sc.step.hex()} start {sc.start.hex()} outputs {len(columns)} fmus {len(comps)}"]
    for c in sorted(comps, key=lambda c: ROLE_ORDER[c.role]):
        md = mds[c.name]
        with zipfile.ZipFile(fmus / f"fmi{version}" / f"{c.model}.fmu") as zf:
            (work / f"{c.model}{suffix}").write_bytes(zf.read(f"binaries/{folder}/{c.model}{suffix}"))
        byname = {v.name: v for v in md.modelVariables}
        outs = [v for v in md.modelVariables if v.causality == "output" and v.type == real]
        conns = [k for k in sc.connections if k.dst.split(".", 1)[0] == c.name]
        params = [f"{byname[name].valueReference} {float(value).hex()}" for name, value in c.parameters.items()]
        token = md.guid if version == 2 else md.instantiationToken
        lines.append(f"fmu ./{c.model}{suffix} {token} {c.name} {first[c.name]} {len(outs)} {int(c.role == 'plant')}")
        lines.append("outvr " + " ".join(str(v.valueReference) for v in outs))
        lines.append(
            f"inputs {len(conns)} " + " ".join(f"{byname[k.dst.split('.', 1)[1]].valueReference} {index[k.src]}" for k in conns)
        )
        lines.append(f"params {len(params)} " + " ".join(params))
    (work / "plan.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return columns


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize(("label", "version", "folder", "suffix", "host"), RUNS, ids=[f"{r[0]}-fmi{r[1]}" for r in RUNS])
def test_closed_loop_equals_the_python_fmus_on_every_platform(
    platform_fmus, hosts, python_runs, fmu_dir, tmp_path, controller, label, version, folder, suffix, host
) -> None:
    """The closed loop over the native binaries of `label` (run natively, under wine or under qemu-user) gives,
    in every signal of every row, the bits our master computes over the Python FMUs."""
    require(runner_missing(host) is None, str(runner_missing(host)))
    require(host in hosts, f"no compiler for the {host} host (zig is not installed)")
    columns = write_plan(scenario(controller, fmu_dir), platform_fmus, version, folder, suffix, tmp_path)
    env = dict(os.environ, WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    env["WINEPREFIX"] = str(tmp_path.parent / "wineprefix")  # one prefix for the module's runs (the first makes it)
    run = subprocess.run(
        [*hosts[host], "plan.txt", "out.bin"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900
    )
    assert run.returncode == 0, f"{label} FMI {version}: {run.stderr[-2000:]}"
    names, want = python_runs[controller]
    got = np.fromfile(tmp_path / "out.bin", dtype=np.float64).reshape(-1, len(columns))
    want = want[:, [names.index(c) for c in columns]]
    assert got.shape == want.shape == (int(round(STOP / 0.001)), len(columns))
    differ = np.flatnonzero((got.view(np.uint64) != want.view(np.uint64)).any(axis=0))
    assert differ.size == 0, (
        f"{label} FMI {version}, {controller}: {[columns[j] for j in differ]} differ from the Python FMUs, "
        f"by up to {np.max(np.abs(got - want)):.3g}"
    )


# -- the binaries themselves: their CPUs, exports, minimum macOS and glibc -----------------------------------------

# What docs/platforms.md's table says every native FMU carries, and the versions it states.
FOLDERS = {
    2: {"linux64", "win64", "darwin64"},
    3: {"x86_64-linux", "x86_64-windows", "aarch64-linux", "x86_64-darwin", "aarch64-darwin"},
}
GLIBC_STATED = {"x86_64": (2, 14), "aarch64": (2, 17)}
MACOS_STATED = (11, 0, 0)
LIBM_EXACT = {"fabs", "floor", "fmax"}  # the libm functions whose results IEEE-754 defines exactly
LIBM = {"x86_64": None, "aarch64": AARCH64_SYSROOT / "lib" / "libm.so.6"}  # None: the host's


def llvm_tool(name: str) -> str | None:
    """An LLVM tool (Debian's llvm: llvm-lipo-14 and the like), the independent reader of Mach-O and PE files here."""
    found = shutil.which(name)
    if found is None:
        versioned = sorted(Path("/usr/bin").glob(f"{name}-[0-9]*"), key=lambda p: int(p.name.rsplit("-", 1)[1]))
        found = str(versioned[-1]) if versioned else None
    return found


def require_llvm(name: str) -> str:
    """The tool, or a skip (outside CI) or a failure (in CI) naming the package."""
    tool = llvm_tool(name)
    require(tool is not None, f"{name} is not installed (Debian: apt-get install llvm)")
    return str(tool)


@pytest.fixture(scope="module")
def shipped(platform_fmus: Path, tmp_path_factory) -> dict[tuple[int, str, str], Path]:
    """Every binary the platform FMUs carry, extracted: {(FMI version, model, platform folder): file}."""
    out = tmp_path_factory.mktemp("shipped")
    found = {}
    for version in (2, 3):
        for model in MODELS:
            with zipfile.ZipFile(platform_fmus / f"fmi{version}" / f"{model}.fmu") as zf:
                for name in zf.namelist():
                    if name.startswith("binaries/"):
                        folder = name.split("/")[1]
                        dest = out / f"fmi{version}" / model / name
                        dest.parent.mkdir(parents=True, exist_ok=True)
                        dest.write_bytes(zf.read(name))
                        found[(version, model, folder)] = dest
    return found


def test_every_fmu_carries_the_binaries_of_the_table(shipped) -> None:
    """Each native FMU (5 models, FMI 2 and FMI 3) carries exactly the platform folders docs/platforms.md names, each
    with one <Model>.<suffix>, and every binary passes the build's check (its CPUs, its exports, what it needs)."""
    for version in (2, 3):
        for model in MODELS:
            folders = {f for v, m, f in shipped if (v, m) == (version, model)}
            assert folders == FOLDERS[version], f"{model} FMI {version}: {sorted(folders)}"
            for folder in folders:
                path = shipped[(version, model, folder)]
                assert path.stem == model, path
                check_binary(path, version, folder, f"{model} (FMI {version})")


def test_darwin64_is_one_universal_file_of_x86_64_and_arm64(shipped, tmp_path) -> None:
    """The FMI 2 darwin64 dylib is a universal Mach-O with an x86_64 and an arm64 slice (read here and by llvm-lipo),
    each at a multiple of 2^14, byte for byte what llvm-lipo -create writes of the same slices with that alignment."""
    lipo = require_llvm("llvm-lipo")
    for model in MODELS:
        fat = shipped[(2, model, "darwin64")]
        assert [arch for arch, _ in macho_slices(fat.read_bytes())] == ["x86_64", "arm64"], model
        assert subprocess.run([lipo, str(fat), "-verify_arch", "x86_64", "arm64"]).returncode == 0, model
        info = subprocess.run([lipo, "-info", str(fat)], capture_output=True, text=True, check=True).stdout
        assert "Architectures in the fat file" in info and info.split()[-2:] == ["x86_64", "arm64"], info
        thin = []
        for arch in ("x86_64", "arm64"):
            thin.append(tmp_path / f"{model}.{arch}.dylib")
            subprocess.run([lipo, str(fat), "-thin", arch, "-output", str(thin[-1])], check=True)
        assert universal_macho([t.read_bytes() for t in thin]) == fat.read_bytes(), model
        again = tmp_path / f"{model}.lipo.dylib"
        align = ["-segalign", "x86_64", "4000", "-segalign", "arm64", "4000"]  # hexadecimal: 2^14
        subprocess.run([lipo, "-create", *map(str, thin), *align, "-output", str(again)], check=True)
        assert again.read_bytes() == fat.read_bytes(), f"{model}: llvm-lipo writes another universal file"


def test_every_macos_slice_needs_macos_11_and_exports_the_fmi_functions(shipped) -> None:
    """Every slice of every macOS dylib (darwin64's two, x86_64-darwin, aarch64-darwin) states macOS 11.0 as its
    minimum (LC_BUILD_VERSION, read here and by llvm-otool), loads libSystem only (read here and by llvm-otool) and
    defines exactly the standard's functions (read here and by llvm-nm)."""
    otool, llvm_nm = require_llvm("llvm-otool"), require_llvm("llvm-nm")
    for (version, model, folder), path in shipped.items():
        if "darwin" not in folder:
            continue
        for arch, thin in macho_slices(path.read_bytes()):
            what = f"{model} FMI {version} {folder} {arch}"
            assert macho_min_macos(thin) == MACOS_STATED, what
            loads = subprocess.run([otool, "-arch", arch, "-l", str(path)], capture_output=True, text=True, check=True)
            assert re.findall(r"minos (\S+)", loads.stdout) == ["11.0"], what
            assert set(macho_exports(thin)) == expected_exports(version), what
            assert macho_libraries(thin) == ["/usr/lib/libSystem.B.dylib"], what
            libs = subprocess.run([otool, "-arch", arch, "-L", str(path)], capture_output=True, text=True, check=True)
            assert re.findall(r"^\s+(/\S+)", libs.stdout, flags=re.MULTILINE) == ["/usr/lib/libSystem.B.dylib"], what
            nm = subprocess.run(
                [llvm_nm, "-arch", arch, "-g", "--defined-only", "-j", str(path)], capture_output=True, text=True, check=True
            )
            theirs = {n.removeprefix("_") for n in nm.stdout.split()} - MACHO_LINKER_SYMBOLS
            assert theirs == expected_exports(version), what


def test_linux_binaries_need_the_glibc_stated_and_no_libm_value(shipped) -> None:
    """Every Linux binary (x86_64 FMI 2 and 3, aarch64 FMI 3) needs no glibc symbol version above the stated one
    (x86_64 2.14, aarch64 2.17) and imports of libm only fabs, floor and fmax (set against the libm it runs with)."""
    libm_exports = {}
    for machine, libm in LIBM.items():
        if libm is None:
            libm = Path(subprocess.run(["gcc", "-print-file-name=libm.so.6"], capture_output=True, text=True).stdout.strip())
        require(libm.is_file(), f"no {machine} libm.so.6 at {libm} (Debian: apt-get install libc6-arm64-cross)")
        nm = subprocess.run(["nm", "-D", "--defined-only", str(libm)], capture_output=True, text=True, check=True)
        libm_exports[machine] = {line.split()[-1].split("@")[0] for line in nm.stdout.splitlines() if line.strip()}
    highest = {}
    for (version, model, folder), path in shipped.items():
        if folder not in ("linux64", "x86_64-linux", "aarch64-linux"):
            continue
        machine = elf_machine(path.read_bytes())
        needs = glibc_needs(path, model)
        assert needs, f"{model} {folder}: no versioned glibc symbol read"
        highest[folder] = max(highest.get(folder, (0,)), max(needs))
        assert max(needs) <= GLIBC_STATED[machine], f"{model} FMI {version} {folder}: {needs}"
        undefined = subprocess.run(["nm", "-D", "-u", str(path)], capture_output=True, text=True, check=True).stdout
        imported = {line.split()[-1].split("@")[0] for line in undefined.splitlines() if line.strip()}
        assert imported & libm_exports[machine] <= LIBM_EXACT, f"{model} {folder}: {sorted(imported & libm_exports[machine])}"
    assert set(highest) == {"linux64", "x86_64-linux", "aarch64-linux"}, highest


def test_windows_binaries_import_only_the_kernel_and_the_ucrt(shipped) -> None:
    """Every Windows DLL imports from KERNEL32 and the Universal C Runtime's api-ms-win-crt DLLs only (read here and
    by llvm-readobj) and exports exactly the standard's functions."""
    readobj = require_llvm("llvm-readobj")
    for (version, model, folder), path in shipped.items():
        if folder not in ("win64", "x86_64-windows"):
            continue
        mine = pe_imports(path.read_bytes())
        out = subprocess.run([readobj, "--coff-imports", str(path)], capture_output=True, text=True, check=True).stdout
        assert sorted(mine) == sorted(re.findall(r"Name: (\S+\.dll)", out, flags=re.IGNORECASE)), f"{model} {folder}"
        assert "KERNEL32.dll" in mine and all(d == "KERNEL32.dll" or d.startswith("api-ms-win-crt-") for d in mine), mine
        assert set(pe_exports(path.read_bytes())) == expected_exports(version), f"{model} {folder}"


# -- the checks refuse what the table does not allow -----------------------------------------------------------------


def _with_load_command(thin: bytes, fields: tuple[int, ...]) -> bytes:
    """`thin` with its LC_BUILD_VERSION replaced by the uint32 `fields` (command, size, then the command's own)."""
    data = bytearray(thin)
    ncmds, at = struct.unpack_from("<I", data, 16)[0], 32
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, at)
        if cmd == 0x32:
            struct.pack_into(f"<{len(fields)}I", data, at, *fields)
            return bytes(data)
        at += size
    raise AssertionError("no LC_BUILD_VERSION")


def test_a_slice_for_a_newer_macos_is_refused(shipped, tmp_path) -> None:
    """A slice whose LC_BUILD_VERSION asks for macOS 15.0 (zig's default) is refused by name, alone or in a universal
    file; the older LC_VERSION_MIN_MACOSX is read too (10.13 passes); a slice stating no version is refused."""
    x86 = shipped[(3, "AttitudeReference", "x86_64-darwin")].read_bytes()
    arm = shipped[(3, "AttitudeReference", "aarch64-darwin")].read_bytes()
    v15, v1013 = 15 << 16, (10 << 16) | (13 << 8)
    newer = _with_load_command(x86, (0x32, 32, 1, v15, v15, 0))
    assert macho_min_macos(newer) == (15, 0, 0)
    (tmp_path / "a.dylib").write_bytes(newer)
    with pytest.raises(NativeBuildError, match=r"T: a\.dylib \(x86_64 slice\) requires macOS 15\.0, newer than the 11\.0"):
        check_binary(tmp_path / "a.dylib", 3, "x86_64-darwin", "T")
    (tmp_path / "b.dylib").write_bytes(universal_macho([x86, _with_load_command(arm, (0x32, 32, 1, v15, v15, 0))]))
    with pytest.raises(NativeBuildError, match=r"b\.dylib \(arm64 slice\) requires macOS 15\.0"):
        check_binary(tmp_path / "b.dylib", 3, "darwin64", "T")
    older = _with_load_command(x86, (0x24, 32, v1013, v1013, 0, 0))
    assert macho_min_macos(older) == (10, 13, 0)
    (tmp_path / "c.dylib").write_bytes(older)
    check_binary(tmp_path / "c.dylib", 3, "x86_64-darwin", "T")
    (tmp_path / "d.dylib").write_bytes(_with_load_command(x86, (0x1B, 32, 0, 0, 0, 0)))  # an LC_UUID instead
    with pytest.raises(NativeBuildError, match=r"d\.dylib \(x86_64 slice\) states no minimum macOS version"):
        check_binary(tmp_path / "d.dylib", 3, "x86_64-darwin", "T")


def test_a_slice_with_other_exports_or_a_binary_for_another_cpu_is_refused(shipped, tmp_path) -> None:
    """A universal file whose x86_64 slice is an FMI 3 library in an FMI 2 FMU, a darwin64 file with one slice, an
    aarch64 library in the x86_64 folder, two slices of one CPU, a universal file cut in half and a text file are
    refused, each naming the file and what is wrong."""
    fmi3_x86 = shipped[(3, "AttitudeReference", "x86_64-darwin")].read_bytes()
    fmi2_fat = shipped[(2, "AttitudeReference", "darwin64")].read_bytes()
    fmi2_arm = dict(macho_slices(fmi2_fat))["arm64"]
    (tmp_path / "m.dylib").write_bytes(universal_macho([fmi3_x86, fmi2_arm]))
    with pytest.raises(NativeBuildError, match=r"m\.dylib \(x86_64 slice\) exports \['fmi3.*lacks \['fmi2"):
        check_binary(tmp_path / "m.dylib", 2, "darwin64", "T")
    (tmp_path / "one.dylib").write_bytes(universal_macho([dict(macho_slices(fmi2_fat))["x86_64"]]))
    with pytest.raises(NativeBuildError, match=r"one\.dylib is for x86_64, not for darwin64"):
        check_binary(tmp_path / "one.dylib", 2, "darwin64", "T")
    with pytest.raises(NativeBuildError, match=r"is for aarch64, not for x86_64-linux"):
        check_binary(shipped[(3, "AttitudeReference", "aarch64-linux")], 3, "x86_64-linux", "T")
    with pytest.raises(NativeBuildError, match=r"one slice per CPU, not \['x86_64', 'x86_64'\]"):
        universal_macho([fmi3_x86, fmi3_x86])
    (tmp_path / "cut.dylib").write_bytes(fmi2_fat[: len(fmi2_fat) // 2])
    with pytest.raises(NativeBuildError, match=r"cut\.dylib is no ELF, PE or Mach-O library .*beyond its end"):
        check_binary(tmp_path / "cut.dylib", 2, "darwin64", "T")
    (tmp_path / "text.so").write_text("not a library\n")
    with pytest.raises(NativeBuildError, match=r"text\.so is no ELF, PE or Mach-O library"):
        check_binary(tmp_path / "text.so", 2, "linux64", "T")


STUB = """#include <math.h>
#ifdef _WIN32
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif
"""


def _fmi2_stub(tmp_path: Path, body: str) -> Path:
    """A C file defining every FMI 2 function (fmi2DoStep with `body`, which may call what it likes), nothing else."""
    lines = [STUB]
    for name in sorted(expected_exports(2)):
        lines.append(f"EXPORT double {name}(double x) {{ {body if name == 'fmi2DoStep' else 'return x;'} }}")
    src = tmp_path / "stub.c"
    src.write_text("\n".join(lines) + "\n")
    return src


def test_a_linux_binary_needing_a_newer_glibc_is_refused(tmp_path) -> None:
    """A library with exactly the FMI exports that calls libm's exp (GLIBC_2.29 since glibc's new exp) is refused,
    naming the version and the symbol, for x86_64 (gcc) and for aarch64 (zig, against glibc 2.34)."""
    src = _fmi2_stub(tmp_path, "return exp(x);")
    gcc = shutil.which("gcc")
    require(gcc is not None, "gcc is not on PATH")
    lib = tmp_path / "x86_64.so"
    subprocess.run([gcc, "-O2", "-fno-builtin", "-fPIC", "-shared", str(src), "-o", str(lib), "-lm"], check=True)
    with pytest.raises(NativeBuildError, match=r"x86_64\.so \(x86_64\) needs GLIBC_2\.29 \(exp\), above the glibc 2\.14"):
        check_binary(lib, 2, "linux64", "T")
    zig = zig_cc()
    require(zig is not None, "zig is not installed (pip install ziglang)")
    lib = tmp_path / "aarch64.so"
    subprocess.run(
        [*zig, "-target", "aarch64-linux-gnu.2.34", "-O2", "-fno-builtin", "-fPIC", "-shared", str(src), "-o", str(lib), "-lm"],
        check=True,
    )
    with pytest.raises(NativeBuildError, match=r"aarch64\.so \(aarch64\) needs GLIBC_2\.\d+ \(.*exp.*\), above the glibc 2\.17"):
        check_binary(lib, 2, "aarch64-linux", "T")


def test_a_dll_importing_another_dll_is_refused(tmp_path) -> None:
    """A Windows library with exactly the FMI exports that imports from USER32 (beyond the kernel and the Universal C
    Runtime) is refused, naming the DLL."""
    zig = zig_cc()
    require(zig is not None, "zig is not installed (pip install ziglang)")
    src = _fmi2_stub(tmp_path, "MessageBoxA(0, 0, 0, 0); return x;")
    src.write_text("int __stdcall MessageBoxA(void *, const char *, const char *, unsigned);\n" + src.read_text())
    lib = tmp_path / "user.dll"
    subprocess.run([*zig, "-target", "x86_64-windows-gnu", "-O2", "-shared", str(src), "-o", str(lib), "-luser32"], check=True)
    with pytest.raises(NativeBuildError, match=r"user\.dll imports \['USER32\.dll'\] beyond KERNEL32 and the Universal C"):
        check_binary(lib, 2, "win64", "T")


# -- the portable math alone, where no FMU runs ------------------------------------------------------------------

SHIM = ROOT / "native" / "tests" / "qc_math_shim.c"
CORE = ROOT / "native" / "src" / "core"
# (label, zig target and flags, runner): 32-bit Arm with software doubles is the Cortex-M4F's case (its FPU is
# single precision), with VFP doubles the Cortex-M7's
MATH_RUNS = [
    ("windows-x86_64", ["-target", "x86_64-windows-gnu"], ["wine"]),
    ("linux-aarch64", ["-target", "aarch64-linux-musl"], ["qemu-aarch64"]),
    ("linux-arm32-soft-double", ["-target", "arm-linux-musleabi", "-mfloat-abi=soft"], ["qemu-arm"]),
    ("linux-arm32-vfp-double", ["-target", "arm-linux-musleabihf"], ["qemu-arm"]),
]


def math_records(tmp: Path) -> tuple[Path, list[tuple[int, list[float], list[float]]]]:
    """The shim's input file: sin, cos and exp of 20 000 arguments each and pow of 20 000 pairs."""
    import random
    import struct

    from tests.test_portable_math import near_multiples_of_pio2, random_doubles, specials

    rng = random.Random(7)
    xs = random_doubles(rng, 3000) + specials() + near_multiples_of_pio2(rng, 60)
    records = [(f, xs, xs) for f in range(3)]
    px = [rng.choice([rng.uniform(0.0, 4.0), -rng.uniform(0.0, 5.0), rng.uniform(-100.0, 100.0)]) for _ in range(20000)]
    py = [rng.choice([rng.uniform(-30.0, 30.0), float(rng.randint(-40, 40)), 2.0]) for _ in range(20000)]
    records.append((3, px, py))
    blob = b"".join(
        struct.pack("<ii", f, len(x)) + b"".join(struct.pack("<dd", a, b) for a, b in zip(x, y, strict=True))
        for f, x, y in records
    )
    (tmp / "in.bin").write_bytes(blob)
    return tmp / "in.bin", records


@pytest.mark.parametrize(("label", "target", "runner"), MATH_RUNS, ids=[r[0] for r in MATH_RUNS])
def test_portable_math_gives_the_same_bits_on_other_cpus(
    tmp_path: Path, label: str, target: list[str], runner: list[str]
) -> None:
    """qc_math.c, compiled for another platform (the build's flags) and run there under wine or qemu-user, returns the
    bits it returns on Linux x86_64 for 80 000 arguments (random bit patterns, the cores' ranges, special values,
    the neighbours of multiples of pi/2), on 32-bit Arm with software doubles and with VFP doubles too."""
    zig = zig_cc()
    require(zig is not None, "zig is not installed (pip install ziglang)")
    require(shutil.which(runner[0]) is not None, f"{runner[0]} is not installed (Debian: wine wine64, qemu-user)")
    flags = ["-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fno-builtin", "-DQC_MATH_MAIN", f"-I{CORE}"]
    exe = tmp_path / ("shim.exe" if "windows" in target[1] else "shim")
    run = subprocess.run(
        [*zig, *target, *flags, str(SHIM), str(CORE / "qc_math.c"), "-o", str(exe)], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    infile, records = math_records(tmp_path)
    gcc = shutil.which("gcc")
    require(gcc is not None, "gcc is not on PATH")
    here = tmp_path / "shim_here"
    subprocess.run([gcc, *flags, str(SHIM), str(CORE / "qc_math.c"), "-o", str(here)], check=True)
    subprocess.run([str(here), str(infile), str(tmp_path / "here.bin")], check=True)
    env = dict(os.environ, WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=", WINEPREFIX=str(tmp_path.parent / "wineprefix"))
    run = subprocess.run(
        [*runner, str(exe), str(infile), str(tmp_path / "there.bin")], env=env, capture_output=True, text=True, timeout=900
    )
    assert run.returncode == 0, run.stderr[-2000:]
    here_bits = np.fromfile(tmp_path / "here.bin", dtype=np.uint64)
    there_bits = np.fromfile(tmp_path / "there.bin", dtype=np.uint64)
    assert here_bits.size == sum(len(x) for _, x, _ in records) == there_bits.size
    differ = np.flatnonzero(here_bits != there_bits)
    assert differ.size == 0, f"{label}: {differ.size} results differ from Linux x86_64, the first at record position {differ[0]}"
