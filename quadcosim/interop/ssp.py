"""SSP 1.0 export of a scenario: one .ssp archive with SystemStructure.ssd and the FMUs under resources/.

The SystemStructure.ssd holds

- one `ssd:Component` per scenario instance, `source="resources/<Model>.fmu"`, with a connector for
  every input, output and parameter of its FMU (kind and type, the unit of every real);
- the scenario's connections (`ssd:Connection`, output -> input);
- the parameter values inline (`ssd:ParameterBinding` / `ssd:ParameterValues` / `ssv:ParameterSet`):
  every parameter of every component with the value the scenario runs it with (the scenario's value
  where it sets one, else the FMU's default), so the archive is a complete, frozen experiment;
- `ssd:Units` for every unit the connectors use (copied from the FMUs' UnitDefinitions);
- `ssd:DefaultExperiment` (start, stop) with the OSP annotation that OSP libcosim's SSP loader reads
  for its fixed-step master: `ssc:Annotation type="com.opensimulationplatform"` /
  `osp:Algorithm` / `osp:FixedStepAlgorithm baseStepSize="<step>"` (libcosim's ssp_parser.cpp);
- beside it in DefaultExperiment, an annotation `type="org.quadcosim"` recording the scenario's master
  algorithm (gauss-seidel or jacobi) and its Gauss-Seidel order. SSP has no standard element for it;
  libcosim always runs its fixed-step (Jacobi) algorithm. (Not at the root of the SystemStructureDescription:
  OMSimulator accepts only System, Units and DefaultExperiment there, "wrong xml schema detected".)
- as the last child of the ssd:System, OMSimulator's fixed-step master annotation (`type="org.openmodelica"`,
  `oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster stepSize="<step>"`), without which
  OMSimulator does not know the system is a co-simulation (weakly coupled) one.

Only FMI 2.0 FMUs go into SSP 1.0 (and libcosim): an FMI 3.0 FMU is refused with a message naming it.

The archive is deterministic (fixed zip timestamps and order, no generation date) and written
atomically. The SSD validates against the SSP 1.0 schemas that FMPy ships (fmpy/ssp/schema).
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from ..cosim.master import role_rank
from ..cosim.results import atomic_write_bytes, check_out_file
from ..cosim.scenario import ComponentDef, Scenario, multirate
from ..errors import ScenarioError, UsageError

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
QC = "urn:quadcosim:ssp-annotations"
GENERATION_TOOL = "quadcosim export-ssp"  # the SSD attribute that marks an archive as ours (it may be replaced)
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
# libcosim's parser matches the literal prefixes "ssd:", "ssc:", "ssv:", "osp:" (OMSimulator's "oms:"): keep these.
PREFIXES = {"ssd": SSD, "ssc": SSC, "ssv": SSV, "osp": OSP, "qc": QC, "oms": OMS}
FMU_MIME = "application/x-fmu-sharedlibrary"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
KINDS = ("input", "output", "parameter")
BASE_UNIT_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")


def _q(prefix: str, tag: str) -> str:
    return f"{{{PREFIXES[prefix]}}}{tag}"


def _fmt(value: float) -> str:
    return repr(float(value))


def _fmu_xml(fmu: Path) -> ET.Element:
    with zipfile.ZipFile(fmu) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


def _resource_names(sc: Scenario) -> dict[Path, str]:
    """resources/<name>.fmu for each distinct FMU file; the model name unless two files share it."""
    names: dict[Path, str] = {}
    used: set[str] = set()
    for comp in sc.components.values():
        key = comp.fmu.resolve()
        if key in names:
            continue
        base, name, n = comp.fmu.stem, comp.fmu.stem, 1
        while name in used:
            n += 1
            name = f"{base}_{n}"
        used.add(name)
        names[key] = f"resources/{name}.fmu"
    return names


def system_structure(sc: Scenario) -> bytes:
    """SystemStructure.ssd of `sc` (UTF-8 XML)."""
    for prefix, uri in PREFIXES.items():
        ET.register_namespace(prefix, uri)
    if multirate(sc):
        slow = next(c.name for c in sc.components.values() if c.step is not None and c.step != sc.step)
        raise ScenarioError(
            sc.source or sc.name, f"components.{slow}.step", "the SSP export writes one communication step for every component"
        )
    sources = _resource_names(sc)
    root = ET.Element(
        _q("ssd", "SystemStructureDescription"), {"name": sc.name, "version": "1.0", "generationTool": GENERATION_TOOL}
    )
    sys_attrs = {"name": sc.name, **({"description": sc.description} if sc.description else {})}
    system = ET.SubElement(root, _q("ssd", "System"), sys_attrs)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    units: dict[str, dict[str, str]] = {}
    for comp in sc.components.values():
        md = _fmi2_description(comp)
        _collect_units(md, units)
        _component(elements, comp, md, sources[comp.fmu.resolve()])
    _connections(system, sc)
    _openmodelica_annotation(system, sc.step)
    ue = ET.SubElement(root, _q("ssd", "Units"))
    for name in sorted(units):
        u = ET.SubElement(ue, _q("ssc", "Unit"), {"name": name})
        ET.SubElement(u, _q("ssc", "BaseUnit"), units[name])
    _default_experiment(root, sc)
    ET.indent(root, "  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8", xml_declaration=False) + b"\n"


def _fmi2_description(comp: ComponentDef) -> ET.Element:
    """The modelDescription of a component's FMU; UsageError for an FMU that is not FMI 2.0."""
    md = _fmu_xml(comp.fmu)
    if md.get("fmiVersion") != "2.0":
        raise UsageError(
            f"{comp.name}: {comp.fmu} is an FMI {md.get('fmiVersion')} FMU; SSP 1.0 (and OSP libcosim) take FMI 2.0 "
            "FMUs: export the Python FMUs or the native FMI 2 ones (--fmus python or native-fmi2)"
        )
    return md


def _collect_units(md: ET.Element, units: dict[str, dict[str, str]]) -> None:
    """Every unit the FMU defines into `units` (name -> its base-unit exponents, factor and offset); the first
    definition of a name wins."""
    for u in md.iter("Unit"):
        bu = u.find("BaseUnit")
        units.setdefault(u.get("name"), {k: v for k, v in (bu.attrib if bu is not None else {}).items() if k in BASE_UNIT_KEYS})


def _component(elements: ET.Element, comp: ComponentDef, md: ET.Element, source: str) -> None:
    """The ssd:Component of one instance: a connector per input, output and parameter of its FMU, and its parameter
    values (ssd:ParameterBindings)."""
    ce = ET.SubElement(elements, _q("ssd", "Component"), {"name": comp.name, "type": FMU_MIME, "source": source})
    connectors = ET.SubElement(ce, _q("ssd", "Connectors"))
    values: list[tuple[str, str, str]] = []  # (name, ssv type, value text)
    for sv in md.find("ModelVariables").findall("ScalarVariable"):
        kind = sv.get("causality")
        if kind not in KINDS:
            continue
        typ = sv[0]
        cn = ET.SubElement(
            connectors,
            _q("ssd", "Connector"),
            {
                "name": sv.get("name"),
                "kind": kind,
                **({"description": sv.get("description")} if sv.get("description") else {}),
            },
        )
        attrs = {"unit": typ.get("unit")} if typ.tag == "Real" and typ.get("unit") else {}
        ET.SubElement(cn, _q("ssc", typ.tag), attrs)
        if kind == "parameter":
            value = _parameter_value(typ, comp.parameters.get(sv.get("name")))
            if value is not None:
                values.append((sv.get("name"), *value))
    if values:
        _parameter_bindings(ce, comp, values)


def _parameter_value(typ: ET.Element, given: float | int | bool | str | None) -> tuple[str, str] | None:
    """(ssv type, value text) of a parameter whose FMU type element is `typ`: the scenario's value `given`, else the
    FMU's start value; None for a type SSP has no parameter of."""
    if typ.tag == "Real":
        return "Real", _fmt(given if given is not None else float(typ.get("start")))
    if typ.tag == "Integer":
        return "Integer", str(int(given if given is not None else int(typ.get("start"))))
    if typ.tag == "Boolean":
        b = bool(given) if given is not None else typ.get("start") in ("true", "1")
        return "Boolean", "true" if b else "false"
    if typ.tag == "String":
        return "String", str(given if given is not None else typ.get("start", ""))
    return None


def _parameter_bindings(ce: ET.Element, comp: ComponentDef, values: list[tuple[str, str, str]]) -> None:
    """The component's parameter values inline: ssd:ParameterBindings / ssd:ParameterValues / ssv:ParameterSet."""
    pb = ET.SubElement(ET.SubElement(ce, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"))
    what = f"every parameter of {comp.model}: the scenario's values, the FMU's defaults elsewhere"
    pset = ET.SubElement(
        ET.SubElement(pb, _q("ssd", "ParameterValues")),
        _q("ssv", "ParameterSet"),
        {"version": "1.0", "name": comp.name, "description": what},
    )
    params = ET.SubElement(pset, _q("ssv", "Parameters"))
    for name, typ_name, text in values:
        pe = ET.SubElement(params, _q("ssv", "Parameter"), {"name": name})
        ET.SubElement(pe, _q("ssv", typ_name), {"value": text})


def _connections(system: ET.Element, sc: Scenario) -> None:
    """The scenario's connections, output -> input (ssd:Connections)."""
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    for c in sc.connections:
        (se, sc_), (ee, ec) = c.src.split(".", 1), c.dst.split(".", 1)
        ET.SubElement(
            conns, _q("ssd", "Connection"), {"startElement": se, "startConnector": sc_, "endElement": ee, "endConnector": ec}
        )


def _openmodelica_annotation(system: ET.Element, step: float) -> None:
    """OMSimulator's fixed-step master annotation, the last child of the ssd:System (without it OMSimulator does not
    know the system is a co-simulation one)."""
    oms = ET.SubElement(ET.SubElement(system, _q("ssd", "Annotations")), _q("ssc", "Annotation"), {"type": "org.openmodelica"})
    ET.SubElement(
        ET.SubElement(ET.SubElement(oms, _q("oms", "Annotations")), _q("oms", "SimulationInformation")),
        _q("oms", "FixedStepMaster"),
        {"description": "oms-ma", "stepSize": _fmt(step)},
    )


def _default_experiment(root: ET.Element, sc: Scenario) -> None:
    """ssd:DefaultExperiment (start, stop) with the OSP fixed-step algorithm libcosim reads and our master's
    algorithm and Gauss-Seidel order (org.quadcosim)."""
    de = ET.SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": _fmt(sc.start), "stopTime": _fmt(sc.stop)})
    de_annotations = ET.SubElement(de, _q("ssd", "Annotations"))
    ann = ET.SubElement(de_annotations, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    # numWorkerThreads = 0: libcosim steps the FMUs one after the other in the calling thread. Python
    # FMUs cannot run in parallel (one interpreter lock), and libcosim's worker threads wait in a
    # yield loop: with them 2 s of the paper loop took 0.82 s instead of 0.24 s on our 2-core machine.
    ET.SubElement(
        ET.SubElement(ann, _q("osp", "Algorithm")),
        _q("osp", "FixedStepAlgorithm"),
        {"baseStepSize": _fmt(sc.step), "numWorkerThreads": "0"},
    )
    order = sorted(sc.components.values(), key=lambda c: role_rank(c.role))
    qa = ET.SubElement(de_annotations, _q("ssc", "Annotation"), {"type": "org.quadcosim"})
    ET.SubElement(
        qa,
        _q("qc", "Master"),
        {"algorithm": sc.algorithm, "stepSize": _fmt(sc.step), "gaussSeidelOrder": " ".join(c.name for c in order)},
    )


def ssp_bytes(sc: Scenario) -> bytes:
    """The .ssp archive of `sc` (deterministic)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        entries = {"SystemStructure.ssd": system_structure(sc)}
        for fmu, arc in _resource_names(sc).items():
            entries[arc] = fmu.read_bytes()
        for arc in sorted(entries):
            info = zipfile.ZipInfo(arc, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, entries[arc])
    return buf.getvalue()


def export_ssp(sc: Scenario, path: str | Path, option: str = "-o") -> Path:
    """Write the SSP archive of `sc` to `path` (atomically: a complete file or none) and return the path. An existing
    file is replaced only when it is an SSP archive this command wrote (UsageError otherwise)."""
    path = Path(path)
    check_out_file(path, option, written_by_us, "an SSP archive")
    atomic_write_bytes(path, ssp_bytes(sc))
    return path


def written_by_us(path: Path) -> bool:
    """Whether `path` is an SSP archive written by `quadcosim export-ssp` (its SystemStructure.ssd says so)."""
    try:
        with zipfile.ZipFile(path) as z:
            info = z.getinfo("SystemStructure.ssd")
            if info.file_size > 1 << 24:
                return False
            root = ET.fromstring(z.read(info))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError, ValueError, RuntimeError):
        return False
    return root.get("generationTool") == GENERATION_TOOL
