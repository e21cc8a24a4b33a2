"""Builds the native FMUs (FMI 2.0 and FMI 3.0 Co-Simulation, in C) of a model from its Python FMU.

From the Python FMU's modelDescription.xml come the variable table compiled into the binary
(native/gen_vars.py) and the native model description (the same model name, variables, value
references, causalities, variabilities, units, ranges, descriptions, start values and dependencies).
The C sources are compiled with gcc into binaries/linux64 (FMI 3: binaries/x86_64-linux), optionally
cross-compiled for Windows (zig), and shipped in sources/ (FMI 2: <SourceFiles>; FMI 3:
sources/buildDescription.xml) with documentation/index.html; the archive is deterministic and checked
with `fmpy validate`.

Which C files an FMU needs is found from the objects: the FMI layer and the model file, then every
file that defines a symbol one of them uses (so a new core file needs no list to be edited).
"""

from __future__ import annotations

import copy
import hashlib
import html
import importlib.util
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from types import ModuleType
from xml.dom import minidom
from xml.etree import ElementTree as ET

from .archive import write_fmu
from .catalog import FMU_DIR, NATIVE_DIR, ROOT

NATIVE = ROOT / "native"
DEFAULT_OUT = NATIVE_DIR  # fmi2/<Model>.fmu and fmi3/<Model>.fmu
DEFAULT_PYTHON_FMUS = FMU_DIR

# IEEE semantics (no contraction into fused multiply-add, no fast-math, libm calls kept as calls: the
# same operations as CPython, bit for bit), position-independent, and only the FMI functions exported.
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fno-builtin", "-fPIC", "-fvisibility=hidden")
WARNINGS = ("-Wall", "-Wextra")
PLATFORM = {2: "linux64", 3: "x86_64-linux"}
FMI_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
ALLOWED_LIBRARIES = {"libc.so.6", "libm.so.6"}
LOG_CATEGORIES = (
    ("logStatusError", "Errors (always reported): refused calls and values, core failures, with instance, function and time."),
    ("logStatusWarning", "Warnings."),
    ("logStatusDiscard", "Status queries that have no answer (fmi2GetStatus and the like)."),
    ("logAll", "Everything, including instantiation, reset and FMU state restores."),
)
GENERATION_TOOL = "quadcosim native build (C99, gcc)"
TOKEN_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


class NativeBuildError(RuntimeError):
    """A native FMU could not be built or validated; the message names the model, the FMI version and the reason."""


def native_models() -> list[str]:
    """The models with a native implementation: one `native/src/models/<Model>.c` each (qc_* are shared helpers)."""
    return sorted(p.stem for p in (NATIVE / "src" / "models").glob("*.c") if not p.stem.startswith("qc_"))


def fmi_headers_dir() -> Path:
    """The FMI 2.0 and 3.0 standard headers (FMPy ships both)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _gen_vars() -> ModuleType:
    spec = importlib.util.spec_from_file_location("quadcosim_native_gen_vars", NATIVE / "gen_vars.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# -- sources ------------------------------------------------------------------------------------------


def _candidate_sources(model: str, fmi_version: int) -> list[Path]:
    """Every file a native FMU of `model` may need, to be staged flat (one folder, unique names)."""
    src = NATIVE / "src"
    files = sorted((NATIVE / "include").glob("*.h"))
    files += sorted((src / "common").glob("*.[ch]"))
    files += sorted((src / f"fmi{fmi_version}").glob("*.[ch]"))
    files += sorted((src / "core").glob("*.[ch]"))
    files += sorted((src / "models").glob("qc_*.[ch]"))
    files.append(src / "models" / f"{model}.c")
    files += [fmi_headers_dir() / h for h in FMI_HEADERS[fmi_version]]
    return files


def _stage_sources(model: str, fmi_version: int, vars_h: str, stage: Path) -> None:
    stage.mkdir(parents=True)
    seen: dict[str, Path] = {}
    for f in _candidate_sources(model, fmi_version):
        if not f.is_file():
            raise NativeBuildError(f"{model} (FMI {fmi_version}): source {f} is missing")
        if f.name in seen:
            raise NativeBuildError(f"{model} (FMI {fmi_version}): two sources named {f.name}: {seen[f.name]} and {f}")
        seen[f.name] = f
        shutil.copyfile(f, stage / f.name)
    (stage / f"{model}_vars.h").write_text(vars_h)
    _write_build_header(stage, model, fmi_version, TOKEN_PLACEHOLDER)


def _write_build_header(stage: Path, model: str, fmi_version: int, token: str) -> None:
    (stage / "qc_build.h").write_text(
        f"/* qc_build.h: written by quadcosim/fmus/native.py for {model}, FMI {fmi_version}.0 (do not edit). */\n"
        f'#define QC_INSTANTIATION_TOKEN "{token}"\n'
    )


def _run(cmd: list[str], cwd: Path, what: str) -> str:
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300)
    except FileNotFoundError as exc:
        raise NativeBuildError(f"{what}: {cmd[0]} not found ({exc})") from None
    except subprocess.TimeoutExpired:
        raise NativeBuildError(f"{what}: {cmd[0]} did not finish in 300 s") from None
    if proc.returncode != 0:
        raise NativeBuildError(f"{what}: {' '.join(cmd)} failed (exit {proc.returncode}):\n{proc.stderr.strip()}")
    return proc.stdout


def _compile(cc: str, stage: Path, sources: list[str], what: str) -> None:
    """Compile `sources` (staged in `stage`) into stage/obj/<stem>.o with one compiler run."""
    obj = stage / "obj"
    obj.mkdir(exist_ok=True)
    _run(
        [cc, *CFLAGS, *WARNINGS, "-I..", "-c", *[f"../{name}" for name in sources]],
        obj,
        f"{what}: compiling {', '.join(sources)}",
    )


def _symbols(stage: Path, obj: str, what: str) -> tuple[set[str], set[str]]:
    """(defined global symbols, undefined symbols) of an object file."""
    out = _run(["nm", "-g", f"obj/{obj}.o"], stage, f"{what}: nm {obj}.o")
    defined, undefined = set(), set()
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0] == "U":
            undefined.add(parts[1])
        elif len(parts) == 3:
            defined.add(parts[2])
    return defined, undefined


def _needed_sources(model: str, fmi_version: int, stage: Path, what: str) -> list[str]:
    """The .c files the FMU links: the layer and the model, and whatever defines a symbol they need."""
    c_files = sorted(p.name for p in stage.glob("*.c"))
    _compile("gcc", stage, c_files, what)
    table = {Path(c).stem: _symbols(stage, Path(c).stem, what) for c in c_files}
    provider: dict[str, str] = {}
    for stem, (defined, _) in table.items():
        for sym in defined:
            if sym in provider:
                raise NativeBuildError(f"{what}: symbol {sym} is defined in both {provider[sym]}.c and {stem}.c")
            provider.setdefault(sym, stem)
    needed = [f"qc_fmi{fmi_version}", model]
    todo = list(needed)
    while todo:
        for sym in sorted(table[todo.pop()][1]):
            stem = provider.get(sym)
            if stem is not None and stem not in needed:
                needed.append(stem)
                todo.append(stem)
    return sorted(f"{stem}.c" for stem in needed)


def _needed_headers(stage: Path, c_files: list[str], what: str) -> list[str]:
    """The headers those files include (gcc -MM), all of them staged beside them."""
    out = _run(["gcc", "-std=c99", "-I.", "-MM", *c_files], stage, f"{what}: gcc -MM")
    names = set(out.replace("\\\n", " ").split())
    return sorted(n for n in names if n.endswith(".h") and (stage / n).is_file() and "/" not in n)


def _link(cc: str, stage: Path, objs: list[str], dest: Path, what: str, extra: tuple[str, ...] = ()) -> None:
    _run([cc, "-shared", *extra, "-o", str(dest), *[f"obj/{Path(o).stem}.o" for o in objs], "-lm"], stage, f"{what}: linking")


def expected_exports(fmi_version: int) -> set[str]:
    """Every function name the standard's header declares (what the binary must export, and nothing else)."""
    header = (fmi_headers_dir() / FMI_HEADERS[fmi_version][0]).read_text()
    if fmi_version == 2:
        return set(re.findall(r"FMI2_Export\s+fmi2\w+TYPE\s+(fmi2\w+)\s*;", header))
    return set(re.findall(r"#define\s+(fmi3\w+)\s+fmi3FullName\(", header))


def check_elf(so: Path, fmi_version: int, what: str) -> None:
    """The binary exports exactly the FMI functions and needs only libc and libm."""
    out = _run(["nm", "-D", "--defined-only", str(so)], so.parent, f"{what}: nm -D")
    exported = {line.split()[-1] for line in out.splitlines() if line.strip()}
    expected = expected_exports(fmi_version)
    if exported != expected:
        raise NativeBuildError(
            f"{what}: {so.name} exports {sorted(exported - expected)} beyond the FMI functions "
            f"and lacks {sorted(expected - exported)}"
        )
    dyn = _run(["objdump", "-p", str(so)], so.parent, f"{what}: objdump -p")
    needed = set(re.findall(r"NEEDED\s+(\S+)", dyn))
    if not needed <= ALLOWED_LIBRARIES:
        raise NativeBuildError(f"{what}: {so.name} needs {sorted(needed - ALLOWED_LIBRARIES)} beyond libc and libm")


# -- model description ------------------------------------------------------------------------------


def _python_md(python_fmu: Path, model: str, fmi_version: int) -> bytes:
    try:
        with zipfile.ZipFile(python_fmu) as zf:
            return zf.read("modelDescription.xml")
    except (OSError, KeyError, zipfile.BadZipFile) as exc:
        raise NativeBuildError(f"{model} (FMI {fmi_version}): cannot read the Python FMU {python_fmu}: {exc}") from None


def _variables(py_root: ET.Element) -> list[ET.Element]:
    return py_root.find("ModelVariables").findall("ScalarVariable")


def _initial_dependencies(py_root: ET.Element) -> dict[int, list[int]]:
    """Dependencies (1-based indices) of each initial unknown: the Python FMU's where it declares them, else
    the output's direct input dependencies and the parameters (every output is calculated from them)."""
    svs = _variables(py_root)
    params = [i for i, sv in enumerate(svs, start=1) if sv.get("causality") == "parameter"]
    ms = py_root.find("ModelStructure")
    direct = {int(u.get("index")): [int(d) for d in (u.get("dependencies") or "").split()] for u in ms.find("Outputs")}
    deps: dict[int, list[int]] = {}
    for u in ms.find("InitialUnknowns"):
        index = int(u.get("index"))
        given = u.get("dependencies")
        deps[index] = [int(d) for d in given.split()] if given is not None else sorted(set(direct.get(index, [])) | set(params))
    return deps


def _pretty(root: ET.Element) -> bytes:
    for el in root.iter():  # the layout of the parsed Python model description goes; minidom lays it out again
        if el.text is not None and not el.text.strip():
            el.text = None
        if el.tail is not None and not el.tail.strip():
            el.tail = None
    return minidom.parseString(ET.tostring(root, encoding="unicode")).toprettyxml(indent="  ", encoding="UTF-8")


def model_description_fmi2(py_root: ET.Element, sources: list[str], token: str) -> bytes:
    """The FMI 2.0 modelDescription.xml: the Python FMU's, with the native CoSimulation capabilities."""
    root = copy.deepcopy(py_root)
    model = root.get("modelName")
    root.set("guid", token)
    root.set("generationTool", GENERATION_TOOL)
    cs = root.find("CoSimulation")
    cs.attrib.clear()
    cs.attrib.update(
        {
            "modelIdentifier": model,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false",
        }
    )
    for child in list(cs):
        cs.remove(child)
    sf = ET.SubElement(cs, "SourceFiles")
    for name in sources:
        if name.endswith(".c"):
            ET.SubElement(sf, "File", {"name": name})
    old = root.find("LogCategories")
    at = list(root).index(old) if old is not None else list(root).index(root.find("DefaultExperiment"))
    if old is not None:
        root.remove(old)
    root.insert(at, _log_categories())
    initial = _initial_dependencies(py_root)
    for u in root.find("ModelStructure").find("InitialUnknowns"):
        u.set("dependencies", " ".join(str(d) for d in initial[int(u.get("index"))]))
    return _pretty(root)


def _log_categories() -> ET.Element:
    lc = ET.Element("LogCategories")
    for name, description in LOG_CATEGORIES:
        ET.SubElement(lc, "Category", {"name": name, "description": description})
    return lc


def model_description_fmi3(py_root: ET.Element, token: str) -> bytes:
    """The FMI 3.0 modelDescription.xml: the Python FMU's variables as Float64 / Int32, plus `time`."""
    model = py_root.get("modelName")
    svs = _variables(py_root)
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0", "modelName": model, "instantiationToken": token})
    for key in ("description", "author", "license", "version"):
        if py_root.get(key) is not None:
            root.set(key, py_root.get(key))
    root.set("generationTool", GENERATION_TOOL)
    root.set("variableNamingConvention", py_root.get("variableNamingConvention", "flat"))
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": model,
            "needsExecutionTool": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canGetAndSetFMUState": "true",
            "canSerializeFMUState": "true",
            "providesDirectionalDerivatives": "false",
            "providesAdjointDerivatives": "false",
            "providesPerElementDependencies": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "maxOutputDerivativeOrder": "0",
            "providesIntermediateUpdate": "false",
            "mightReturnEarlyFromDoStep": "false",
            "canReturnEarlyAfterIntermediateUpdate": "false",
            "hasEventMode": "false",
            "providesEvaluateDiscreteStates": "false",
        },
    )
    units = copy.deepcopy(py_root.find("UnitDefinitions"))
    if units is None:
        units = ET.Element("UnitDefinitions")
    if not any(u.get("name") == "s" for u in units):
        ET.SubElement(units, "Unit", {"name": "s"}).append(ET.Element("BaseUnit", {"s": "1"}))
        units[:] = sorted(units, key=lambda u: u.get("name"))
    root.append(units)
    root.append(_log_categories())
    de = py_root.find("DefaultExperiment")
    if de is not None:
        ET.SubElement(root, "DefaultExperiment", dict(de.attrib))
    mv = ET.SubElement(root, "ModelVariables")
    time_vr = len(svs)
    ET.SubElement(
        mv,
        "Float64",
        {
            "name": "time",
            "valueReference": str(time_vr),
            "causality": "independent",
            "variability": "continuous",
            "description": "simulation time",
            "unit": "s",
        },
    )
    vr_of = {}
    for i, sv in enumerate(svs, start=1):
        vr_of[i] = sv.get("valueReference")
        typ = sv[0]
        tag = {"Real": "Float64", "Integer": "Int32"}.get(typ.tag)
        if tag is None:
            raise NativeBuildError(
                f"{model} (FMI 3): variable {sv.get('name')} has type {typ.tag}, which has no FMI 3 mapping here"
            )
        attrs = {"name": sv.get("name"), "valueReference": sv.get("valueReference")}
        for key in ("description", "causality", "variability", "initial"):
            if sv.get(key) is not None:
                attrs[key] = sv.get(key)
        for key in ("start", "min", "max") + (("unit",) if tag == "Float64" else ()):
            if typ.get(key) is not None:
                attrs[key] = typ.get(key)
        ET.SubElement(mv, tag, attrs)
    ms = ET.SubElement(root, "ModelStructure")
    py_ms = py_root.find("ModelStructure")
    for u in py_ms.find("Outputs"):
        deps = " ".join(vr_of[int(d)] for d in (u.get("dependencies") or "").split())
        ET.SubElement(ms, "Output", {"valueReference": vr_of[int(u.get("index"))], "dependencies": deps})
    for index, deps in _initial_dependencies(py_root).items():
        ET.SubElement(ms, "InitialUnknown", {"valueReference": vr_of[index], "dependencies": " ".join(vr_of[d] for d in deps)})
    return _pretty(root)


def build_description(model: str, sources: list[str]) -> bytes:
    """sources/buildDescription.xml (FMI 3): one C99 source file set, the flags, libm."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    bc = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": model})
    sfs = ET.SubElement(bc, "SourceFileSet", {"language": "C99", "compiler": "gcc", "compilerOptions": " ".join(CFLAGS[1:])})
    for name in sources:
        if name.endswith(".c"):
            ET.SubElement(sfs, "SourceFile", {"name": name})
    ET.SubElement(bc, "Library", {"name": "m", "description": "libm (the C math library)"})
    return _pretty(root)


def instantiation_token(model: str, fmi_version: int, md_with_placeholder: bytes, sources: dict[str, bytes]) -> str:
    """A GUID from the content: the model description (token left out) and every shipped source."""
    h = hashlib.sha256(f"{model}\0FMI {fmi_version}\0".encode())
    h.update(md_with_placeholder)
    for name in sorted(sources):
        h.update(name.encode() + b"\0" + sources[name] + b"\0")
    return "{" + str(uuid.UUID(h.hexdigest()[:32], version=5)) + "}"


# -- documentation ----------------------------------------------------------------------------------


def _opening_comment(text: str) -> str:
    m = re.match(r"\s*/\*(.*?)\*/", text, flags=re.S)
    if not m:
        return ""
    return "\n".join(
        line.strip()[2:] if line.strip().startswith("* ") else line.strip().lstrip("*")
        for line in m.group(1).strip("\n").splitlines()
    ).strip()


def documentation(model: str, fmi_version: int, py_root: ET.Element, sources: dict[str, bytes], platforms: list[str]) -> bytes:
    """documentation/index.html: what the FMU is, the equations (the C files' headers), the variables."""
    eq_files = [n for n in sorted(sources) if n.endswith(".c") and not n.startswith(("qc_fmi", "qc_instance", "qc_fmt"))]
    eq_files.sort(key=lambda n: (n != f"{model}.c", n))
    sections = "".join(
        f"<h3><code>{html.escape(n)}</code></h3><pre>{html.escape(_opening_comment(sources[n].decode()))}</pre>" for n in eq_files
    )
    svs = _variables(py_root)
    names = {i: sv.get("name") for i, sv in enumerate(svs, start=1)}
    direct = {
        int(u.get("index")): [names[int(d)] for d in (u.get("dependencies") or "").split()]
        for u in py_root.find("ModelStructure").find("Outputs")
    }
    rows = []
    for i, sv in enumerate(svs, start=1):
        typ = sv[0]
        rng = ""
        if typ.get("min") is not None or typ.get("max") is not None:
            rng = f"[{typ.get('min', '')}, {typ.get('max', '')}]"
        cells = (
            sv.get("name"),
            sv.get("valueReference"),
            sv.get("causality"),
            sv.get("variability"),
            {"Real": "Float64", "Integer": "Int32"}[typ.tag] if fmi_version == 3 else typ.tag,
            typ.get("unit", ""),
            typ.get("start", ""),
            rng,
            ", ".join(direct.get(i, [])),
            sv.get("description", ""),
        )
        rows.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
    plats = ", ".join(f"<code>binaries/{p}</code>" for p in platforms)
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{model}</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:2px 6px;font-size:90%}}pre{{background:#f6f6f6;padding:1em}}</style></head>
<body><h1>{model}</h1><p>{html.escape(py_root.get("description", ""))}</p>
<p>FMI {fmi_version}.0 Co-Simulation, native: C99 compiled with <code>{html.escape(" ".join(CFLAGS))}</code>,
linked against libc and libm only. Binaries: {plats}. It needs nothing else: no Python, no environment
variables, no resources. The C sources are in <code>sources/</code> ({
        "the CoSimulation element lists them" if fmi_version == 2 else "<code>sources/buildDescription.xml</code>"
    }) for other platforms. It computes what the Python FMU of the same name
computes (the same operations in the same order, so the same doubles).</p>
<p>Errors are reported as fmi{fmi_version}Error with a log line naming the instance, the function, the variable or value
and the time: a non-finite input or parameter (refused, the last finite value kept), a parameter out of range (at
fmi{fmi_version}ExitInitializationMode; a tunable one at the next step), a fixed parameter set after initialization,
a step size that is not finite and &gt; 0, a communication point that is not the instance's time (within
1e-9 max(1, |t|)), a call in the wrong state, an unknown value reference or one of another type, a core failure
in a step (the outputs keep their last finite values). After an error the instance refuses further steps until
fmi{fmi_version}Reset or the restore of an FMU state saved before; FMU states of another model or build are refused.</p>
<h2>Equations</h2>{sections}
<h2>Variables</h2><table><tr><th>name</th><th>value reference</th><th>causality</th><th>variability</th><th>type</th>
<th>unit</th><th>start</th><th>range</th><th>direct dependencies</th><th>description</th></tr>{"".join(rows)}</table>
</body></html>
"""
    return page.encode()


# -- archive ------------------------------------------------------------------------------------------


def validate_fmu(path: Path) -> list[str]:
    from fmpy.validation import validate_fmu as fmpy_validate

    return [str(p) for p in fmpy_validate(str(path))]


# -- optional cross compilation -------------------------------------------------------------------------


def zig_cc() -> list[str] | None:
    """The zig C compiler (`pip install ziglang`) as a command, or None when it is not installed."""
    if importlib.util.find_spec("ziglang") is None:
        return None
    return [sys.executable, "-m", "ziglang", "cc"]


def _cross_compile(stage: Path, c_files: list[str], model: str, fmi_version: int, what: str) -> dict[str, bytes]:
    """Binaries for the other platforms, built with zig cc, their exports checked: {FMU path: bytes}; {} without zig."""
    zig = zig_cc()
    if zig is None:
        return {}
    out: dict[str, bytes] = {}
    for target, platforms, suffix, exports in CROSS_TARGETS:
        if fmi_version not in platforms:
            continue
        rel = f"cross/{target}/{model}{suffix}"
        lib = stage / rel
        lib.parent.mkdir(parents=True)
        # stripped, and the output named relative to the stage: no temporary path ends up in the binary
        cmd = [*zig, "-target", target, *CFLAGS, "-s", "-I.", "-shared", "-o", rel, *c_files]
        if suffix == ".dylib":
            cmd.insert(-len(c_files), f"-Wl,-install_name,@rpath/{model}{suffix}")
        proc = subprocess.run(cmd, cwd=stage, capture_output=True, text=True, timeout=900)
        if proc.returncode != 0:
            raise NativeBuildError(f"{what}: zig cc -target {target} failed:\n{proc.stderr.strip()}")
        exported = set(exports(lib.read_bytes()))
        expected = expected_exports(fmi_version)
        if exported != expected:
            raise NativeBuildError(
                f"{what}: {target} {lib.name} exports {sorted(exported - expected)} beyond the FMI functions "
                f"and lacks {sorted(expected - exported)}"
            )
        out[f"binaries/{platforms[fmi_version]}/{model}{suffix}"] = lib.read_bytes()
    return out


# What the macOS linker defines in every dylib (the image header, the C++ ABI's DSO handle): not exports of ours.
MACHO_LINKER_SYMBOLS = {"_mh_dylib_header", "__dso_handle"}


def macho_exports(data: bytes) -> list[str]:
    """The external symbols a Mach-O (macOS dylib) defines, from its LC_SYMTAB, read with the standard library."""
    import struct

    if struct.unpack_from("<I", data, 0)[0] != 0xFEEDFACF:
        raise NativeBuildError("not a 64-bit little-endian Mach-O file")
    ncmds = struct.unpack_from("<I", data, 16)[0]
    at = 32
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, at)
        if cmd == 0x2:  # LC_SYMTAB
            symoff, nsyms, stroff, _ = struct.unpack_from("<IIII", data, at + 8)
            names = []
            for i in range(nsyms):
                strx, n_type = struct.unpack_from("<IB", data, symoff + 16 * i)
                # defined in a section (N_SECT), external (N_EXT), not private (N_PEXT), not a debug entry
                if n_type & 0xE0 == 0 and n_type & 0x0E == 0x0E and n_type & 0x01 and not n_type & 0x10:
                    p = stroff + strx
                    names.append(data[p : data.index(b"\0", p)].decode().removeprefix("_"))
            return [n for n in names if n not in MACHO_LINKER_SYMBOLS]
        at += size
    return []


def pe_exports(data: bytes) -> list[str]:
    """The names in a PE (Windows DLL) export table, read with the standard library."""
    import struct

    pe = struct.unpack_from("<I", data, 0x3C)[0]
    if data[pe : pe + 4] != b"PE\0\0":
        raise NativeBuildError("not a PE file")
    n_sections, opt_size = struct.unpack_from("<H", data, pe + 6)[0], struct.unpack_from("<H", data, pe + 20)[0]
    opt = pe + 24
    magic = struct.unpack_from("<H", data, opt)[0]
    dirs = opt + (112 if magic == 0x20B else 96)
    export_rva = struct.unpack_from("<I", data, dirs)[0]
    if export_rva == 0:
        return []
    sections = []
    for i in range(n_sections):
        s = opt + opt_size + 40 * i
        vsize, vaddr, rsize, raddr = struct.unpack_from("<IIII", data, s + 8)
        sections.append((vaddr, max(vsize, rsize), raddr))

    def offset(rva: int) -> int:
        for vaddr, size, raddr in sections:
            if vaddr <= rva < vaddr + size:
                return rva - vaddr + raddr
        raise NativeBuildError(f"RVA {rva:#x} outside every section")

    e = offset(export_rva)
    n_names, _, names_rva = struct.unpack_from("<III", data, e + 24)
    names_at = offset(names_rva)
    out = []
    for i in range(n_names):
        p = offset(struct.unpack_from("<I", data, names_at + 4 * i)[0])
        out.append(data[p : data.index(b"\0", p)].decode())
    return out


# zig target, FMU platform folder per FMI version, library suffix, export reader. FMI 2 names one macOS
# platform (darwin64, x86_64); FMI 3 tells x86_64 and aarch64 apart.
CROSS_TARGETS = (
    ("x86_64-windows-gnu", {2: "win64", 3: "x86_64-windows"}, ".dll", pe_exports),
    ("x86_64-macos", {2: "darwin64", 3: "x86_64-darwin"}, ".dylib", macho_exports),
    ("aarch64-macos", {3: "aarch64-darwin"}, ".dylib", macho_exports),
)


# -- the build --------------------------------------------------------------------------------------


def build_native(
    model: str, fmi_version: int, out_dir: Path, python_fmu: Path, validate: bool = True, cross: bool = True
) -> Path:
    """Build `out_dir`/<model>.fmu, FMI `fmi_version` (2 or 3) Co-Simulation, from the Python FMU `python_fmu`
    (`cross`: also the Windows and macOS binaries, when zig is installed)."""
    what = f"{model} (FMI {fmi_version})"
    if fmi_version not in (2, 3):
        raise NativeBuildError(f"{model}: FMI version {fmi_version!r} is not 2 or 3")
    if model not in native_models():
        raise NativeBuildError(f"{model}: no native model (native/src/models/{model}.c); known: {', '.join(native_models())}")
    if shutil.which("gcc") is None:
        raise NativeBuildError(f"{what}: gcc not found (a C compiler is needed to build the native FMUs)")
    py_md = _python_md(Path(python_fmu), model, fmi_version)
    py_root = ET.fromstring(py_md)
    if py_root.get("modelName") != model or py_root.get("fmiVersion") != "2.0":
        raise NativeBuildError(
            f"{what}: {python_fmu} is the FMI {py_root.get('fmiVersion')} FMU of "
            f"{py_root.get('modelName')!r}, not the Python FMU of {model}"
        )
    gen_vars = _gen_vars()
    try:
        vars_h = gen_vars.vars_header(py_md)
    except gen_vars.VarsError as exc:
        raise NativeBuildError(f"{what}: {exc}") from None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plat = PLATFORM[fmi_version]
    with tempfile.TemporaryDirectory(prefix=f"native_{model}_{fmi_version}_") as tmp:
        stage = Path(tmp) / "src"
        _stage_sources(model, fmi_version, vars_h, stage)
        c_files = _needed_sources(model, fmi_version, stage, what)
        shipped = sorted(set(c_files) | set(_needed_headers(stage, c_files, what)))
        sources = {n: (stage / n).read_bytes() for n in shipped if n != "qc_build.h"}
        if fmi_version == 2:
            md_of = lambda token: model_description_fmi2(py_root, shipped, token)  # noqa: E731
        else:
            md_of = lambda token: model_description_fmi3(py_root, token)  # noqa: E731
        token = instantiation_token(model, fmi_version, md_of(TOKEN_PLACEHOLDER), sources)
        md = md_of(token)
        _write_build_header(stage, model, fmi_version, token)
        sources["qc_build.h"] = (stage / "qc_build.h").read_bytes()
        _compile("gcc", stage, [f"qc_fmi{fmi_version}.c"], what)  # the one file that includes qc_build.h
        so = Path(tmp) / f"{model}.so"
        _link("gcc", stage, c_files, so, what, ("-Wl,--no-undefined",))
        check_elf(so, fmi_version, what)
        files: dict[str, tuple[bytes, bool]] = {
            "modelDescription.xml": (md, False),
            f"binaries/{plat}/{model}.so": (so.read_bytes(), True),
        }
        platforms = [plat]
        for arc, data in (_cross_compile(stage, c_files, model, fmi_version, what) if cross else {}).items():
            files[arc] = (data, True)
            platforms.append(arc.split("/")[1])
        for name, data in sources.items():
            files[f"sources/{name}"] = (data, False)
        if fmi_version == 3:
            files["sources/buildDescription.xml"] = (build_description(model, shipped), False)
        files["documentation/index.html"] = (documentation(model, fmi_version, py_root, sources, platforms), False)
        dest = out_dir / f"{model}.fmu"
        write_fmu(dest, files)
    if validate:
        problems = validate_fmu(dest)
        if problems:
            raise NativeBuildError(f"{what}: fmpy validate found {len(problems)} problem(s): " + "; ".join(problems))
    return dest


def build_all_native(out_root: Path = DEFAULT_OUT, python_fmu_dir: Path = DEFAULT_PYTHON_FMUS, cross: bool = True) -> list[Path]:
    """Every native model, FMI 2 and FMI 3: `out_root`/fmi2/<Model>.fmu and `out_root`/fmi3/<Model>.fmu (with the
    Windows and macOS binaries when `cross` and zig is installed)."""
    built = []
    for model in native_models():
        python_fmu = Path(python_fmu_dir) / f"{model}.fmu"
        if not python_fmu.is_file():
            raise NativeBuildError(f"{model}: the Python FMU {python_fmu} is missing (build it first: python build_fmu.py)")
        for version in (2, 3):
            built.append(build_native(model, version, Path(out_root) / f"fmi{version}", python_fmu, cross=cross))
    return built
