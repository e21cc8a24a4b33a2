"""documentation/index.html of a native FMU: what it is, its equations (the C files' opening comments), its variables."""

from __future__ import annotations

import html
import re
from xml.etree import ElementTree as ET

from ..docnotes import design_section, equation_section, paper_paragraph
from .common import CFLAGS
from .describe import variables


def _opening_comment(text: str) -> str:
    m = re.match(r"\s*/\*(.*?)\*/", text, flags=re.S)
    if not m:
        return ""
    return "\n".join(
        line.strip()[2:] if line.strip().startswith("* ") else line.strip().lstrip("*")
        for line in m.group(1).strip("\n").splitlines()
    ).strip()


def documentation(model: str, fmi_version: int, py_root: ET.Element, sources: dict[str, bytes], platforms: list[str]) -> bytes:
    """documentation/index.html, readable with the FMU alone: what the FMU is and which paper it implements, the
    equations (the C files' opening comments, each with its file in sources/), the variables, the design notes cited."""
    eq_files = [n for n in sorted(sources) if n.endswith(".c") and not n.startswith(("qc_fmi", "qc_instance", "qc_fmt"))]
    eq_files.sort(key=lambda n: (n != f"{model}.c", n))
    sections = "".join(equation_section(_opening_comment(sources[n].decode()), f"sources/{n}") for n in eq_files)
    svs = variables(py_root)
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
{paper_paragraph()}
<p>FMI {fmi_version}.0 Co-Simulation, native: C99 compiled with <code>{html.escape(" ".join(CFLAGS))}</code>,
linked against libc and libm only. Binaries: {plats}. It needs nothing else: no Python, no environment
variables, no resources. The C sources are in <code>sources/</code> ({
        "the CoSimulation element lists them" if fmi_version == 2 else "<code>sources/buildDescription.xml</code>"
    }) for other platforms. It computes what the Python FMU of the same name
computes (the same operations in the same order, so the same doubles); a path such as
<code>fmu_src/control/usde.py</code> or <code>plant_models/quadrotor.py</code> below names that Python
implementation's file, which the Python FMU carries in its <code>resources/</code>.</p>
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
{design_section()}
</body></html>
"""
    return page.encode()
