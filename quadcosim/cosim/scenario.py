"""Scenario files (TOML): loading and validation into a runnable description of FMUs, parameters and wiring.

A scenario names its FMUs, their parameters, the connections (or the standard wiring), the time grid
and the master algorithm. Every mistake is reported once, as `ScenarioError`, naming the file, the key
and what is allowed; the command line turns it into exit status 2 without a traceback.

    [scenario]
    name = "paper"                 # results folder name (default: the file's stem)
    description = "..."
    start = 0.0                    # s
    stop = 80.0                    # s
    step = 0.001                   # s, communication step
    algorithm = "gauss-seidel"     # or "jacobi"
    engine = "auto"                # which loop runs it: "auto" (default: the compiled engine when every FMU is
                                   # native and a C compiler is there), "compiled" or "python" (the master's own loop)
    fmus = "native-fmi2"           # which FMUs: "native-fmi2" (the default once built), "native-fmi3" (the C FMUs in
                                   # build/fmus-native/fmi2 or fmi3) or "python" (build/fmus): the same results
    fmu_dir = "build/fmus"         # optional; overrides the folder `fmus` names; relative to the scenario file's
                                   # project, else the working folder
    unconnected = []               # inputs deliberately left at their start value, e.g. ["controller.yaw_ref_ddot"]

    [components.plant]             # instance name
    fmu = "QuadrotorPlant"         # a model name in fmu_dir, or a path to a .fmu file
    role = "plant"                 # plant | controller | reference | sensor | actuator, or a role an entry of
                                   # plant_models/registry.py adds (inferred for this project's FMUs)
    parameters = { J_x1 = 0.5 }
    step = 0.004                   # optional: its own communication step, a whole multiple of scenario.step that
                                   # divides the run; it steps at t0, t0 + step, ... only and holds its outputs in
                                   # between (multi-rate: docs/design.md section 4); default scenario.step

    connections = "standard"       # top level: the standard wiring, or a list of { from = "a.x", to = "b.u" }

The standard wiring is plant -> controller <- reference, controller -> plant; with a sensor (SensorModel) the
plant's attitude and rates reach the controller through it (plant.roll -> sensor.roll, sensor.roll_meas ->
controller.roll), with an actuator (ActuatorModel) the torque reaches the plant through it (controller.tau_x ->
actuator.tau_cmd_x, actuator.tau_applied_x -> plant.tau_x) and the applied torque also goes to the controller's
optional inputs tau_applied_x/y/z, which it reads when its parameter tau_source is 1. It is derived from the roles
and the variables of the registry (cosim/wiring.py), so a model of another role joins it by its entry alone.
"""

from __future__ import annotations

import copy
import math
import os
import re
import tomllib
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from fmu_src.control.backstepping import APPLIED, APPLIED_TORQUE_INPUTS

from ..engine import ENGINES
from ..errors import FmuError, FmuFallback, ScenarioError, abbreviate, did_you_mean, shown
from ..fmus.built import built_kind
from ..fmus.catalog import (
    FMU_KINDS,
    MODELS,
    OPTIONAL_INPUTS,
    PROJECT,
    PYTHON_KIND,
    REQUIRED_ROLES,
    default_kind,
    entry,
    kind_folder,
)
from ..fmus.catalog import ROLE_NAMES as ROLES
from ..fmus.catalog import ROLES as KNOWN_ROLES
from ..fmus.inspect import check_fmu, whole_reason
from .master import ALGORITHMS, ComponentSpec, Connection, Master, model_description, period, periods
from .wiring import Ports, standard_wiring

# ROLES: every role a component may have (the registry's, plant_models/registry.py); REQUIRED_ROLES: those the standard wiring
# needs exactly one of (of the others it takes at most one).

SCENARIO_KEYS = {
    "name": str,
    "description": str,
    "start": float,
    "stop": float,
    "step": float,
    "algorithm": str,
    "engine": str,
    "fmu_dir": str,
    "fmus": str,
    "paper_table": str,
    "unconnected": list,
    "vehicle": str,  # a named vehicle for the plant and the mixer (cosim/presets.py)
    "imu": str,  # a named IMU (cosim/presets.py)
}

# A scenario name becomes a folder name (results/<name>): these characters only, not starting with ".".
NAME_RE = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]{0,127}")
# Component names become FMI instance names and column prefixes.
INSTANCE_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
# The most steps a run may have (checked before anything is allocated: a kept record is 8 bytes x ~60 columns a step).
MAX_STEPS = 100_000_000
COMPONENT_KEYS = {"fmu": str, "role": str, "parameters": dict, "map": dict, "step": float}
TOP_KEYS = {"scenario", "components", "connections"}

ANGLES = ("roll", "pitch", "yaw")


@dataclass
class ComponentDef:
    """One FMU instance of a scenario: its name, model, FMU file, role and the parameters set on it."""

    name: str
    model: str
    fmu: Path
    role: str
    parameters: dict[str, float] = field(default_factory=dict)
    # The FMU's own names of the variables the wiring names otherwise: {"roll": "phi", ...} for an FMU exported
    # elsewhere (the `map` key; the connections carry the FMU's names, so a run's id and identity follow them).
    map: dict[str, str] = field(default_factory=dict)
    # Its own communication step (the `step` key: a whole multiple of scenario.step, stepped every n-th communication
    # point and holding its outputs in between); None: the scenario's.
    step: float | None = None


@dataclass
class Scenario:
    """A checked scenario: its FMUs (`components`, by instance name), their parameters, the wiring, the time grid and
    the master algorithm. Change it through `with_parameters`, `with_settings` and `with_fmus`, which check as the
    file is checked and return copies."""

    name: str
    description: str
    source: Path | None
    start: float
    stop: float
    step: float
    algorithm: str
    components: dict[str, ComponentDef]
    connections: list[Connection]
    paper_table: str = ""  # which row of the paper's tables this scenario corresponds to, if any
    unconnected: tuple[str, ...] = ()  # inputs left at their start value on purpose (scenario.unconnected)
    fmus: str = PYTHON_KIND  # the implementation the model names resolve to (scenario.fmus, --fmus)
    engine: str = "auto"  # the loop that runs it (scenario.engine, --engine; quadcosim.engine.ENGINES)

    def role(self, role: str) -> ComponentDef | None:
        """The first component of `role` (one of ROLES: "plant", "controller", ...), or None."""
        return next((c for c in self.components.values() if c.role == role), None)

    @property
    def controller(self) -> ComponentDef | None:
        """The controller component, or None."""
        return self.role("controller")

    def master(self) -> Master:
        """The co-simulation master of this scenario (cosim.master.Master), not yet run."""
        comps = [ComponentSpec(c.name, c.fmu, c.role, dict(c.parameters), c.step) for c in self.components.values()]
        return Master(
            comps,
            self.connections,
            step=self.step,
            start=self.start,
            stop=self.stop,
            algorithm=self.algorithm,
            engine=self.engine,
        )

    def with_parameters(self, overrides: Mapping[str, Any], where: str = "override") -> Scenario:
        """A copy with `instance.parameter = value` overrides applied, each checked as the scenario file's
        `parameters` are (name, type, range, constraints); a mistake is a ScenarioError naming `where` and the key."""
        new = copy.deepcopy(self)
        for key, value in overrides.items():
            inst, _, pname = str(key).partition(".")
            if inst not in new.components or not pname:
                near = did_you_mean(inst, new.components) if pname else ""
                raise ScenarioError(
                    where,
                    str(key),
                    f"expected 'instance.parameter' with instance one of {', '.join(sorted(new.components))}{near}",
                )
            comp = new.components[inst]
            checked = {pname: value}
            _check_parameters(where, str(key), comp, checked)
            comp.parameters[pname] = checked[pname]
            _check_torque_source(where, comp, {c.dst for c in new.connections})
        return new

    def with_settings(self, **settings: Any) -> Scenario:
        """A copy with [scenario] settings replaced (`stop`, `start`, `step`, `algorithm`, `name`, `description`, ...),
        checked as in a scenario file; an unknown setting or a wrong value is a ScenarioError."""
        allowed = {f.name for f in fields(self)} - {"components", "connections", "source", "unconnected"}
        where = str(self.source) if self.source else "settings"
        for key in settings:
            if key not in allowed:
                raise ScenarioError(where, key, f"not a setting; settings: {', '.join(sorted(allowed))}")
        new = replace(copy.deepcopy(self), **settings)
        for key in ("start", "stop", "step"):
            setattr(new, key, _expect(where, key, getattr(new, key), float))
        check_grid(where, new.start, new.stop, new.step, ", ".join(k for k in ("start", "stop", "step") if k in settings))
        check_component_steps(where, new)
        if new.algorithm not in ALGORITHMS:
            raise ScenarioError(where, "algorithm", f"{new.algorithm!r}: must be one of {', '.join(ALGORITHMS)}")
        check_engine(where, "engine", new.engine)
        if not isinstance(new.name, str) or not NAME_RE.fullmatch(new.name):
            raise ScenarioError(where, "name", f"{new.name!r}: 1 to 128 of A-Z a-z 0-9 . _ -, not starting with '.'")
        return new

    def with_fmus(self, kind: str | None = None, fmu_dir: Path | None = None) -> Scenario:
        """A copy whose components of this project's models use the FMUs of `kind` (FMU_KINDS; None: the default,
        native once built) or those in `fmu_dir`; every parameter is checked again against the new FMUs."""
        where = str(self.source) if self.source else "fmus"
        if kind is not None:
            check_kind(where, "fmus", kind)
        if fmu_dir is None:
            kind = kind or resolve_default_kind()
            fmu_dir = kind_folder(kind)
        new = copy.deepcopy(self)
        new.fmus = kind or new.fmus
        for comp in new.components.values():
            if comp.model not in MODELS:
                continue
            path = Path(fmu_dir) / f"{comp.model}.fmu"
            if not path.is_file():
                raise ScenarioError(
                    where, f"components.{comp.name}.fmu", f"{path} not found; build the FMUs first: python build_fmu.py"
                )
            comp.fmu = path
            _check_parameters(where, f"components.{comp.name}.parameters", comp, dict(comp.parameters))
        return new


def native_only(sc: Scenario) -> bool:
    """Every FMU of `sc` is byte for byte a native (C) FMU this project built (fmus/built.py: its sha256 recorded by
    the build): no Python in them, nothing kept between runs of one process, so that a sweep worker may run them in its
    long-lived run process. What an FMU declares of itself (its generationTool) is not asked: any other FMU runs in a
    fresh child process of its own."""
    return all(built_kind(c.fmu) == "native" for c in sc.components.values())


def project_built(sc: Scenario) -> bool:
    """Every FMU of `sc` is byte for byte one this project built, Python or native (`quadcosim run` runs any other in
    a child process, where a crash ends that process only)."""
    return all(built_kind(c.fmu) is not None for c in sc.components.values())


def parse_assignments(items: Iterable[str], option: str = "--set") -> dict[str, Any]:
    """`NAME=VALUE` strings (the command line's --set) as {name: value}: an integer, a number, or the text itself
    (the parameter check then names what it expected); a malformed item is a ScenarioError naming the option."""
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name, text = name.strip(), text.strip()
        if not sep or not name or not text:
            raise ScenarioError(option, item, "expected NAME=VALUE with NAME as instance.parameter, e.g. controller.Gamma=5")
        value: Any = text
        if re.fullmatch(r"[+-]?\d+", text):
            value = int(text)
        else:
            try:
                value = float(text)
            except ValueError:
                pass
        out[name] = value
    return out


def resolve_default_kind() -> str:
    """The FMU kind of a scenario that names none: native once built, else Python (with one FmuFallback warning)."""
    kind, note = default_kind()
    if note:
        warnings.warn(note, FmuFallback, stacklevel=3)
    return kind


def fmu_dir_default(kind: str | None = None) -> Path:
    """The folder of the FMUs of `kind` (FMU_KINDS; None: the default kind, native once built): catalog.kind_folder."""
    return kind_folder(kind or resolve_default_kind())


def check_kind(source, key: str, kind: Any) -> str:
    """`kind` is one of FMU_KINDS (else a ScenarioError naming `key`)."""
    if not isinstance(kind, str) or kind not in FMU_KINDS:
        raise ScenarioError(source, key, f"{shown(kind)}: must be one of {', '.join(FMU_KINDS)}")
    return kind


def check_engine(source, key: str, engine: Any) -> str:
    """`engine` is one of quadcosim.engine.ENGINES (else a ScenarioError naming `key`)."""
    if not isinstance(engine, str) or engine not in ENGINES:
        raise ScenarioError(source, key, f"{engine!r}: must be one of {', '.join(ENGINES)}")
    return engine


# The model of each role standard_connections wires by instance name alone (every controller has the same interface).
STANDARD_MODELS = {"plant": "QuadrotorPlant", "controller": "AdaptiveUSDEController", "reference": "AttitudeReference"}
STANDARD_MODELS |= {"sensor": "SensorModel", "actuator": "ActuatorModel"}


def standard_connections(
    ctrl: str, plant: str, ref: str, sensor: str | None = None, actuator: str | None = None, applied: bool = False
) -> list[Connection]:
    """The paper's wiring of these instances of this project's models (cosim/wiring.py): plant -> controller (attitude,
    rates), reference -> controller, controller -> plant; through `sensor` and `actuator` when given, and (`applied`)
    the actuator's applied torque to the controller's optional inputs tau_applied_x/y/z."""
    named = {"controller": ctrl, "plant": plant, "reference": ref, "sensor": sensor, "actuator": actuator}
    ports = [registry_ports(name, role, STANDARD_MODELS[role]) for role, name in named.items() if name is not None]
    conns = standard_wiring(ports)
    if applied:
        return conns
    optional = {f"{p.name}.{v}" for p in ports for v, _, opt in p.inputs if opt}
    return [c for c in conns if c.dst not in optional]


def registry_ports(instance: str, role: str, model: str) -> Ports:
    """The ports of an instance of a model of the registry (plant_models/registry.py)."""
    m = entry(model)
    return Ports(
        instance, role, tuple((v.name, v.reads, v.optional) for v in m.inputs), tuple((v.name, v.carries) for v in m.outputs)
    )


def _ports(comp: ComponentDef) -> Ports:
    """A component's ports: its registry entry's, or (an FMU of someone else) every input reading and every output
    carrying its own name, or the interface's name its `map` gives it."""
    if entry(comp.model) is not None:
        return registry_ports(comp.name, comp.role, comp.model)
    own = {v: k for k, v in comp.map.items()}  # the FMU's names back to the interface's (`map`)
    variables = {own.get(n, n): v for n, v in fmu_variables(comp.fmu).items()}
    ins = tuple((n, n, False) for n, v in variables.items() if v.causality == "input")
    return Ports(comp.name, comp.role, ins, tuple((n, (n,)) for n, v in variables.items() if v.causality == "output"))


def _type_name(t: type) -> str:
    return {str: "a string", float: "a number", dict: "a table", int: "an integer", list: "a list"}.get(t, t.__name__)


def expect_value(source, key, value, typ):
    """The value of `key` in the file `source` when it is a `typ` (float: any finite int or float but a bool, returned
    as a float), else a ScenarioError naming the key and what it got. Sweep files are checked with it too."""
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(source, key, f"expected a number, got {shown(value)}")
        try:
            number = float(value)
        except OverflowError:  # an integer beyond the doubles
            raise ScenarioError(source, key, f"expected a finite number, got {shown(value)}") from None
        if not math.isfinite(number):
            raise ScenarioError(source, key, f"expected a finite number, got {shown(value)}")
        return number
    if not isinstance(value, typ):
        raise ScenarioError(source, key, f"expected {_type_name(typ)}, got {shown(value)}")
    return value


def refuse_unknown_keys(source, prefix, table: dict, allowed) -> None:
    """A ScenarioError naming the first key of `table` (as prefix + key) that is not in `allowed`, with the allowed."""
    for k in table:
        if k not in allowed:
            raise ScenarioError(
                source, f"{prefix}{k}", f"unknown key; allowed: {', '.join(sorted(allowed))}{did_you_mean(k, allowed)}"
            )


_expect, _unknown = expect_value, refuse_unknown_keys  # the short names this module's own checks call


def _model_variables(fmu: Path):
    return {v.name: v for v in model_description(fmu).modelVariables}


_MD_CACHE: dict[tuple[int, int, int, int], dict] = {}


def fmu_variables(fmu: Path) -> dict:
    """{name: FMPy ScalarVariable} of an FMU file, read once per file version: the file itself (device and inode,
    through any symbolic link), its modification time and size, from one stat (a battery parses thousands of loops:
    resolving the path each time cost more than the rest of the parse)."""
    st = os.stat(fmu)
    key = (st.st_dev, st.st_ino, st.st_mtime_ns, st.st_size)
    if key not in _MD_CACHE:
        _MD_CACHE[key] = _model_variables(fmu)
    return _MD_CACHE[key]


def _check_parameters(source, prefix, comp: ComponentDef, params: dict[str, Any]) -> None:
    """Each value of `params` (converted in place to the variable's type) exists, has the right type and lies in
    the FMU's range; then the cross-parameter constraints over the component's merged parameters."""
    variables = fmu_variables(comp.fmu)
    for pname, value in params.items():
        key = f"{prefix}" if prefix.endswith(pname) else f"{prefix}.{pname}"
        v = variables.get(pname)
        if v is None or v.causality != "parameter":
            names = sorted(n for n, x in variables.items() if x.causality == "parameter")
            raise ScenarioError(
                source,
                key,
                f"{comp.model} has no parameter {shown(pname)}; its parameters: {', '.join(names)}{did_you_mean(pname, names)}",
            )
        if v.type in ("Integer", "Int32"):  # FMI 2 and FMI 3 names
            if isinstance(value, bool) or not (isinstance(value, int) or (isinstance(value, float) and value.is_integer())):
                raise ScenarioError(source, key, f"expected an integer, got {shown(value)}")
            value = int(value)
        elif v.type in ("Real", "Float64"):
            value = _expect(source, key, value, float)
        lo = float(v.min) if v.min is not None else None
        hi = float(v.max) if v.max is not None else None
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ScenarioError(source, key, f"{shown(value)} is {_range_text(v)}")
        params[pname] = value
    merged = {n: (float(x.start) if x.start is not None else None) for n, x in variables.items() if x.causality == "parameter"}
    merged.update(comp.parameters)
    merged.update(params)
    _check_constraints(source, comp, merged, params)


def _range_text(v) -> str:
    """'outside the allowed range [0, 5] (rad; the initial roll)', an open end said in words ('... range: at least 0')
    rather than printed as None."""
    lo, hi = v.min, v.max
    what = "; ".join(x for x in (v.unit, v.description) if x)
    tail = f" ({what})" if what else ""
    if lo is not None and hi is not None:
        return f"outside the allowed range [{lo}, {hi}]{tail}"
    return f"outside the allowed range: {f'at least {lo}' if lo is not None else f'at most {hi}'}{tail}"


# Parameters that must be > 0 (an FMU would refuse them at initialization; checked here to name the file's key).
POSITIVE = (
    "k",
    "Gamma",
    "k_Theta",
    "k_Omega",
    "omega0",
    "J_x0",
    "J_y0",
    "J_z0",
    "J_x1",
    "J_y1",
    "J_z1",
    "Gamma_w",
    "b_rbf",
    "t_rise",
)


def _check_constraints(source, comp: ComponentDef, merged: dict[str, Any], params: dict[str, Any]) -> None:
    """Cross-parameter constraints that a user meets most often, checked here rather than at FMU start."""
    for a in "xyz":
        lo, hi = merged.get(f"theta_min_{a}"), merged.get(f"theta_max_{a}")
        if lo is not None and hi is not None and not lo < hi:
            raise ScenarioError(
                source,
                f"components.{comp.name}.parameters.theta_min_{a}",
                f"theta_min_{a} = {lo} must be below theta_max_{a} = {hi}",
            )
        th0 = merged.get(f"theta_hat0_{a}")
        if th0 is not None and lo is not None and hi is not None and not lo <= th0 <= hi:
            raise ScenarioError(
                source,
                f"components.{comp.name}.parameters.theta_hat0_{a}",
                f"theta_hat0_{a} = {th0} must lie in [theta_min_{a}, theta_max_{a}] = [{lo}, {hi}]",
            )
    for name in POSITIVE:
        if name in params and not params[name] > 0:
            raise ScenarioError(source, f"components.{comp.name}.parameters.{name}", f"{shown(params[name])}: must be > 0")


def parse(
    data: dict[str, Any],
    source: str | Path = "<scenario>",
    fmu_dir: Path | None = None,
    base_dir: Path | None = None,
    fmus: str | None = None,
) -> Scenario:
    """Validate a parsed TOML document and return the Scenario (`fmus`: the FMU kind, overriding the file's)."""
    _unknown(source, "", data, TOP_KEYS)
    vals, (start, stop, step), algorithm, fmu_dir = _settings(data, source, fmu_dir, base_dir, fmus)
    components = _components(data.get("components"), source, fmu_dir, base_dir)
    _apply_presets(source, vals, components)
    connections = _mapped(_connections(data.get("connections", "standard"), source, components), components, source)
    _check_connections(connections, source, components)
    unconnected = _check_wiring(connections, source, components, vals.get("unconnected", []))
    name = vals.get("name") or (Path(source).stem if str(source) != "<scenario>" else "scenario")
    if not NAME_RE.fullmatch(name):
        key = "scenario.name" if vals.get("name") else "scenario.name (default: the file name)"
        raise ScenarioError(
            source, key, f"{shown(name)}: a name is used as a folder name: 1 to 128 of A-Z a-z 0-9 . _ -, not starting with '.'"
        )
    sc = Scenario(
        name=name,
        description=vals.get("description", ""),
        source=Path(source) if str(source) != "<scenario>" else None,
        start=start,
        stop=stop,
        step=step,
        algorithm=algorithm,
        components=components,
        connections=connections,
        paper_table=vals.get("paper_table", ""),
        unconnected=unconnected,
        fmus=vals["fmus"],
        engine=check_engine(source, "scenario.engine", vals.get("engine", "auto")),
    )
    check_component_steps(source, sc)
    return sc


def check_component_steps(source, sc: Scenario) -> None:
    """Each component's own step (components.NAME.step): a whole multiple of scenario.step that divides the run
    (cosim.master.periods), else a ScenarioError naming the key."""
    specs = [ComponentSpec(c.name, c.fmu, c.role, {}, c.step) for c in sc.components.values()]
    for spec in specs:
        try:
            period(spec.step, sc.step, sc.stop - sc.start)
        except ValueError as exc:
            raise ScenarioError(source, f"components.{spec.name}.step", f"{exc} (scenario.step = {sc.step:g} s)") from None
    try:
        periods(specs, sc.step, sc.stop - sc.start)
    except ValueError as exc:
        raise ScenarioError(source, "components", str(exc)) from None


def multirate(sc: Scenario) -> bool:
    """Some component of `sc` steps slower than the scenario (a step of its own, longer than scenario.step)."""
    return any(period(c.step, sc.step, sc.stop - sc.start) > 1 for c in sc.components.values())


def _apply_presets(source, vals: dict[str, Any], components: dict[str, ComponentDef]) -> None:
    """The named vehicle and IMU of [scenario] under each component's own parameters (cosim/presets.py)."""
    from .presets import preset_parameters

    for cname, values in preset_parameters(source, vals, components, fmu_variables).items():
        comp = components[cname]
        own = comp.parameters
        comp.parameters = {}
        merged = {**values, **own}
        _check_parameters(source, f"scenario.{'imu' if comp.role == 'imu' else 'vehicle'}", comp, merged)
        comp.parameters = merged


def check_grid(source, start: float, stop: float, step: float, key: str = "") -> None:
    """The time grid: step > 0, stop > start, a whole number of steps, at most MAX_STEPS; `key` names what was
    set (default: the file's scenario.step or scenario.stop)."""
    if step <= 0:
        raise ScenarioError(source, key or "scenario.step", f"step = {step!r}: must be > 0")
    if stop <= start:
        raise ScenarioError(source, key or "scenario.stop", f"stop = {stop!r}: must be greater than start = {start!r}")
    if (stop - start) / step > MAX_STEPS:
        raise ScenarioError(
            source,
            key or "scenario.step",
            f"(stop - start) / step = {(stop - start) / step:.3g} steps; at most {MAX_STEPS:,} steps per run "
            "(a longer step or a shorter run)",
        )
    n = round((stop - start) / step)
    if not math.isclose(n * step, stop - start, rel_tol=1e-9, abs_tol=1e-12):
        raise ScenarioError(
            source, key or "scenario.step", f"stop - start = {stop - start:g} s is not a whole number of steps of {step:g} s"
        )


def _settings(
    data: dict[str, Any], source, fmu_dir: Path | None, base_dir: Path | None, fmus: str | None = None
) -> tuple[dict[str, Any], tuple[float, float, float], str, Path]:
    """The [scenario] table: its values (vals["fmus"]: the FMU kind), the time grid (start, stop, step), the
    algorithm and the FMU folder: `fmu_dir` (--fmu-dir), else `fmus` (--fmus, which overrides the file's fmu_dir),
    else the file's fmu_dir, else the folder of the file's fmus key (default python)."""
    sc = data.get("scenario", {})
    if not isinstance(sc, dict):
        raise ScenarioError(source, "scenario", "expected a table [scenario]")
    _unknown(source, "scenario.", sc, SCENARIO_KEYS)
    vals = {k: _expect(source, f"scenario.{k}", v, SCENARIO_KEYS[k]) for k, v in sc.items()}
    start = vals.get("start", 0.0)
    stop = vals.get("stop", 80.0)
    step = vals.get("step", 0.001)
    check_grid(source, start, stop, step)
    algorithm = vals.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        raise ScenarioError(source, "scenario.algorithm", f"{shown(algorithm)}: must be one of {', '.join(ALGORITHMS)}")
    if fmus is not None:
        vals["fmus"] = check_kind(source, "--fmus", fmus)
    if "fmus" in vals:
        check_kind(source, "scenario.fmus", vals["fmus"])
    if "fmu_dir" in vals and fmu_dir is None and fmus is None:
        d = Path(vals["fmu_dir"])
        fmu_dir = d if d.is_absolute() else ((base_dir or Path.cwd()) / d)
        if not fmu_dir.is_dir() and not d.is_absolute():
            fmu_dir = Path.cwd() / d
    if "fmus" not in vals:  # a folder given names its FMUs; else the default kind, native once built
        vals["fmus"] = PYTHON_KIND if fmu_dir is not None else resolve_default_kind()
    return vals, (start, stop, step), algorithm, fmu_dir or kind_folder(vals["fmus"])


def _components(comps_raw: Any, source, fmu_dir: Path, base_dir: Path | None) -> dict[str, ComponentDef]:
    """The [components.NAME] tables."""
    if not isinstance(comps_raw, dict) or not comps_raw:
        raise ScenarioError(source, "components", "expected at least one [components.NAME] table")
    for cname in comps_raw:
        if not INSTANCE_RE.fullmatch(cname):
            raise ScenarioError(
                source, f"components.{shown(cname)}", "an instance name: a letter or _, then up to 63 of A-Z a-z 0-9 _"
            )
    return {cname: _component(cname, craw, source, fmu_dir, base_dir) for cname, craw in comps_raw.items()}


def _component(cname: str, craw: Any, source, fmu_dir: Path, base_dir: Path | None) -> ComponentDef:
    """One [components.NAME] table: its FMU (a model name or a .fmu path), role and parameters."""
    prefix = f"components.{cname}"
    if not isinstance(craw, dict):
        raise ScenarioError(source, prefix, "expected a table")
    _unknown(source, prefix + ".", craw, COMPONENT_KEYS)
    if "fmu" not in craw:
        raise ScenarioError(source, prefix + ".fmu", f"missing; give a model name ({', '.join(MODELS)}) or a .fmu path")
    fmu_ref = _expect(source, prefix + ".fmu", craw["fmu"], str)
    if fmu_ref.endswith(".fmu"):
        p = Path(fmu_ref)
        path = p if p.is_absolute() else (base_dir or Path.cwd()) / p
        model = path.stem
    else:
        if fmu_ref not in MODELS:
            raise ScenarioError(
                source,
                prefix + ".fmu",
                f"unknown model {shown(fmu_ref)}; known: {', '.join(MODELS)} (or a path to a .fmu file)"
                f"{did_you_mean(fmu_ref, MODELS)}",
            )
        model, path = fmu_ref, fmu_dir / f"{fmu_ref}.fmu"
    if not path.is_file():
        raise ScenarioError(source, prefix + ".fmu", f"{path} not found; build the FMUs first: python build_fmu.py")
    try:
        fmu_variables(path)
    except FmuError as exc:  # an archive unsafe to unpack (fmus/archive.py): its own line
        raise ScenarioError(source, prefix + ".fmu", str(exc)) from None
    except Exception as exc:  # a corrupt zip, no modelDescription.xml, bad XML: FMPy's many exception types
        raise ScenarioError(source, prefix + ".fmu", f"{path}: not a valid FMU ({_fmu_problem(exc)})") from None
    try:
        check_fmu(path, model_description(path))  # a binary for this platform, of this model, with the FMI functions
    except FmuError as exc:
        raise ScenarioError(source, prefix + ".fmu", str(exc)) from None
    role = craw.get("role", KNOWN_ROLES.get(model))
    if role is None:
        raise ScenarioError(source, prefix + ".role", f"missing for FMU {model}; one of {', '.join(ROLES)}")
    role = _expect(source, prefix + ".role", role, str)
    if role not in ROLES:
        raise ScenarioError(source, prefix + ".role", f"{shown(role)}: must be one of {', '.join(ROLES)}")
    comp = ComponentDef(cname, model, path, role, {}, _variable_map(source, prefix + ".map", craw.get("map", {}), path))
    if "step" in craw:
        comp.step = _expect(source, prefix + ".step", craw["step"], float)
    params = dict(_expect(source, prefix + ".parameters", craw.get("parameters", {}), dict))
    _check_parameters(source, prefix + ".parameters", comp, params)
    comp.parameters = params
    return comp


def _role_counts() -> str:
    """What the standard wiring needs, in words: "exactly one plant, one controller and one reference, and at most
    one sensor and one actuator"."""

    def each(names: list[str]) -> str:
        ones = [f"one {r}" for r in names]
        return ones[0] if len(ones) == 1 else f"{', '.join(ones[:-1])} and {ones[-1]}"

    optional = [r for r in ROLES if r not in REQUIRED_ROLES]
    return f"exactly {each(list(REQUIRED_ROLES))}" + (f", and at most {each(optional)}" if optional else "")


def _connections(conns_raw: Any, source, components: dict[str, ComponentDef]) -> list[Connection]:
    """The top-level `connections`: "standard" (the paper's wiring) or a list of { from, to } tables."""
    if conns_raw == "standard":
        roles = {r: [c.name for c in components.values() if c.role == r] for r in ROLES}
        if any(len(roles[r]) != 1 for r in REQUIRED_ROLES) or any(len(roles[r]) > 1 for r in ROLES):
            raise ScenarioError(
                source,
                "connections",
                f"the standard wiring needs {_role_counts()} (found {', '.join(f'{len(roles[r])} {r}' for r in ROLES)}); "
                "list the connections",
            )
        return standard_wiring([_ports(c) for c in components.values()])
    if not isinstance(conns_raw, list):
        raise ScenarioError(source, "connections", f'expected "standard" or a list of tables, got {shown(conns_raw)}')
    connections = []
    for i, c in enumerate(conns_raw):
        key = f"connections[{i}]"
        if not isinstance(c, dict):
            raise ScenarioError(source, key, 'expected a table { from = "a.x", to = "b.u" }')
        _unknown(source, key + ".", c, {"from", "to"})
        for side in ("from", "to"):
            if side not in c:
                raise ScenarioError(source, f"{key}.{side}", "missing")
        connections.append(Connection(_expect(source, key + ".from", c["from"], str), _expect(source, key + ".to", c["to"], str)))
    return connections


def _variable_map(source, key: str, raw: Any, fmu: Path) -> dict[str, str]:
    """A component's `map` table: each name the wiring uses -> the FMU's variable of that meaning (which must exist)."""
    raw = _expect(source, key, raw, dict)
    variables = fmu_variables(fmu)
    out: dict[str, str] = {}
    for ours, theirs in raw.items():
        theirs = _expect(source, f"{key}.{ours}", theirs, str)
        if theirs not in variables:
            near = did_you_mean(theirs, variables)
            raise ScenarioError(source, f"{key}.{ours}", f"{shown(theirs)}: {fmu.name} has no such variable{near}")
        out[str(ours)] = theirs
    if len(set(out.values())) != len(out):
        raise ScenarioError(source, key, "two names are mapped to the same variable of the FMU")
    return out


def _mapped(connections: list[Connection], components: dict[str, ComponentDef], source) -> list[Connection]:
    """The connections with each end on a component that has a `map` renamed to the FMU's own variable; a mapped name
    that no connection uses is a ScenarioError (a typo would otherwise leave the FMU's input unconnected)."""
    used: set[tuple[str, str]] = set()

    def rename(end: str) -> str:
        inst, _, var = end.partition(".")
        comp = components.get(inst)
        if comp is None or var not in comp.map:
            return end
        used.add((inst, var))
        return f"{inst}.{comp.map[var]}"

    out = [Connection(rename(c.src), rename(c.dst)) for c in connections]
    for comp in components.values():
        for var in comp.map:
            if (comp.name, var) not in used:
                names = sorted(
                    {e.partition(".")[2] for c in connections for e in (c.src, c.dst) if e.startswith(comp.name + ".")}
                )
                near = did_you_mean(var, names)
                raise ScenarioError(
                    source,
                    f"components.{comp.name}.map.{var}",
                    f"no connection of {comp.name} uses {shown(var)}{near}; the wiring's names: {', '.join(names)}",
                )
    return out


def _check_connections(connections: list[Connection], source, components: dict[str, ComponentDef]) -> None:
    """Every connection runs from an output of a component to an input of one; no input is connected twice."""
    seen_dst: set[str] = set()
    for i, c in enumerate(connections):
        for side, ref, causality in (("from", c.src, "output"), ("to", c.dst, "input")):
            inst, _, var = ref.partition(".")
            key = f"connections[{i}].{side}"
            if inst not in components:
                raise ScenarioError(source, key, f"{shown(ref)}: no component {shown(inst)}; components: {', '.join(components)}")
            v = fmu_variables(components[inst].fmu).get(var)
            if v is None or v.causality != causality:
                names = sorted(n for n, x in fmu_variables(components[inst].fmu).items() if x.causality == causality)
                raise ScenarioError(
                    source,
                    key,
                    f"{shown(ref)}: {components[inst].model} has no {causality} {shown(var)}; "
                    f"its {causality}s: {', '.join(names)}",
                )
        if c.dst in seen_dst:
            raise ScenarioError(source, f"connections[{i}].to", f"{shown(c.dst)} is connected twice")
        seen_dst.add(c.dst)


def _fmu_problem(exc: BaseException) -> str:
    """What is wrong with an FMU file, from the exception FMPy raised reading it."""
    import zipfile

    if isinstance(exc, zipfile.BadZipFile):
        return "not a zip archive"
    if isinstance(exc, KeyError) and "modelDescription.xml" in str(exc):
        return "no modelDescription.xml in the archive"
    return f"its modelDescription.xml cannot be read: {whole_reason(exc)}"


def _dependencies(fmu: Path) -> dict[str, set[str]]:
    """Output name -> the inputs it depends on directly (ModelStructure; no dependencies attribute: every input)."""
    md = model_description(fmu)
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    out: dict[str, set[str]] = {}
    for u in md.outputs:
        deps = u.dependencies
        out[u.variable.name] = set(inputs) if deps is None else {d.name for d in deps if d.name in inputs}
    return out


def _check_wiring(
    connections: list[Connection], source, components: dict[str, ComponentDef], unconnected: list
) -> tuple[str, ...]:
    """Every input of a component is connected, optional (its registry entry says so) or listed in
    scenario.unconnected, and no chain of connections and direct dependencies (ModelStructure) leads from an output
    back to itself."""
    connected = {c.dst for c in connections}
    left: list[str] = []
    for i, ref in enumerate(unconnected):
        key = f"scenario.unconnected[{i}]"
        if not isinstance(ref, str):
            raise ScenarioError(source, key, f"expected a string 'instance.input', got {shown(ref)}")
        inst, _, var = ref.partition(".")
        comp = components.get(inst)
        if comp is None or getattr(fmu_variables(comp.fmu).get(var), "causality", None) != "input":
            raise ScenarioError(source, key, f"{shown(ref)} is not an input of a component")
        if ref in connected:
            raise ScenarioError(source, key, f"{shown(ref)} is connected; list only inputs left at their start value")
        left.append(ref)
    for comp in components.values():
        if comp.role not in ROLES:
            continue
        optional = OPTIONAL_INPUTS.get(comp.model, ())
        for var, v in fmu_variables(comp.fmu).items():
            ref = f"{comp.name}.{var}"
            if v.causality == "input" and ref not in connected and ref not in left and var not in optional:
                raise ScenarioError(
                    source,
                    "connections",
                    f"input {ref} ({comp.model}, {comp.role}) is not connected; connect it, or list it in "
                    f'[scenario] unconnected = ["{ref}"] to leave it at its start value ({v.start})',
                )
        _check_torque_source(source, comp, connected)
    _check_loops(connections, source, components)
    return tuple(left)


def _check_torque_source(source, comp: ComponentDef, connected: set[str]) -> None:
    """A controller told to feed its estimator the applied torque (tau_source = 1) has that torque connected."""
    if comp.parameters.get("tau_source") != APPLIED:
        return
    loose = [f"{comp.name}.{name}" for name in APPLIED_TORQUE_INPUTS if f"{comp.name}.{name}" not in connected]
    if loose:
        raise ScenarioError(
            source,
            f"components.{comp.name}.parameters.tau_source",
            f"1 feeds the estimator the applied torque, but {', '.join(loose)} are not connected: add an ActuatorModel "
            "component (the standard wiring then connects its tau_applied_x/y/z) or connect them",
        )


def _check_loops(connections: list[Connection], source, components: dict[str, ComponentDef]) -> None:
    """No algebraic loop: an output feeding, through connections and direct feedthrough, an input it depends on."""
    edges: dict[str, list[tuple[str, str]]] = {}  # node -> [(next node, what the edge is)]
    for i, c in enumerate(connections):
        edges.setdefault(c.src, []).append((c.dst, f"connections[{i}]"))
    for comp in components.values():
        for out, ins in _dependencies(comp.fmu).items():
            for inp in ins:
                edges.setdefault(f"{comp.name}.{inp}", []).append((f"{comp.name}.{out}", "direct feedthrough"))
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        path.append(node)
        for nxt, _ in edges.get(node, ()):
            if state.get(nxt) == 1:
                loop = path[path.index(nxt) :] + [nxt]
                raise ScenarioError(
                    source,
                    "connections",
                    "algebraic loop through direct feedthrough: " + " -> ".join(loop) + "; an output that depends directly "
                    "on an input (ModelStructure) must not feed that input back; remove one of these connections",
                )
            if nxt not in state:
                visit(nxt)
        path.pop()
        state[node] = 2

    for node in list(edges):
        if node not in state:
            visit(node)


# Limits on what an input file may hold (a mistake or a hostile file is one message, never a traceback or a hang).
MAX_FILE_BYTES = 64 << 20
MAX_DEPTH = 32  # levels of tables and arrays (the deepest a scenario or sweep file needs is 4)
INT_RANGE = (-(2**63), 2**63 - 1)  # TOML integers are 64-bit (tomllib reads any size)


def find_scenario(name: str | Path, folder: str = "scenarios") -> Path:
    """A scenario (or sweep) file: the path itself if it exists, else `<folder>/<name>.toml` of the working folder,
    else of the project, so that a bare name works as in the API (`quadcosim run paper`); a ScenarioError naming the
    nearest of the project's files and listing them, else."""
    path = Path(name)
    if path.is_file():
        return path
    stem = path.name.removesuffix(".toml")
    if path.parent == Path("."):
        for root in (Path.cwd(), PROJECT):
            candidate = root / folder / f"{stem}.toml"
            if candidate.is_file():
                return candidate
    known = sorted(p.stem for p in (PROJECT / folder).glob("*.toml"))
    listed = f"; the project's {'sweeps' if 'sweeps' in folder else 'scenarios'}: {', '.join(known)}" if known else ""
    raise ScenarioError(path, "", f"file not found{listed}{did_you_mean(stem, known)}")


def read_toml(path: Path) -> dict[str, Any]:
    """The parsed TOML document at `path`; a missing, huge or unreadable file, bad TOML, nesting deeper than
    MAX_DEPTH levels or an integer beyond 64 bits is one ScenarioError."""
    if not path.is_file():
        raise ScenarioError(path, "", "file not found")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ScenarioError(path, "", f"{size:,} bytes; an input file may have at most {MAX_FILE_BYTES:,}")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "", f"not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "", f"not UTF-8 text: {exc}") from None
    except RecursionError:
        raise ScenarioError(path, "", f"arrays or inline tables nested too deeply (at most {MAX_DEPTH} levels)") from None
    except ValueError as exc:  # tomllib: an integer of more digits than Python converts
        why = "an integer of more than 4300 digits (TOML integers are 64-bit)" if "digits" in str(exc) else str(exc)
        raise ScenarioError(path, "", f"not readable: {why}") from None
    check_limits(path, data)
    return data


def check_limits(source: str | Path, data: Any) -> None:
    """Refuse (ScenarioError naming the key) nesting deeper than MAX_DEPTH and integers beyond 64 bits; iterative,
    so that no depth of input can exhaust the stack."""
    todo: list[tuple[Any, str, int]] = [(data, "", 0)]
    while todo:
        value, key, depth = todo.pop()
        if isinstance(value, dict):
            items = [(f"{key}.{k}" if key else str(k), v) for k, v in value.items()]
        elif isinstance(value, list):
            items = [(f"{key}[{j}]", v) for j, v in enumerate(value)]
        else:
            if isinstance(value, int) and not isinstance(value, bool) and not INT_RANGE[0] <= value <= INT_RANGE[1]:
                raise ScenarioError(source, abbreviate(key, 120), f"{shown(value)}: TOML integers are 64-bit")
            continue
        if depth >= MAX_DEPTH:
            raise ScenarioError(source, abbreviate(key, 120), f"nested more than {MAX_DEPTH} levels deep")
        todo.extend((v, k, depth + 1) for k, v in items)


def load(path: str | Path, fmu_dir: Path | None = None, fmus: str | None = None) -> Scenario:
    """Read and validate a scenario file (`fmus`: the FMU kind, FMU_KINDS, overriding the file's scenario.fmus)."""
    path = Path(path)
    data = read_toml(path)
    base = path.resolve().parent
    # Relative paths in a scenario under scenarios/ are relative to the project (its parent).
    project = base.parent if base.name in ("scenarios", "sweeps") or base.parent.name == "scenarios" else base
    if base.parent.name == "scenarios":
        project = base.parent.parent
    return parse(data, path, fmu_dir, project, fmus)
