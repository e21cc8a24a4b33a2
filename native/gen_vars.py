"""Generate a model's C variable table `<Model>_vars.h` from the Python FMU's modelDescription.xml.

The native FMUs take their variables (names, causality, variability, type, start, min, max, unit)
from the Python FMU's model description, so the two implementations cannot drift:

    python native/gen_vars.py build/fmus/QuadrotorPlant.fmu > QuadrotorPlant_vars.h

The header defines `QC_N_VARS`, `enum { QC_VR_<name> = <vr>, ... }` and `static const qc_var QC_VARS[]`
(native/include/qc_model.h). Value references must be 0 .. n - 1 in document order (checked).
FMI 2.0 gives Integer variables no unit; theirs comes from the project's parameter specifications
(the unit the Python runtime names in its messages), found by the model name.
"""

from __future__ import annotations

import math
import re
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

CAUSALITY = {"parameter": "QC_PARAMETER", "input": "QC_INPUT", "output": "QC_OUTPUT"}
VARIABILITY = {"fixed": "QC_FIXED", "tunable": "QC_TUNABLE", "continuous": "QC_CONTINUOUS"}
TYPES = {"Real": "QC_REAL", "Integer": "QC_INTEGER"}
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class VarsError(ValueError):
    """The model description cannot be turned into a variable table (named in the message)."""


def _c_double(text: str, where: str) -> str:
    """A C literal for the double the attribute text denotes, exact (shortest round-trip repr)."""
    try:
        value = float(text)
    except ValueError:
        raise VarsError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise VarsError(f"{where}: {text!r} is not finite")
    literal = repr(value)
    if float(literal) != value:  # pragma: no cover - repr always round-trips
        raise VarsError(f"{where}: {text!r} does not round-trip")
    return literal


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _integer_units(model: str) -> dict[str, str]:
    """Units of the model's Integer parameters from the project's parameter specifications ({} if unknown)."""
    root = str(Path(__file__).resolve().parent.parent)
    if root not in sys.path:
        sys.path.insert(0, root)
    try:
        from fmu_src.control.controllers import CONTROLLERS
        from fmu_src.control.paramspec import fmu_parameters
        from plant_models.quadrotor import PlantParams
        from plant_models.reference import ReferenceParams
    except ImportError:  # pragma: no cover - outside the project
        return {}
    if model == "QuadrotorPlant":
        infos = fmu_parameters(PlantParams)
    elif model == "AttitudeReference":
        infos = fmu_parameters(ReferenceParams)
    elif model in CONTROLLERS:
        infos = CONTROLLERS[model].parameters()
    else:
        return {}
    return {p.name: p.unit for p in infos if p.integer}


def vars_header(md_xml: bytes) -> str:
    """The text of `<Model>_vars.h` for the modelDescription.xml given (raises VarsError naming a problem)."""
    try:
        root = ET.fromstring(md_xml)
    except ET.ParseError as exc:
        raise VarsError(f"modelDescription.xml does not parse: {exc}") from None
    model = root.get("modelName")
    if not model or not IDENT.match(model):
        raise VarsError(f"modelName {model!r} is not a C identifier")
    mv = root.find("ModelVariables")
    if mv is None:
        raise VarsError(f"{model}: no <ModelVariables>")
    int_units: dict[str, str] | None = None
    enum_lines: list[str] = []
    rows: list[str] = []
    for index, sv in enumerate(mv.findall("ScalarVariable")):
        name = sv.get("name", "")
        where = f"{model}: variable {index} ({name!r})"
        if not IDENT.match(name):
            raise VarsError(f"{where}: name is not a C identifier")
        vr = sv.get("valueReference")
        if vr != str(index):
            raise VarsError(f"{where}: valueReference {vr!r}, expected {index} (references must be 0..n-1 in order)")
        causality = sv.get("causality", "local")
        variability = sv.get("variability", "continuous")
        if causality not in CAUSALITY:
            raise VarsError(f"{where}: causality {causality!r} not one of {sorted(CAUSALITY)}")
        if variability not in VARIABILITY:
            raise VarsError(f"{where}: variability {variability!r} not one of {sorted(VARIABILITY)}")
        if len(sv) != 1 or sv[0].tag not in TYPES:
            raise VarsError(f"{where}: type element must be one of {sorted(TYPES)}")
        typ = sv[0]
        start = "0.0"
        if causality != "output":
            if typ.get("start") is None:
                raise VarsError(f"{where}: a {causality} needs a start value")
            start = _c_double(typ.get("start"), f"{where} start")
        bounds = []
        for key in ("min", "max"):
            text = typ.get(key)
            bounds.append(("1", _c_double(text, f"{where} {key}")) if text is not None else ("0", "0.0"))
        unit = typ.get("unit")
        if unit is None:
            if typ.tag == "Integer":
                if int_units is None:
                    int_units = _integer_units(model)
                unit = int_units.get(name, "")
            else:
                unit = ""
        enum_lines.append(f"    QC_VR_{name} = {index},")
        rows.append(
            f"    {{{_c_string(name)}, {CAUSALITY[causality]}, {VARIABILITY[variability]}, {TYPES[typ.tag]}, {start}, "
            f"{bounds[0][0]}, {bounds[1][0]}, {bounds[0][1]}, {bounds[1][1]}, {_c_string(unit)}}},"
        )
    if not rows:
        raise VarsError(f"{model}: no variables")
    guard = f"QC_{model.upper()}_VARS_H"
    return "\n".join(
        [
            f"/* {model}_vars.h: the variables of {model}, generated by native/gen_vars.py from the Python FMU's",
            " * modelDescription.xml (do not edit). Value reference = index. Fields: name, causality, variability,",
            " * type, start, has_min, has_max, min, max, unit. */",
            f"#ifndef {guard}",
            f"#define {guard}",
            "",
            '#include "qc_model.h"',
            "",
            f'#define QC_MODEL_NAME "{model}"',
            f"#define QC_N_VARS {len(rows)}",
            "",
            "enum {",
            *enum_lines,
            "};",
            "",
            "static const qc_var QC_VARS[QC_N_VARS] = {",
            *rows,
            "};",
            "",
            "#endif",
            "",
        ]
    )


def read_model_description(path: Path) -> bytes:
    """modelDescription.xml from an .fmu archive, or the bytes of an .xml file."""
    if path.suffix == ".fmu":
        try:
            with zipfile.ZipFile(path) as z:
                return z.read("modelDescription.xml")
        except (OSError, KeyError, zipfile.BadZipFile) as exc:
            raise VarsError(f"{path}: cannot read modelDescription.xml: {exc}") from None
    try:
        return path.read_bytes()
    except OSError as exc:
        raise VarsError(f"{path}: {exc}") from None


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python native/gen_vars.py <Model>.fmu | modelDescription.xml > <Model>_vars.h", file=sys.stderr)
        return 2
    try:
        sys.stdout.write(vars_header(read_model_description(Path(args[0]))))
    except VarsError as exc:
        print(f"gen_vars.py: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
