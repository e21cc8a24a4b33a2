"""FMU quality on the built FMUs: modelDescription (units, descriptions, true dependencies, experiment,
ranges), tunable parameters, documentation/index.html and deterministic builds (integration tier)."""

from __future__ import annotations

import ast
import html
import math
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from fmu_src.control.controllers import CONTROLLERS
from fmu_src.control.paramspec import fmu_parameters
from plant_models.actuator import ActuatorParams
from plant_models.quadrotor import PlantParams
from plant_models.reference import ReferenceParams, evaluate
from plant_models.registry import MODELS as REGISTRY
from plant_models.sensor import SensorParams
from quadcosim.fmus.catalog import MODELS
from quadcosim.fmus.docnotes import cite
from quadcosim.fmus.python import build

from .fmi_helpers import Driven

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.integration
CONTROLLER_MODELS = list(CONTROLLERS)
H = 1e-3

# SI decomposition of each unit, written out here independently of quadcosim.fmus.python.UNITS.
SI = {
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg.m2": {"kg": 1, "m": 2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1": {},
    "N.m/s": {"kg": 1, "m": 2, "s": -3},
    "rad/s0.5": {},  # rad s^-1/2 and rad s^-3/2 (the sensor's bias walk): FMI 2.0 exponents are integers, no BaseUnit
    "rad/s1.5": {},
    # the realistic loop's (docs/realistic.md); the IMU's m/s1.5 and m/s2.5 have no BaseUnit either
    "m": {"m": 1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "m/s2": {"m": 1, "s": -2},
    "m/s1.5": {},
    "m/s2.5": {},
    "Hz": {"s": -1},
    "N.s2/rad2": {"kg": 1, "m": 1, "rad": -2},
    "N.m.s2/rad2": {"kg": 1, "m": 2, "rad": -2},
    # the controllers that fly: their gains and filters (docs/flying.md)
    "1/s2": {"s": -2},
    "1/rad": {"rad": -1},
    "s/rad": {"s": 1, "rad": -1},
    "s2/rad": {"s": 2, "rad": -1},
    "N.m.s": {"kg": 1, "m": 2, "s": -1},
}
# The public interface (docs/design.md section 1): unit of each signal, by name pattern.
SIGNAL_UNITS = [
    (r"(roll|pitch|yaw)(_ref|_meas)?$|e_(roll|pitch|yaw)$", "rad"),
    (r"[pqr](_meas)?$|\w+_ref_dot$", "rad/s"),
    (r"\w+_ref_ddot$|G1_(hat|true)_[xyz]$", "rad/s2"),
    (r"(tau|tau_cmd|tau_applied|D)_[xyz]$", "N.m"),
    (r"J_[xyz]$", "kg.m2"),
    (r"theta_(hat|true)_[xyz]$", "1"),
    # the realistic loop's (docs/realistic.md)
    (r"(roll|pitch|yaw)_(true|hat)$|heading$", "rad"),
    (r"w(_cmd)?_[1-4]$|(gyro|bias)_[xyz]$", "rad/s"),
    (r"acc_[xyz]$", "m/s2"),
    (r"thrust(_cmd|_applied)?$", "N"),
    (r"tau_rotor_[xyz]$", "N.m"),
    (r"quat_[wxyz]$|saturated$", "1"),
]


def md_root(fmu: Path) -> ET.Element:
    with zipfile.ZipFile(fmu) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


def variables(root: ET.Element) -> list[ET.Element]:
    return root.find("ModelVariables").findall("ScalarVariable")


def param_infos(model: str):
    groups = {"QuadrotorPlant": PlantParams, "AttitudeReference": ReferenceParams}
    groups |= {"SensorModel": SensorParams, "ActuatorModel": ActuatorParams}
    if model in groups:
        return fmu_parameters(groups[model])
    if model in CONTROLLERS:
        return CONTROLLERS[model].parameters()
    return REGISTRY[model].parameters()  # the realistic loop's, each its registry entry's groups


@pytest.mark.parametrize("model", list(MODELS))
def test_every_real_variable_has_a_defined_si_unit(fmu_dir, model):
    """Every Real variable names a unit that UnitDefinitions defines with the right SI exponents; none is unused."""
    root = md_root(fmu_dir / f"{model}.fmu")
    defs = {}
    for u in root.find("UnitDefinitions").findall("Unit"):
        bu = u.find("BaseUnit")
        defs[u.get("name")] = {k: int(v) for k, v in (bu.attrib if bu is not None else {}).items()}
    used = set()
    for sv in variables(root):
        typ = sv[0]
        if typ.tag == "Real":
            unit = typ.get("unit")
            assert unit in defs, (sv.get("name"), unit)
            used.add(unit)
    assert set(defs) == used
    for name, exps in defs.items():
        assert exps == SI[name], name


@pytest.mark.parametrize("model", list(MODELS))
def test_signal_and_parameter_units_are_the_documented_ones(fmu_dir, model):
    """Interface signals carry the units of docs/design.md section 1, a law's own outputs the units its ControlLaw
    declares, and every parameter the unit of its dataclass field."""
    root = md_root(fmu_dir / f"{model}.fmu")
    by_name = {sv.get("name"): sv for sv in variables(root)}
    infos = {p.name: p for p in param_infos(model)}
    own = {v.name: v.unit for v in CONTROLLERS[model].law.outputs} if model in CONTROLLERS else {}
    checked = 0
    for name, sv in by_name.items():
        if sv.get("causality") == "parameter":
            if sv[0].tag == "Real":
                assert sv[0].get("unit") == infos[name].unit, name
            continue
        want = own.get(name) or next(unit for pattern, unit in SIGNAL_UNITS if re.match(pattern, name))
        assert sv[0].get("unit") == want, name
        checked += 1
    assert checked >= 6  # the actuator has the fewest signals: three torques in, three out
    assert set(infos) == {n for n, sv in by_name.items() if sv.get("causality") == "parameter"}


@pytest.mark.parametrize("model", list(MODELS))
def test_every_variable_has_a_description(fmu_dir, model):
    """Every ScalarVariable and the model itself carry a non-empty description."""
    root = md_root(fmu_dir / f"{model}.fmu")
    assert root.get("description")
    for sv in variables(root):
        assert (sv.get("description") or "").strip(), sv.get("name")


@pytest.mark.parametrize("model", list(MODELS))
def test_model_structure_declares_the_true_direct_dependencies(fmu_dir, model):
    """Outputs list every output once; only the plant's G1_true_* depend directly on inputs (tau_x/y/z), nothing else does."""
    root = md_root(fmu_dir / f"{model}.fmu")
    svs = variables(root)
    index = {sv.get("name"): i for i, sv in enumerate(svs, start=1)}
    outputs = [sv.get("name") for sv in svs if sv.get("causality") == "output"]
    ms = root.find("ModelStructure")
    declared = {}
    for u in ms.find("Outputs").findall("Unknown"):
        name = svs[int(u.get("index")) - 1].get("name")
        declared[name] = sorted(int(i) for i in u.get("dependencies").split())
    assert sorted(declared) == sorted(outputs)
    taus = sorted(index[f"tau_{a}"] for a in "xyz") if model == "QuadrotorPlant" else []
    for name, deps in declared.items():
        expected = taus if name.startswith("G1_true_") else []
        assert deps == expected, name
    initial = sorted(svs[int(u.get("index")) - 1].get("name") for u in ms.find("InitialUnknowns").findall("Unknown"))
    assert initial == sorted(outputs)


@pytest.mark.parametrize("model", ["QuadrotorPlant", *CONTROLLER_MODELS, "SensorModel", "ActuatorModel"])
def test_declared_dependencies_match_behaviour(fmu_dir, model):
    """Changing the inputs after a step changes exactly the outputs the ModelStructure says depend on them."""
    root = md_root(fmu_dir / f"{model}.fmu")
    svs = variables(root)
    outputs = [sv.get("name") for sv in svs if sv.get("causality") == "output"]
    inputs = [sv.get("name") for sv in svs if sv.get("causality") == "input"]
    feedthrough = {
        svs[int(u.get("index")) - 1].get("name")
        for u in root.find("ModelStructure/Outputs").findall("Unknown")
        if u.get("dependencies").split()
    }
    d = Driven(fmu_dir / f"{model}.fmu")
    try:
        for k in range(3):
            for j, name in enumerate(inputs):
                d.set(name, 0.1 * math.sin(k + j))
            d.step(H)
        before = d.get(*outputs)
        for j, name in enumerate(inputs):
            d.set(name, 0.3 + 0.05 * j)
        after = d.get(*outputs)
    finally:
        d.free()
    changed = {n for n, a, b in zip(outputs, before, after, strict=True) if a != b}
    assert changed == feedthrough
    assert (len(feedthrough) == 3) == (model == "QuadrotorPlant")


@pytest.mark.parametrize("model", list(MODELS))
def test_default_experiment_is_the_paper_run(fmu_dir, model):
    """DefaultExperiment says 0 to 80 s with a 1 ms step, and the FMU can get, set and serialize its state."""
    root = md_root(fmu_dir / f"{model}.fmu")
    de = root.find("DefaultExperiment")
    assert (float(de.get("startTime")), float(de.get("stopTime")), float(de.get("stepSize"))) == (0.0, 80.0, 0.001)
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true" and cs.get("canSerializeFMUstate") == "true"


@pytest.mark.parametrize("model", list(MODELS))
def test_parameter_ranges_are_declared(fmu_dir, model):
    """Each parameter's min/max (and tunable/fixed variability) are those of its dataclass field; starts lie inside."""
    root = md_root(fmu_dir / f"{model}.fmu")
    by_name = {sv.get("name"): sv for sv in variables(root)}
    n_ranged = 0
    for p in param_infos(model):
        sv = by_name[p.name]
        typ = sv[0]
        assert sv.get("variability") == ("tunable" if p.tunable else "fixed"), p.name
        for attr, want in (("min", p.min), ("max", p.max)):
            got = typ.get(attr)
            assert (got is None) == (want is None), (p.name, attr)
            if want is not None:
                assert float(got) == float(want), (p.name, attr)
                n_ranged += 1
        start = float(typ.get("start"))
        assert start == float(p.default)
        assert (p.min is None or start >= p.min) and (p.max is None or start <= p.max), p.name
    assert n_ranged >= 3


def controller_inputs(k: int) -> dict[str, float]:
    """A smooth, exciting input history for a controller driven open loop (rad, rad/s, rad/s2)."""
    t = k * H
    out = {}
    for j, a in enumerate(("roll", "pitch", "yaw")):
        out[a] = 0.3 * math.sin(0.9 * t + j) + 0.05
        out[f"{a}_ref"] = 0.2 * math.sin(0.5 * t)
        out[f"{a}_ref_dot"] = 0.1 * math.cos(0.5 * t)
        out[f"{a}_ref_ddot"] = -0.05 * math.sin(0.5 * t)
    for j, w in enumerate("pqr"):
        out[w] = 0.4 * math.cos(1.3 * t + j)
    return out


def core_args(u: dict[str, float]):
    vec = lambda s: tuple(u[f"{a}{s}"] for a in ("roll", "pitch", "yaw"))  # noqa: E731
    return vec(""), (u["p"], u["q"], u["r"]), vec("_ref"), vec("_ref_dot"), vec("_ref_ddot")


def gain_change(model: str, above: bool = True) -> tuple[str, float]:
    """A tunable gain of a controller and another value of it: backstepping's k_Omega at 14, or, for a law without it,
    its free gain at the point of its grid just above (or below) its default (registry-driven: any law)."""
    kind = CONTROLLERS[model]
    if any(p.name == "k_Omega" for p in kind.parameters()):
        return "k_Omega", 14.0
    g = kind.free_gain
    i = g.grid.index(kind.default(g.name))
    return g.name, g.grid[i + 1] if above else g.grid[i - 1]


# One estimator parameter per controller besides the shared k_Omega, each changed mid-run (a controller not
# listed here has gain_change's gain changed alone).
RETUNE = {
    "AdaptiveUSDEController": {"k_Omega": 14.0, "Gamma": 40.0},
    "AdaptiveController": {"k_Omega": 14.0, "Gamma": 40.0},
    "USDEController": {"k_Omega": 14.0, "k": 0.02},
    "ESOController": {"k_Omega": 14.0, "omega0": 60.0},
    "RBFNNController": {"k_Omega": 14.0, "Gamma_w": 5.0},
}


@pytest.mark.parametrize("model", CONTROLLER_MODELS)
def test_controller_gain_changed_between_steps_takes_effect(fmu_dir, model):
    """Tunable gains set through FMPy mid-run give exactly the in-process core retuned at the same step, not the unchanged one."""
    n, k_change = 120, 60
    kind = CONTROLLERS[model]
    changed, unchanged = kind.build(), kind.build()
    d = Driven(fmu_dir / f"{model}.fmu")
    fmu_tau, core_tau, ref_tau = [], [], []
    try:
        for k in range(n):
            u = controller_inputs(k)
            if k == k_change:
                retuned = RETUNE.get(model, dict([gain_change(model)]))
                for name, value in retuned.items():
                    d.set(name, value)
                values = {p.name: p.default for p in kind.parameters()} | retuned
                kind.retune(changed, values)
            for name, value in u.items():
                d.set(name, value)
            d.slave.doStep(k * H, H)
            fmu_tau.append(tuple(d.get("tau_x", "tau_y", "tau_z")))
            core_tau.append(changed.step(k * H, H, *core_args(u)))
            ref_tau.append(unchanged.step(k * H, H, *core_args(u)))
    finally:
        d.free()
    assert fmu_tau == core_tau
    assert fmu_tau[:k_change] == ref_tau[:k_change]
    assert fmu_tau[k_change] != ref_tau[k_change]


def test_reference_amplitude_changed_between_steps_takes_effect(fmu_dir):
    """amp_roll set mid-run changes the reference from the next step on, exactly as evaluate() with the new value."""
    d = Driven(fmu_dir / "AttitudeReference.fmu")
    names = [f"{a}_ref{s}" for s in ("", "_dot", "_ddot") for a in ("roll", "pitch", "yaw")]
    old, new = ReferenceParams(), ReferenceParams(amp_roll=0.35)
    try:
        for k in range(40):
            if k == 20:
                d.set("amp_roll", 0.35)
            d.slave.doStep(k * H, H)
            got = d.get(*names)
            params = new if k >= 20 else old
            ang, vel, acc = evaluate(params, k * H + H)
            assert got == [*ang, *vel, *acc], k
        assert got[0] != evaluate(old, 40 * H)[0][0]
    finally:
        d.free()


def _docstring(module: str) -> str:
    return ast.get_docstring(ast.parse((ROOT / (module.replace(".", "/") + ".py")).read_text())) or ""


@pytest.mark.parametrize("model", list(MODELS))
def test_documentation_lists_equations_and_every_variable(fmu_dir, model):
    """documentation/index.html holds the core's equations (the docstring's first line as the heading, its design
    references pointing to the notes the page carries) and a row per variable with its unit, start and description."""
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as zf:
        page = zf.read("documentation/index.html").decode()
        root = ET.fromstring(zf.read("modelDescription.xml"))
    cores = {"QuadrotorPlant": ["plant_models.quadrotor"], "AttitudeReference": ["plant_models.reference"]}
    cores |= {"SensorModel": ["plant_models.sensor", "plant_models.noise"], "ActuatorModel": ["plant_models.actuator"]}
    if model not in cores and model not in CONTROLLERS:
        cores[model] = list(REGISTRY[model].docs)  # the realistic loop's: the modules its entry names
    for core in cores.get(model, [CONTROLLERS[model].law.module] if model in CONTROLLERS else []):
        title, _, body = _docstring(core).strip().partition("\n")  # the page cites design notes it carries, not paths
        assert all(html.escape(cite(s).strip()) in page for s in (title, body)), core
    rows = {}
    for row in re.findall(r"<tr>(.*?)</tr>", page, flags=re.S):
        cells = [html.unescape(c) for c in re.findall(r"<td>(.*?)</td>", row, flags=re.S)]
        if cells:
            rows[cells[0]] = cells
    for sv in variables(root):
        name = sv.get("name")
        cells = rows[name]
        assert cells[1] == sv.get("causality"), name
        assert cells[3] == (sv[0].get("unit") or "1"), name
        assert cells[7] == sv.get("description"), name
        if sv.get("causality") == "parameter":
            assert float(cells[4]) == float(sv[0].get("start")), name
    assert len(rows) == len(variables(root))


def test_builds_are_byte_identical(fmu_dir, tmp_path):
    """Building all FMUs again into another folder (not from the build cache) gives byte-identical archives with fixed zip
    timestamps."""
    build(None, tmp_path, cache=False)
    for model in MODELS:
        a, b = fmu_dir / f"{model}.fmu", tmp_path / f"{model}.fmu"
        assert a.read_bytes() == b.read_bytes(), model
        with zipfile.ZipFile(b) as zf:
            assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}
            assert "generationDateAndTime" not in zf.read("modelDescription.xml").decode()
