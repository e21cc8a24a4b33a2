"""What a flight image may not contain, checked on every image the embedded build links without messages.

The cores promise (docs/embedded.md) that without messages (-DQC_NO_MESSAGES) a controller links no formatting, no
heap, no exit and no file I/O, and carries no message text. Three checks, all from the build's own outputs:

- every core object (each `native/src/core/*.c` the build compiled, and the generated C API: found by listing the
  folder, so a new core is checked the day it is added; among them the realistic loop's attitude estimator, IMU,
  mixer and multirotor cores, which no controller's image links) refers, outside the cores, only to the C library and compiler
  runtime functions of `ALLOWED` (nm -u of the objects);
- no core object and no image holds a message literal of a core source in a section that is loaded (the string
  literals of the sources with a letter and at least `MIN_LITERAL` characters, searched in the objects' and the
  image's SHF_ALLOC sections, not in their symbol tables or debug information);
- on a bare-metal target the whole image (cores, C library, test firmware) defines no symbol of a forbidden family
  (nm, with the linker map's "archive member included ... by" lines naming what pulled it in). A Linux program
  cannot meet that (glibc's start-up links exit and stdio, and static glibc's memcpy, an IFUNC, its dynamic-linker
  support with it), so on aarch64 Linux the first two checks are the guarantee.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Iterable
from pathlib import Path

# The families a flight image may not link, by symbol name (newlib, newlib-nano, picolibc and glibc spellings).
FORBIDDEN: dict[str, re.Pattern[str]] = {
    "formatting": re.compile(
        r"^_*(?:v?[fsd]?n?i?printf|v?[fs]?i?scanf|asn?printf)(?:_r|_chk|_l)?$|^_*s?vf\w*printf|^_printf_|^_*i?dtoa"
        r"|^__ssputs|^__sprint_r|^_*strto(?:d|f|ld)(?:_r|_l)?$|^_*[efg]cvt(?:_r)?$|^_*atof$"
    ),
    "heap": re.compile(r"^_*(?:malloc|free|calloc|realloc|reallocarray|memalign|sbrk|brk)(?:_r)?$|^_*malloc_\w+|^__libc_malloc"),
    "exit": re.compile(r"^_*(?:exit|Exit|abort|atexit|on_exit|__call_exitprocs|assert_func|assert_fail|__assert)(?:_r)?$"),
    "file I/O": re.compile(
        r"^_*(?:f?open|f?close|f?read|f?write|lseek|fstat|isatty|fflush|f?puts|f?putc|putchar|f?getc|fgets|setvbuf)"
        r"(?:64)?(?:_r|_unlocked)?$|^__sinit$|^__sfp\w*|^_fwalk\w*|^__s(?:wsetup|makebuf|refill|flush)_r$"
    ),
    # the cores never read or change the floating-point environment (docs/embedded.md, "The flight API")
    "floating-point environment": re.compile(
        r"^_*fe(?:getenv|setenv|holdexcept|updateenv|clearexcept|raiseexcept|testexcept|getround|setround|enableexcept"
        r"|disableexcept|getexceptflag|setexceptflag)$"
    ),
}
# What the cores may take from outside themselves, and why: the memory functions of C99 (struct copies and clears),
# the functions IEEE-754 defines exactly (no platform's rounding in them), in the float32 build the C library's
# single-precision sin, cos, exp, pow and atan2 (qc_real.h; atan2: the controllers that fly), and the compiler's
# runtime helpers (soft double on the Cortex-M4F, 64-bit integer division). Anything else a core calls is refused
# until it is added here with its reason.
ALLOWED = frozenset(
    {"memcpy", "memset", "memcmp", "memmove", "sqrt", "fabs", "floor", "sqrtf", "fabsf", "floorf"}
    | {"sinf", "cosf", "expf", "powf", "atan2f"}
)
RUNTIME_HELPER = re.compile(
    r"^__aeabi_\w+$"
    r"|^__(?:add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|unord|fix|fixuns|float|floatun|extend|trunc)\w*[sdt]f[2-4]?$"
    r"|^__(?:u?div|u?mod|u?divmod)[sd]i[34]$"
)
MIN_LITERAL = 5  # shorter literals ("nan", "%.*g") are not told apart from a library's bytes reliably
_LITERAL = re.compile(r'"((?:[^"\\\n]|\\.)*)"')
_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)
_ESCAPES = {"n": "\n", "t": "\t", "\\": "\\", '"': '"', "'": "'", "0": "\0"}


def family(symbol: str) -> str | None:
    """The forbidden family `symbol` belongs to, or None."""
    return next((name for name, pattern in FORBIDDEN.items() if pattern.search(symbol)), None)


def message_literals(sources: Iterable[Path]) -> set[str]:
    """The string literals of C sources (not in comments, not #include names) that hold a letter and at least
    MIN_LITERAL characters: what a message of the cores is made of."""
    out: set[str] = set()
    for path in sources:
        text = _COMMENT.sub(" ", path.read_text(encoding="utf-8"))
        for line in text.splitlines():
            if line.lstrip().startswith("#"):
                continue
            for m in _LITERAL.finditer(line):
                s = re.sub(r"\\(.)", lambda e: _ESCAPES.get(e.group(1), e.group(1)), m.group(1))
                if len(s) >= MIN_LITERAL and re.search(r"[A-Za-z]", s):
                    out.add(s)
    return out


def loaded_bytes(elf: Path) -> bytes:
    """The contents of the SHF_ALLOC sections of an ELF file (what is loaded: code, constants, data), concatenated;
    not the symbol tables, names or debug information."""
    data = elf.read_bytes()
    if data[:4] != b"\x7fELF":
        raise ValueError(f"{elf}: not an ELF file")
    wide, order = data[4] == 2, "<" if data[5] == 1 else ">"
    if wide:
        (shoff,) = struct.unpack_from(order + "Q", data, 0x28)
        shentsize, shnum = struct.unpack_from(order + "HH", data, 0x3A)
        header, fields = order + "IIQQQQ", (1, 2, 4, 5)
    else:
        (shoff,) = struct.unpack_from(order + "I", data, 0x20)
        shentsize, shnum = struct.unpack_from(order + "HH", data, 0x2E)
        header, fields = order + "IIIIII", (1, 2, 4, 5)
    chunks = []
    for i in range(shnum):
        values = struct.unpack_from(header, data, shoff + i * shentsize)
        sh_type, flags, offset, size = (values[j] for j in fields)
        if flags & 0x2 and sh_type != 8:  # SHF_ALLOC, not SHT_NOBITS (.bss)
            chunks.append(data[offset : offset + size])
    return b"\0".join(chunks)


def literals_in(elf: Path, literals: set[str]) -> list[str]:
    """The literals found in the loaded sections of `elf`, sorted."""
    blob = loaded_bytes(elf)
    return sorted(s for s in literals if s.encode("utf-8", "replace") in blob)


def undefined_by_object(nm_u: str) -> dict[str, set[str]]:
    """{object name: its undefined symbols} from `nm -u a.o b.o ...` (one "file:" heading per object)."""
    out: dict[str, set[str]] = {}
    current = None
    for line in nm_u.splitlines():
        if line.endswith(":") and not line.startswith(" "):
            current = Path(line[:-1]).name
            out[current] = set()
        elif line.strip() and current is not None:
            out[current].add(line.split()[-1])
    return out


def defined_symbols(nm_out: str) -> set[str]:
    """The symbols `nm` lists as defined (any type but U, w and v)."""
    names = set()
    for line in nm_out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[-2] not in ("U", "w", "v"):
            names.add(parts[-1])
    return names


def foreign_references(undefined: dict[str, set[str]], core_defined: set[str]) -> list[str]:
    """Each reference of a core object to something neither another core nor ALLOWED nor a runtime helper defines:
    "<object>: <symbol> (<family>)"."""
    out = []
    for obj, names in sorted(undefined.items()):
        for name in sorted(names - core_defined):
            if name in ALLOWED or RUNTIME_HELPER.match(name):
                continue
            out.append(f"{obj} calls {name} ({family(name) or 'not in the allowed C library functions'})")
    return out


def pulled_in_by(map_text: str) -> dict[str, str]:
    """{archive member: "file (symbol)" that pulled it in} from the linker map's first section."""
    head = map_text.split("Archive member included to satisfy reference by file (symbol)", 1)
    if len(head) < 2:
        return {}
    section = re.split(r"\n(?:Discarded input sections|Allocating common symbols|Memory Configuration)", head[1], maxsplit=1)[0]
    lines = [line for line in section.splitlines() if line.strip()]
    out = {}
    for member, reason in zip(lines[::2], lines[1::2], strict=False):
        out[Path(member.strip()).name] = " ".join(Path(w).name if "/" in w else w for w in reason.split())
    return out


def _origins(map_text: str) -> list[tuple[int, int, str]]:
    """(address, size, input file) of every input section the linker placed (the map after 'Linker script and memory
    map'; a section name too long for its line puts the numbers on the next)."""
    text = map_text.split("Linker script and memory map", 1)[-1]
    out = []
    for m in re.finditer(r"^(?: \S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", text, re.M):
        size = int(m.group(2), 16)
        if size:
            out.append((int(m.group(1), 16), size, Path(m.group(3).strip()).name))
    return out


def forbidden_in_image(nm_out: str, map_text: str) -> list[str]:
    """Each symbol of a forbidden family the image defines, with the input file it is in and what pulled that in
    (the linker map)."""
    origins, why = _origins(map_text), pulled_in_by(map_text)
    out = []
    for line in nm_out.splitlines():
        parts = line.split()
        if len(parts) != 3 or parts[1] in ("U", "w", "v") or family(parts[2]) is None:
            continue
        address = int(parts[0], 16)
        member = next((f for a, n, f in origins if a <= address < a + n), None)
        origin = ""
        if member:
            origin = f", in {member}" + (f", pulled in by {why[member]}" if member in why else "")
        out.append(f"{parts[2]} ({family(parts[2])}{origin})")
    # what the firmware's own objects pulled in first: the cause, before what the C library brought with it
    return sorted(set(out), key=lambda s: (".a(" in s.rsplit("pulled in by", 1)[-1], s))


def summary(problems: list[str], shown: int = 12) -> str:
    """The first `shown` problems joined, and how many more there are."""
    more = f"; and {len(problems) - shown} more" if len(problems) > shown else ""
    return "; ".join(problems[:shown]) + more
