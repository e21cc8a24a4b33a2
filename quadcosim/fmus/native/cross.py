"""Cross-compiled binaries of a native FMU (Windows, aarch64 Linux, macOS) with zig cc, when `ziglang` is installed."""

from __future__ import annotations

import importlib.util
import struct
import subprocess
import sys
from pathlib import Path

from .binaries import FAT_MAGIC, GLIBC_MAX, MACOS_MIN, check_binary, macho_cpu
from .common import CFLAGS, NativeBuildError

_MACOS = ".".join(map(str, MACOS_MIN))
_GLIBC_AARCH64 = ".".join(map(str, GLIBC_MAX["aarch64"]))
# zig target, FMU platform folder per FMI version, library suffix. FMI 2 names one macOS platform, darwin64: both
# macOS slices go into it as one universal file, so that a native tool on Intel or Apple silicon loads it; FMI 3 tells
# x86_64 and aarch64 apart. FMI 2 names no aarch64 Linux platform.
CROSS_TARGETS = (
    ("x86_64-windows-gnu", {2: "win64", 3: "x86_64-windows"}, ".dll"),
    (f"aarch64-linux-gnu.{_GLIBC_AARCH64}", {3: "aarch64-linux"}, ".so"),
    (f"x86_64-macos.{_MACOS}", {2: "darwin64", 3: "x86_64-darwin"}, ".dylib"),
    (f"aarch64-macos.{_MACOS}", {2: "darwin64", 3: "aarch64-darwin"}, ".dylib"),
)
# A slice's offset in a universal file is a multiple of 2^14 (the arm64 page; a multiple of x86_64's 4 KiB too).
FAT_ALIGN = 14


def cross_platforms(fmi_version: int) -> list[str]:
    """The platform folders the cross build adds to an FMU of `fmi_version`, each once."""
    return list(dict.fromkeys(p[fmi_version] for _, p, _ in CROSS_TARGETS if fmi_version in p))


def zig_cc() -> list[str] | None:
    """The zig C compiler (`pip install ziglang`) as a command, or None when it is not installed."""
    if importlib.util.find_spec("ziglang") is None:
        return None
    return [sys.executable, "-m", "ziglang", "cc"]


def universal_macho(slices: list[bytes]) -> bytes:
    """One universal (fat) Mach-O file of thin 64-bit Mach-O `slices`, as lipo -create writes it (mach-o/fat.h): a
    big-endian fat_header, one fat_arch per slice, each slice at a multiple of 2^FAT_ALIGN."""
    cpus = [macho_cpu(s) for s in slices]
    if len(set(cpus)) != len(cpus):
        raise NativeBuildError(f"a universal file takes one slice per CPU, not {cpus}")
    page = 1 << FAT_ALIGN
    offsets, at = [], 8 + 20 * len(slices)
    for s in slices:
        at = -(-at // page) * page
        offsets.append(at)
        at += len(s)
    out = bytearray(struct.pack(">II", FAT_MAGIC, len(slices)))
    for s, offset in zip(slices, offsets, strict=True):
        cputype, cpusubtype = struct.unpack_from("<II", s, 4)
        # lipo keeps the CPU subtype without its capability bits (CPU_SUBTYPE_MASK)
        out += struct.pack(">IIIII", cputype, cpusubtype & 0x00FFFFFF, offset, len(s), FAT_ALIGN)
    for s, offset in zip(slices, offsets, strict=True):
        out += bytes(offset - len(out)) + s
    return bytes(out)


def _zig_compile(zig: list[str], stage: Path, target: str, suffix: str, c_files: list[str], model: str, what: str) -> Path:
    """`model`'s library for the zig `target`, stripped, named relative to `stage` (no temporary path ends up in it)."""
    rel = f"cross/{target}/{model}{suffix}"
    (stage / rel).parent.mkdir(parents=True, exist_ok=True)
    cmd = [*zig, "-target", target, *CFLAGS, "-s", "-I.", "-shared", "-o", rel, *c_files]
    if suffix == ".dylib":
        cmd.append(f"-Wl,-install_name,@rpath/{model}{suffix}")
    elif suffix == ".so":
        cmd += ["-Wl,--no-undefined", "-lm"]
    proc = subprocess.run(cmd, cwd=stage, capture_output=True, text=True, timeout=900)
    if proc.returncode != 0:
        raise NativeBuildError(f"{what}: zig cc -target {target} failed:\n{proc.stderr.strip()}")
    return stage / rel


def cross_compile(stage: Path, c_files: list[str], model: str, fmi_version: int, what: str) -> dict[str, bytes]:
    """Binaries for the other platforms, built with zig cc and checked (binaries.check_binary): {FMU path: bytes};
    {} without zig."""
    zig = zig_cc()
    if zig is None:
        return {}
    libs: dict[str, list[Path]] = {}
    for target, platforms, suffix in CROSS_TARGETS:
        if fmi_version in platforms:
            lib = _zig_compile(zig, stage, target, suffix, c_files, model, what)
            libs.setdefault(f"binaries/{platforms[fmi_version]}/{model}{suffix}", []).append(lib)
    out: dict[str, bytes] = {}
    for arc, built in libs.items():
        if len(built) == 1:
            out[arc] = built[0].read_bytes()
        else:
            out[arc] = universal_macho([lib.read_bytes() for lib in built])
        shipped = stage / "cross" / arc
        shipped.parent.mkdir(parents=True, exist_ok=True)
        shipped.write_bytes(out[arc])
        check_binary(shipped, fmi_version, arc.split("/")[1], what)
    return out
