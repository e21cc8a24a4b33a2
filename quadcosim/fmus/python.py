"""Builds the FMUs: bundles each slave with a collision-free copy of the core, writes a complete
modelDescription.xml, packs a deterministic archive and validates it with FMPy.

Deterministic: the same sources give byte-identical FMUs (fixed zip timestamps and order, no
generation date, GUID derived from the content). Identity: the bundled package is named
`qc_<hash>` and the slave module `<Model>_<hash>`, both from the content, so two different builds
loaded in one Python process cannot run each other's code (pythonfmu imports by module name, and
Python keeps the first module of a name for the whole process).
"""

from __future__ import annotations

import ast
import hashlib
import html
import importlib.util
import re
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

import pythonfmu
from pythonfmu.builder import FMI2_MODEL_OPTIONS  # noqa: F401  (documents the option names we set)

from plant_models.registry import MODELS as REGISTRY

from ..errors import BuildError
from . import buildcache
from .archive import write_fmu
from .built import record_built
from .catalog import FMU_DIR, MODELS, ROOT
from .docnotes import design_notes, design_section, equation_section, paper_paragraph

# Core sources every FMU bundles besides its own slave script (plain Python, standard library only at run
# time): the FMI runtime and the controllers' slave, then every module of the core packages (fmu_src/control;
# plant_models, with the registry of every FMU and the other models' slave).
RUNTIME = [
    "fmu_src/__init__.py",
    "fmu_src/fmi_runtime.py",
    "fmu_src/fmu_state.py",
    "fmu_src/controller_slave.py",
]
CORE_PACKAGES = ("fmu_src/control", "plant_models")


def bundled(root: Path = ROOT) -> list[str]:
    """The core sources (relative to `root`) every FMU bundles."""
    cores = [p.relative_to(root).as_posix() for pkg in CORE_PACKAGES for p in sorted((root / pkg).glob("*.py"))]
    return [*RUNTIME, *cores]


# SI decomposition of every unit used (FMI 2.0 BaseUnit exponents). The sensor's bias-walk densities, rad/s0.5
# and rad/s1.5 (rad s^-1/2, rad s^-3/2), have no BaseUnit: FMI 2.0 exponents are integers.
UNITS: dict[str, dict[str, str]] = {
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "rad/s2": {"rad": "1", "s": "-2"},
    "rad/s0.5": {},
    "rad/s1.5": {},
    "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "N.m/s": {"kg": "1", "m": "2", "s": "-3"},
    "kg.m2": {"kg": "1", "m": "2"},
    "s": {"s": "1"},
    "1/s": {"s": "-1"},
    "1/s2": {"s": "-2"},
    "Hz": {"s": "-1"},
    "1/rad": {"rad": "-1"},
    "s/rad": {"s": "1", "rad": "-1"},
    "s2/rad": {"s": "2", "rad": "-1"},
    "N.m.s": {"kg": "1", "m": "2", "s": "-1"},
    "1": {},
    # the realistic loop's (docs/realistic.md); its noise densities m/s1.5 and random walks m/s2.5 have no BaseUnit
    "m": {"m": "1"},
    "kg": {"kg": "1"},
    "N": {"kg": "1", "m": "1", "s": "-2"},
    "m/s2": {"m": "1", "s": "-2"},
    "m/s1.5": {},
    "m/s2.5": {},
    "N.s2/rad2": {"kg": "1", "m": "1", "rad": "-2"},
    "N.m.s2/rad2": {"kg": "1", "m": "2", "rad": "-2"},
}

DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "80.0", "stepSize": "0.001"}


@dataclass(frozen=True)
class BuiltFMU:
    name: str
    path: Path
    guid: str
    identity: str


def _content_hash(model: str, files: dict[str, bytes]) -> str:
    h = hashlib.sha256()
    h.update(f"{model}\0pythonfmu {pythonfmu.__version__}\0".encode())
    for rel in sorted(files):
        h.update(rel.encode() + b"\0" + files[rel] + b"\0")
    return h.hexdigest()


def _rewrite_imports(source: str, pkg: str) -> str:
    return re.sub(r"^(\s*)(from|import) (fmu_src|plant_models)\b", rf"\1\2 {pkg}.\3", source, flags=re.M)


CONTROLLER_SLAVE = '''"""FMU slave of {model}: {title} {reference} (written from its registry entry by fmus/python.py)."""

import fmu_src.controller_slave as _slave


class {model}(_slave.ControllerSlave):
    """{description}"""
'''

MODEL_SLAVE = '''"""FMU slave of {model}, the {role} (written from its registry entry by fmus/python.py)."""

import plant_models.model_slave as _slave


class {model}(_slave.ModelSlave):
    """{description}"""
'''


def slave_script(model: str, root: Path = ROOT) -> str:
    """The slave script of `model`, written from its registry entry (plant_models/registry.py): the shared slave of its kind
    under its name (the entry gives the rest: description, variables, parameters, core). `root` plays no part: the
    script is the same for every source tree."""
    entry = REGISTRY[model]
    kind = entry.controller
    if kind is None:
        return MODEL_SLAVE.format(model=model, role=entry.role.name, description=entry.description)
    return CONTROLLER_SLAVE.format(model=model, title=kind.title, reference=kind.reference, description=kind.fmu_description)


def _bundle(model: str, root: Path, variant: Variant | None) -> tuple[dict[str, bytes], dict[str, bytes], str]:
    """What the FMU of `model` carries from `root`: (the bundled sources and the slave script by path, the extra
    resources by name, the content hash of both: the build's identity)."""
    script = f"{model}.py"  # the slave's name in the content hash (the Python FMU's identity)
    sources = {rel: (root / rel).read_bytes() for rel in [*bundled(root), *(variant.modules if variant else ())]}
    sources[script] = (variant.script if variant else slave_script(model, root)).encode()
    extra = dict(variant.resources) if variant else {}
    return sources, extra, _content_hash(model, {**sources, **{f"resources/{k}": v for k, v in extra.items()}})


def _stage(model: str, stage: Path, root: Path = ROOT, variant: Variant | None = None) -> tuple[str, str, str]:
    """Copy the slave and the core from `root` into `stage`; return (module name, package name, content hash)."""
    script = f"{model}.py"
    bundle = [*bundled(root), *(variant.modules if variant else ())]
    sources, extra, digest = _bundle(model, root, variant)
    for name, data in extra.items():
        (stage / name).write_bytes(data)
    pkg = f"qc_{digest[:16]}"
    module = f"{model}_{digest[:16]}"
    (stage / pkg).mkdir(parents=True)
    (stage / pkg / "__init__.py").write_text(f'"""Core of {model}, build {digest[:16]}."""\n')
    for rel in bundle:
        dest = stage / pkg / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text(_rewrite_imports(sources[rel].decode(), pkg))
    (stage / f"{module}.py").write_text(_rewrite_imports(sources[script].decode(), pkg))
    return module, pkg, digest


def _slave_instance(stage: Path, module: str, pkg: str, model: str):
    """Import the staged slave (proving the bundle is self-contained) and instantiate it."""
    sys.path.insert(0, str(stage))
    try:
        spec = importlib.util.spec_from_file_location(module, stage / f"{module}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[module] = mod
        spec.loader.exec_module(mod)
        cls = getattr(mod, model)
        return cls(instance_name="build", resources=str(stage))
    finally:
        sys.path.remove(str(stage))
        # Leave nothing of the build in sys.modules: a later load of the FMU must import its own copy.
        for name in [m for m in sys.modules if m == module or m == pkg or m.startswith(pkg + ".")]:
            del sys.modules[name]


def _fmt(x: float) -> str:
    return repr(float(x)) if not float(x).is_integer() else f"{float(x):.1f}"


def model_description(slave, digest: str, state: bool = True) -> bytes:
    """modelDescription.xml: pythonfmu's, completed (units, ranges, structure, experiment, GUID); `state`: whether
    it can get, set and serialize its FMU state."""
    options = {"canGetAndSetFMUstate": state, "canSerializeFMUstate": state, "canHandleVariableCommunicationStepSize": True}
    root = slave.to_xml(options)
    root.attrib.pop("generationDateAndTime", None)
    root.set("version", type(slave).version)
    root.set("description", type(slave).description)
    cs = root.find("CoSimulation")
    cs.set("canNotUseMemoryManagementFunctions", "true")
    meta = slave.fmi_meta
    # UnitDefinitions must precede LogCategories / DefaultExperiment / ModelVariables.
    root.insert(list(root).index(cs) + 1, _unit_definitions(slave, root, meta))
    old = root.find("DefaultExperiment")
    if old is not None:
        root.remove(old)
    mv = root.find("ModelVariables")
    root.insert(list(root).index(mv), ET.Element("DefaultExperiment", DEFAULT_EXPERIMENT))
    index, outputs = _complete_variables(slave, mv, meta)
    root.remove(root.find("ModelStructure"))
    _model_structure(ET.SubElement(root, "ModelStructure"), mv, meta, index, outputs)
    for el in root.iter():
        for key in [k for k, v in el.attrib.items() if v is None]:
            raise BuildError(f"{slave.modelName}: attribute {key} of <{el.tag} {el.attrib.get('name', '')}> is None")
    root.set("guid", "{00000000-0000-0000-0000-000000000000}")
    body = ET.tostring(root, encoding="unicode")
    guid = uuid.UUID(hashlib.sha256((digest + body).encode()).hexdigest()[:32], version=5)
    root.set("guid", "{" + str(guid) + "}")
    pretty = minidom.parseString(ET.tostring(root, encoding="unicode")).toprettyxml(indent="  ", encoding="UTF-8")
    return pretty


def _unit_definitions(slave, root: ET.Element, meta: dict) -> ET.Element:
    """<UnitDefinitions> of exactly the units the model's Real variables use (an Integer has no unit in FMI 2.0)."""
    reals = {sv.get("name") for sv in root.find("ModelVariables").findall("ScalarVariable") if sv[0].tag == "Real"}
    used = sorted({m["unit"] for name, m in meta.items() if name in reals})
    unknown = [u for u in used if u not in UNITS]
    if unknown:
        raise BuildError(f"{slave.modelName}: units without a definition: {unknown}")
    udefs = ET.Element("UnitDefinitions")
    for u in used:
        ue = ET.SubElement(udefs, "Unit", {"name": u})
        if UNITS[u]:
            ET.SubElement(ue, "BaseUnit", UNITS[u])
    return udefs


def _complete_variables(slave, mv: ET.Element, meta: dict) -> tuple[dict[str, int], list[str]]:
    """Each variable's unit, range, the outputs' initial="calculated" and the exact start values, in place; (the
    1-based index of each name, the outputs in order)."""
    index: dict[str, int] = {}
    outputs: list[str] = []
    for i, sv in enumerate(mv.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        index[name] = i
        m = meta[name]
        if not sv.get("description"):
            raise BuildError(f"{slave.modelName}: variable {name} has no description")
        typ = sv[0]
        if typ.tag == "Real":
            typ.set("unit", m["unit"])
        for key in ("min", "max"):
            if m.get(key) is not None:
                typ.set(key, _fmt(m[key]) if typ.tag == "Real" else str(int(m[key])))
        if sv.get("causality") == "output":
            outputs.append(name)
            sv.set("initial", "calculated")  # depend on parameters: computed in initialization
            typ.attrib.pop("start", None)
        elif "start" in typ.attrib and typ.tag == "Real":
            # pythonfmu writes 16 significant digits, which does not round-trip every double (the plant's
            # pitch_limit lost its last digit): write the slave's own value, shortest exact repr.
            typ.set("start", _fmt(slave.vars[int(sv.get("valueReference"))].getter()))
    return index, outputs


def _model_structure(ms: ET.Element, mv: ET.Element, meta: dict, index: dict[str, int], outputs: list[str]) -> None:
    """<Outputs> and <InitialUnknowns> into `ms`, with their real dependencies."""
    oe = ET.SubElement(ms, "Outputs")
    for name in outputs:
        deps = " ".join(str(index[d]) for d in meta[name].get("depends", ()))
        ET.SubElement(oe, "Unknown", {"index": str(index[name]), "dependencies": deps})
    # InitialUnknowns with their real dependencies (FMI 2.0, 2.2.8: the knowns an initial value depends on are
    # inputs and exact-initial parameters): an output's direct inputs (G1_true on the torques, none elsewhere) and
    # the parameters, from which every output is calculated at initialization. Without the attribute an initial
    # unknown depends on everything, and importers (OMSimulator, fmu-manipulation-toolbox) see a plant-controller
    # algebraic loop that does not exist.
    params = [str(i) for i, sv in enumerate(mv.findall("ScalarVariable"), start=1) if sv.get("causality") == "parameter"]
    ie = ET.SubElement(ms, "InitialUnknowns")
    for name in outputs:
        deps = sorted({index[d] for d in meta[name].get("depends", ())} | {int(i) for i in params})
        ET.SubElement(ie, "Unknown", {"index": str(index[name]), "dependencies": " ".join(str(d) for d in deps)})


def documentation(slave, model: str, identity: str, root: Path = ROOT) -> bytes:
    """documentation/index.html, readable with the FMU alone: equations (core docstrings, each with the file in the
    FMU's resources/ that implements it), the design decisions they cite (inline), interface and parameter tables."""
    sections = []
    for modname in REGISTRY[model].docs:
        source = (root / (modname.replace(".", "/") + ".py")).read_text(encoding="utf-8")
        where = f"resources/qc_{identity}/{modname.replace('.', '/')}.py"
        sections.append(equation_section(ast.get_docstring(ast.parse(source)) or "", where))
    design = design_section(root)
    rows = []
    for v in slave.vars.values():
        m = slave.fmi_meta[v.name]
        start = "" if v.causality.name == "output" else repr(v.getter())
        rng = ""
        if m.get("min") is not None or m.get("max") is not None:
            rng = f"[{m.get('min', '')}, {m.get('max', '')}]"
        deps = ", ".join(m.get("depends", ())) if v.causality.name == "output" else ""
        rows.append(
            "<tr>"
            + "".join(
                f"<td>{html.escape(str(c))}</td>"
                for c in (
                    v.name,
                    v.causality.name,
                    v.variability.name if v.variability else "",
                    m["unit"],
                    start,
                    rng,
                    deps,
                    m["description"],
                )
            )
            + "</tr>"
        )
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{model}</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:2px 6px;font-size:90%}}pre{{background:#f6f6f6;padding:1em}}</style></head>
<body><h1>{model}</h1><p>{html.escape(type(slave).description)}</p>
{paper_paragraph()}
<p>FMI 2.0 Co-Simulation, built with pythonfmu {pythonfmu.__version__}; build identity <code>{identity}</code>.
The FMU runs Python code: the importing process needs a CPython 3 interpreter (on Linux a tool that is not
itself Python must load <code>libpython3.x.so</code> with global symbols before loading the FMU).
Controller, sensor and actuator outputs are computed in fmi2DoStep from the inputs set at the start of the step
(sampled-data, no direct feedthrough); the plant's outputs are states, except G1_true, which depends on the torque
input.</p>
<h2>Equations</h2>{"".join(sections)}
<h2>Variables</h2><table><tr><th>name</th><th>causality</th><th>variability</th><th>unit</th><th>start</th>
<th>range</th><th>direct dependencies</th><th>description</th></tr>{"".join(rows)}</table>
{design}
</body></html>
"""
    return page.encode()


@dataclass(frozen=True)
class Variant:
    """Another FMU of a model with the same interface (the processor-in-the-loop controllers, quadcosim/fmus/embedded/
    pil.py): its slave script, the project modules it bundles beyond the cores, and files for resources/."""

    script: str
    modules: tuple[str, ...] = ()
    resources: tuple[tuple[str, bytes], ...] = ()
    state: bool = True  # whether it can get, set and serialize its FMU state


def build_one(
    model: str,
    out_dir: Path = FMU_DIR,
    validate: bool = True,
    source_root: Path | None = None,
    variant: Variant | None = None,
    cache: bool = True,
) -> BuiltFMU:
    """Build `model` into `out_dir`/<model>.fmu from the sources under `source_root` (default: this repository), or
    its `variant`. `cache`: an FMU of the same sources and builder is copied from the build cache
    (quadcosim.fmus.buildcache), and a new one that passed `fmpy validate` is kept there."""
    if model not in MODELS:
        raise BuildError(f"unknown FMU {model!r}; known: {', '.join(MODELS)}")
    root = Path(source_root) if source_root is not None else ROOT
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / f"{model}.fmu"
    key = None
    if cache and validate and buildcache.enabled():
        key, digest = fmu_key(model, root, variant)
        if buildcache.fetch("fmu", key, dest):
            with zipfile.ZipFile(dest) as z:
                guid = ET.fromstring(z.read("modelDescription.xml")).get("guid")
            record_built(dest, "python", model)
            return BuiltFMU(model, dest, guid, digest[:16])
    built = _build(model, dest, root, variant)
    if validate:
        problems = validate_fmu(dest)
        if problems:
            raise BuildError(f"{model}: fmpy validate found {len(problems)} problem(s): " + "; ".join(problems))
    if key is not None:
        buildcache.store("fmu", key, dest)
    record_built(dest, "python", model)
    return built


# The builder's own code: a change to any of it makes other FMUs of the same sources.
BUILDER = tuple(Path(__file__).parent / m for m in ("archive.py", "buildcache.py", "catalog.py", "docnotes.py", "python.py"))


def fmu_key(model: str, root: Path, variant: Variant | None) -> tuple[str, str]:
    """(The build cache's key of the Python FMU of `model`, its content hash): the sources it bundles and its slave
    script (the content hash), the design notes its page carries, pythonfmu (its version and its binaries), whether it
    saves its state, and the builder's own code."""
    _, _, digest = _bundle(model, root, variant)
    binaries = Path(pythonfmu.__file__).parent / "resources" / "binaries"
    parts: list[bytes | str] = ["python", model, digest, pythonfmu.__version__, buildcache.builder_identity(BUILDER)]
    parts += [design_notes(root) or "", str(variant.state if variant else True)]
    parts += [p.read_bytes() for p in sorted(binaries.glob("*/*")) if p.is_file()]
    return buildcache.digest(parts), digest


def _build(model: str, dest: Path, root: Path, variant: Variant | None) -> BuiltFMU:
    """Stage, load, describe and pack the Python FMU `dest` (not validated yet)."""
    with tempfile.TemporaryDirectory(prefix=f"build_{model}_") as tmp:
        stage = Path(tmp) / "resources"
        stage.mkdir()
        module, pkg, digest = _stage(model, stage, root, variant)
        try:
            slave = _slave_instance(stage, module, pkg, model)
        except Exception as exc:  # a broken slave script: report it as this FMU's failure
            raise BuildError(f"{model}: the slave script does not load: {type(exc).__name__}: {exc}") from exc
        identity = digest[:16]
        md = model_description(slave, digest, variant.state if variant else True)
        doc = documentation(slave, model, identity, root)
        files: dict[str, tuple[bytes, bool]] = {"modelDescription.xml": (md, False), "documentation/index.html": (doc, False)}
        for f in sorted(stage.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts:
                files["resources/" + f.relative_to(stage).as_posix()] = (f.read_bytes(), False)
        files["resources/slavemodule.txt"] = (module.encode(), False)
        binaries = Path(pythonfmu.__file__).parent / "resources" / "binaries"
        for plat, lib in (
            ("linux64", "libpythonfmu-export.so"),
            ("win64", "pythonfmu-export.dll"),
            ("darwin64", "libpythonfmu-export.dylib"),
        ):
            src = binaries / plat / lib
            if src.exists():
                ext = src.suffix
                files[f"binaries/{plat}/{model}{ext}"] = (src.read_bytes(), True)
        write_fmu(dest, files)
    return BuiltFMU(model, dest, ET.fromstring(md).get("guid"), identity)


def validate_fmu(path: Path) -> list[str]:
    from fmpy.validation import validate_fmu as fmpy_validate

    return [str(p) for p in fmpy_validate(str(path))]


def build(
    models: list[str] | None = None, out_dir: Path = FMU_DIR, source_root: Path | None = None, cache: bool = True
) -> list[BuiltFMU]:
    """build_one of each of `models` (default: every model)."""
    return [build_one(m, out_dir, source_root=source_root, cache=cache) for m in (models or list(MODELS))]
