"""What a native binary is, exports and needs, read from ELF (nm, objdump), PE and Mach-O (standard library).

One entry point, `check_binary`, reads the format from the file's first bytes and refuses, naming the file and what is
wrong, a binary that exports anything but the FMI functions or needs more than the platform table of
docs/platforms.md states: ELF libc and libm only, at most the glibc symbol version of its machine; PE the Windows
kernel and the Universal C Runtime only; Mach-O, thin or universal, in every slice the same exports, libSystem only
and a minimum macOS version no higher than MACOS_MIN.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

from .common import FMI_HEADERS, NativeBuildError, fmi_headers_dir, run_tool

ALLOWED_LIBRARIES = {"libc.so.6", "libm.so.6"}
# The highest glibc symbol version a Linux binary may need, by ELF machine: x86_64 needs memcpy's 2.14 (the cores
# call no versioned libm function), aarch64 glibc began at 2.17 (every aarch64 symbol has that version).
GLIBC_MAX = {"x86_64": (2, 14), "aarch64": (2, 17)}
ELF_MACHINES = {62: "x86_64", 183: "aarch64"}
# The oldest macOS the dylibs are built for (zig's default minimum, 15.0 with the zig of the `cross` extra, is newer
# than many users have).
MACOS_MIN = (11, 0)
# Mach-O CPU types (mach/machine.h) and the load commands read here (mach-o/loader.h).
MACHO_CPUS = {0x01000007: "x86_64", 0x0100000C: "arm64"}
MH_MAGIC_64 = 0xFEEDFACF
FAT_MAGIC, FAT_MAGIC_64 = 0xCAFEBABE, 0xCAFEBABF
LC_SYMTAB, LC_LOAD_DYLIB, LC_VERSION_MIN_MACOSX, LC_BUILD_VERSION = 0x2, 0xC, 0x24, 0x32
PLATFORM_MACOS = 1
# What the macOS linker defines in every dylib (the image header, the C++ ABI's DSO handle): not exports of ours.
MACHO_LINKER_SYMBOLS = {"_mh_dylib_header", "__dso_handle"}
# The one library a dylib may load: macOS's C library (libc and libm in one).
MACHO_ALLOWED_LIBRARIES = {"/usr/lib/libSystem.B.dylib"}
# The Windows kernel and the Universal C Runtime's API sets (part of Windows 10 and 11), the DLLs a PE may import.
PE_ALLOWED_IMPORTS = re.compile(r"(?i)kernel32\.dll|api-ms-win-crt-[a-z0-9-]+\.dll")
PE_MACHINES = {0x8664: "x86_64", 0xAA64: "arm64"}
# The CPUs a binary in each FMU platform folder is for (a universal darwin64 file: one slice each).
PLATFORM_CPUS = {
    "linux64": ["x86_64"],
    "x86_64-linux": ["x86_64"],
    "aarch64-linux": ["aarch64"],
    "win64": ["x86_64"],
    "x86_64-windows": ["x86_64"],
    "darwin64": ["x86_64", "arm64"],
    "x86_64-darwin": ["x86_64"],
    "aarch64-darwin": ["arm64"],
}


def expected_exports(fmi_version: int) -> set[str]:
    """Every function name the standard's header declares (what the binary must export, and nothing else)."""
    header = (fmi_headers_dir() / FMI_HEADERS[fmi_version][0]).read_text()
    if fmi_version == 2:
        return set(re.findall(r"FMI2_Export\s+fmi2\w+TYPE\s+(fmi2\w+)\s*;", header))
    return set(re.findall(r"#define\s+(fmi3\w+)\s+fmi3FullName\(", header))


def _check_exports(exported: set[str], fmi_version: int, what: str) -> None:
    expected = expected_exports(fmi_version)
    if exported != expected:
        raise NativeBuildError(
            f"{what} exports {sorted(exported - expected)} beyond the FMI functions and lacks {sorted(expected - exported)}"
        )


def check_binary(path: Path, fmi_version: int, platform: str, what: str) -> None:
    """`path` (an ELF, PE or Mach-O library, thin or universal) is for the CPUs of the FMU platform folder `platform`,
    exports exactly the FMI functions and needs no more than that platform's row of docs/platforms.md states;
    NativeBuildError naming `what`, the file and the reason otherwise."""
    data = path.read_bytes()
    try:
        if data[:4] == b"\x7fELF":
            cpus = [elf_machine(data)]
        elif data[:2] == b"MZ":
            cpus = [pe_machine(data)]
        else:
            cpus = [arch for arch, _ in macho_slices(data)]
    except (NativeBuildError, struct.error, IndexError) as exc:
        raise NativeBuildError(f"{what}: {path.name} is no ELF, PE or Mach-O library one can read ({exc})") from None
    if cpus != PLATFORM_CPUS.get(platform):
        raise NativeBuildError(f"{what}: {path.name} is for {'+'.join(cpus)}, not for {platform} ({PLATFORM_CPUS.get(platform)})")
    if data[:4] == b"\x7fELF":
        check_elf(path, fmi_version, what)
    elif data[:2] == b"MZ":
        _check_exports(set(pe_exports(data)), fmi_version, f"{what}: {path.name}")
        extra = sorted(d for d in pe_imports(data) if not PE_ALLOWED_IMPORTS.fullmatch(d))
        if extra:
            raise NativeBuildError(f"{what}: {path.name} imports {extra} beyond KERNEL32 and the Universal C Runtime")
    else:
        for arch, thin in macho_slices(data):
            where = f"{what}: {path.name} ({arch} slice)"
            _check_exports(set(macho_exports(thin)), fmi_version, where)
            extra = sorted(set(macho_libraries(thin)) - MACHO_ALLOWED_LIBRARIES)
            if extra:
                raise NativeBuildError(f"{where} loads {extra} beyond libSystem")
            minos = macho_min_macos(thin)
            if minos is None:
                raise NativeBuildError(f"{where} states no minimum macOS version (no LC_BUILD_VERSION)")
            if minos > (*MACOS_MIN, 0):
                raise NativeBuildError(
                    f"{where} requires macOS {_version(minos)}, newer than the {_version(MACOS_MIN)} it is built for"
                )


def _version(v: tuple[int, ...]) -> str:
    return ".".join(str(p) for p in (v[:2] if len(v) == 3 and v[2] == 0 else v))


# -- ELF ------------------------------------------------------------------------------------------------------------


def elf_machine(data: bytes) -> str:
    """The CPU an ELF file is for ('x86_64', 'aarch64'), from e_machine."""
    if data[:4] != b"\x7fELF" or data[5] != 1:
        raise NativeBuildError("not a little-endian ELF file")
    machine = struct.unpack_from("<H", data, 18)[0]
    return ELF_MACHINES.get(machine, f"machine {machine}")


def glibc_needs(so: Path, what: str) -> dict[tuple[int, ...], list[str]]:
    """{glibc symbol version: the symbols imported at that version} of an ELF library (nm -D: `memcpy@GLIBC_2.14`)."""
    out = run_tool(["nm", "-D", "--undefined-only", str(so)], so.parent, f"{what}: nm -D")
    needs: dict[tuple[int, ...], list[str]] = {}
    for sym, version in re.findall(r"(\S+?)@+GLIBC_(\d+(?:\.\d+)*)", out):
        needs.setdefault(tuple(int(p) for p in version.split(".")), []).append(sym)
    return needs


def check_elf(so: Path, fmi_version: int, what: str) -> None:
    """The binary exports exactly the FMI functions, needs only libc and libm and no glibc symbol version above its
    machine's GLIBC_MAX."""
    out = run_tool(["nm", "-D", "--defined-only", str(so)], so.parent, f"{what}: nm -D")
    _check_exports({line.split()[-1] for line in out.splitlines() if line.strip()}, fmi_version, f"{what}: {so.name}")
    dyn = run_tool(["objdump", "-p", str(so)], so.parent, f"{what}: objdump -p")
    needed = set(re.findall(r"NEEDED\s+(\S+)", dyn))
    if not needed <= ALLOWED_LIBRARIES:
        raise NativeBuildError(f"{what}: {so.name} needs {sorted(needed - ALLOWED_LIBRARIES)} beyond libc and libm")
    machine = elf_machine(so.read_bytes())
    if machine not in GLIBC_MAX:
        raise NativeBuildError(f"{what}: {so.name} is for {machine}, not for {' or '.join(GLIBC_MAX)}")
    limit = GLIBC_MAX[machine]
    above = {v: syms for v, syms in glibc_needs(so, what).items() if v > limit}
    if above:
        listed = "; ".join(f"GLIBC_{_version(v)} ({', '.join(sorted(s))})" for v, s in sorted(above.items()))
        raise NativeBuildError(
            f"{what}: {so.name} ({machine}) needs {listed}, above the glibc {_version(limit)} the platform table states "
            "(docs/platforms.md): call the portable math (qc_math.h) or a function glibc has had longer"
        )


# -- Mach-O ---------------------------------------------------------------------------------------------------------


def macho_slices(data: bytes) -> list[tuple[str, bytes]]:
    """The (architecture, thin 64-bit Mach-O) slices of a universal (fat) file, or the one slice of a thin one."""
    magic = struct.unpack_from(">I", data, 0)[0] if len(data) >= 8 else None
    if magic in (FAT_MAGIC, FAT_MAGIC_64):
        n = struct.unpack_from(">I", data, 4)[0]
        entry, at = (20, ">iiIII") if magic == FAT_MAGIC else (32, ">iiQQI")
        slices = []
        for i in range(n):
            cputype, _, offset, size, _ = struct.unpack_from(at, data, 8 + entry * i)
            thin = data[offset : offset + size]
            if len(thin) != size:
                raise NativeBuildError(f"slice {i} of the universal file lies beyond its end")
            arch = macho_cpu(thin)
            if arch != MACHO_CPUS.get(cputype & 0xFFFFFFFF, f"cpu {cputype:#x}"):
                raise NativeBuildError(f"slice {i} of the universal file is {arch}, its entry says cpu {cputype:#x}")
            slices.append((arch, thin))
        return slices
    return [(macho_cpu(data), data)]


def macho_cpu(data: bytes) -> str:
    """The CPU of a thin 64-bit little-endian Mach-O file ('x86_64', 'arm64')."""
    if len(data) < 32 or struct.unpack_from("<I", data, 0)[0] != MH_MAGIC_64:
        raise NativeBuildError("not a 64-bit little-endian Mach-O file")
    cputype = struct.unpack_from("<I", data, 4)[0]
    return MACHO_CPUS.get(cputype, f"cpu {cputype:#x}")


def _load_commands(data: bytes) -> list[tuple[int, int]]:
    """(command, offset) of every load command of a thin Mach-O file."""
    macho_cpu(data)
    ncmds = struct.unpack_from("<I", data, 16)[0]
    at, out = 32, []
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, at)
        out.append((cmd, at))
        at += size
    return out


def macho_min_macos(data: bytes) -> tuple[int, int, int] | None:
    """The minimum macOS version of a thin Mach-O file (LC_BUILD_VERSION's minos, or LC_VERSION_MIN_MACOSX), or None."""
    for cmd, at in _load_commands(data):
        if cmd == LC_BUILD_VERSION and struct.unpack_from("<I", data, at + 8)[0] == PLATFORM_MACOS:
            v = struct.unpack_from("<I", data, at + 12)[0]
        elif cmd == LC_VERSION_MIN_MACOSX:
            v = struct.unpack_from("<I", data, at + 8)[0]
        else:
            continue
        return (v >> 16, (v >> 8) & 0xFF, v & 0xFF)  # xxxx.yy.zz in nibbles
    return None


def macho_libraries(data: bytes) -> list[str]:
    """The libraries a thin Mach-O file loads (the path of every LC_LOAD_DYLIB)."""
    out = []
    for cmd, at in _load_commands(data):
        if cmd == LC_LOAD_DYLIB:
            out.append(_cstring(data, at + struct.unpack_from("<I", data, at + 8)[0]))
    return out


def macho_exports(data: bytes) -> list[str]:
    """The external symbols a thin Mach-O file (a macOS dylib) defines, from its LC_SYMTAB."""
    for cmd, at in _load_commands(data):
        if cmd == LC_SYMTAB:
            symoff, nsyms, stroff, _ = struct.unpack_from("<IIII", data, at + 8)
            names = []
            for i in range(nsyms):
                strx, n_type = struct.unpack_from("<IB", data, symoff + 16 * i)
                # defined in a section (N_SECT), external (N_EXT), not private (N_PEXT), not a debug entry
                if n_type & 0xE0 == 0 and n_type & 0x0E == 0x0E and n_type & 0x01 and not n_type & 0x10:
                    p = stroff + strx
                    names.append(data[p : data.index(b"\0", p)].decode().removeprefix("_"))
            return [n for n in names if n not in MACHO_LINKER_SYMBOLS]
    return []


# -- PE -------------------------------------------------------------------------------------------------------------


def _pe_layout(data: bytes) -> tuple[int, list[tuple[int, int, int]]]:
    """(offset of the data directories, [(virtual address, size, file offset) of every section]) of a PE file."""
    if data[:2] != b"MZ" or len(data) < 0x40:
        raise NativeBuildError("not a PE file")
    pe = struct.unpack_from("<I", data, 0x3C)[0]
    if data[pe : pe + 4] != b"PE\0\0":
        raise NativeBuildError("not a PE file")
    n_sections, opt_size = struct.unpack_from("<H", data, pe + 6)[0], struct.unpack_from("<H", data, pe + 20)[0]
    opt = pe + 24
    magic = struct.unpack_from("<H", data, opt)[0]
    sections = []
    for i in range(n_sections):
        s = opt + opt_size + 40 * i
        vsize, vaddr, rsize, raddr = struct.unpack_from("<IIII", data, s + 8)
        sections.append((vaddr, max(vsize, rsize), raddr))
    return opt + (112 if magic == 0x20B else 96), sections


def _pe_offset(sections: list[tuple[int, int, int]], rva: int) -> int:
    for vaddr, size, raddr in sections:
        if vaddr <= rva < vaddr + size:
            return rva - vaddr + raddr
    raise NativeBuildError(f"RVA {rva:#x} outside every section")


def _cstring(data: bytes, at: int) -> str:
    return data[at : data.index(b"\0", at)].decode()


def pe_machine(data: bytes) -> str:
    """The CPU a PE file is for ('x86_64', 'arm64'), from its COFF header."""
    _pe_layout(data)
    machine = struct.unpack_from("<H", data, struct.unpack_from("<I", data, 0x3C)[0] + 4)[0]
    return PE_MACHINES.get(machine, f"machine {machine:#x}")


def pe_exports(data: bytes) -> list[str]:
    """The names in a PE (Windows DLL) export table."""
    dirs, sections = _pe_layout(data)
    export_rva = struct.unpack_from("<I", data, dirs)[0]
    if export_rva == 0:
        return []
    e = _pe_offset(sections, export_rva)
    n_names, _, names_rva = struct.unpack_from("<III", data, e + 24)
    names_at = _pe_offset(sections, names_rva)
    return [_cstring(data, _pe_offset(sections, struct.unpack_from("<I", data, names_at + 4 * i)[0])) for i in range(n_names)]


def pe_imports(data: bytes) -> list[str]:
    """The DLLs a PE file imports from (its import directory, one 20-byte descriptor per DLL, a zero one last)."""
    dirs, sections = _pe_layout(data)
    import_rva = struct.unpack_from("<I", data, dirs + 8)[0]
    if import_rva == 0:
        return []
    at, out = _pe_offset(sections, import_rva), []
    while True:
        name_rva = struct.unpack_from("<I", data, at + 12)[0]
        if name_rva == 0:
            return out
        out.append(_cstring(data, _pe_offset(sections, name_rva)))
        at += 20
