"""Shared FMI-slave plumbing for every FMU: variables with metadata, fast get/set, input and error checks, state.

A slave script subclasses `QuadSlave`, declares its variables with `add_input` / `add_output` /
`add_parameters` and implements `make_core()` and `compute(t, h)`. Everything FMI-specific lives here:

- NaN or Inf arriving at an input is refused (the last finite value is kept), logged with the
  variable, value and time, and the next fmi2DoStep fails with fmi2Discard: pythonfmu cannot return
  fmi2Error from fmi2SetReal without declaring the whole process fatal.
- A core error in a step (singularity, non-finite result) is logged at error level and the step
  returns fmi2Discard; the instance stays failed and its outputs keep their last finite values.
- A parameter out of range fails fmi2ExitInitializationMode (pythonfmu reports any exception
  there as fmi2Fatal) after an error log naming the parameter, its value and what is allowed.
- Tunable parameters set between steps are validated and take effect at the next step.
- fmi2GetFMUstate captures the full internal state (core filters, estimates, integrator state).
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from fmu_src.control.paramspec import ParamInfo

FMU_VERSION = "1.0.0"

# pythonfmu 0.7's fmi2Instantiate (findClass) re-executes the slave script in its module's namespace and
# then releases one reference to that namespace it never owned. A slave module without functions of its
# own (the controller scripts) loses its namespace at the first instantiation and the second one in the
# same process fails or crashes. Every class statement of a slave runs __init_subclass__, at import and
# at each re-execution: holding one reference there balances the one released.
_NAMESPACE_PINS: list[dict] = []


class QuadSlave(Fmi2Slave):
    """Base of every FMU slave in this project."""

    author = "quadcosim"
    license = "MIT"
    version = FMU_VERSION

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        module = sys.modules.get(cls.__module__)
        if module is not None:
            _NAMESPACE_PINS.append(vars(module))

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.fmi_meta: dict[str, dict[str, Any]] = {}
        self._input_names: dict[int, str] = {}
        self._param_names: dict[int, str] = {}
        self._tunable: set[int] = set()
        self._params: list[ParamInfo] = []
        self._dirty = False
        self._failed: str | None = None
        self._initialized = False
        self.core: Any = None
        self.time = 0.0

    # -- declaration --------------------------------------------------------------------------------
    def _register(self, name: str, var: Any, unit: str, description: str, **meta: Any) -> int:
        self.register_variable(var)
        self.fmi_meta[name] = {"unit": unit, "description": description, **meta}
        return var.value_reference

    def add_input(self, name: str, unit: str, description: str, start: float = 0.0) -> None:
        setattr(self, name, start)
        vr = self._register(name, Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                       description=description), unit, description)
        self._input_names[vr] = name

    def add_output(self, name: str, unit: str, description: str, depends: tuple[str, ...] = (),
                   getter: Any = None) -> None:
        """An output; `depends` names the inputs it depends on directly (FMI ModelStructure)."""
        if getter is None:
            setattr(self, name, 0.0)
        self._register(name, Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                  initial=Fmi2Initial.exact, description=description, getter=getter),
                       unit, description, depends=tuple(depends))

    def add_parameters(self, infos: list[ParamInfo]) -> None:
        for p in infos:
            setattr(self, p.name, p.default)
            variability = Fmi2Variability.tunable if p.tunable else Fmi2Variability.fixed
            cls = Integer if p.integer else Real
            vr = self._register(p.name, cls(p.name, causality=Fmi2Causality.parameter, variability=variability,
                                            description=p.description),
                                p.unit, p.description, min=p.min, max=p.max)
            self._param_names[vr] = p.name
            if p.tunable:
                self._tunable.add(vr)
            self._params.append(p)

    # -- hooks for the slave script ---------------------------------------------------------------------
    def make_core(self, values: dict[str, float]) -> Any:
        raise NotImplementedError

    def retune_core(self, values: dict[str, float]) -> None:
        raise NotImplementedError

    def publish(self) -> None:
        """Copy core outputs into the output attributes (called after initialization and every step)."""

    def compute(self, t: float, h: float) -> None:
        raise NotImplementedError

    def core_state(self) -> dict:
        return self.core.get_state()

    def set_core_state(self, state: dict) -> None:
        self.core.set_state(state)

    # -- FMI ----------------------------------------------------------------------------------------------
    def param_values(self) -> dict[str, float]:
        return {p.name: getattr(self, p.name) for p in self._params}

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.time = start_time

    def exit_initialization_mode(self) -> None:
        if self._failed is not None:  # a non-finite parameter or start value was refused by set_real
            self._fatal(self._failed)
        values = self.param_values()
        for p in self._params:
            v = values[p.name]
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                self._fatal(f"parameter {p.name} = {v!r}: must be a finite number")
            if (p.min is not None and v < p.min) or (p.max is not None and v > p.max):
                self._fatal(f"parameter {p.name} = {v!r} {p.unit}: outside [{p.min}, {p.max}]")
        try:
            self.core = self.make_core(values)
        except ValueError as exc:
            self._fatal(f"parameter out of range: {exc}")
        self._initialized = True
        self._dirty = False
        self.publish()

    def _fatal(self, msg: str) -> None:
        self.log(f"{self.instance_name}: {msg}", Fmi2Status.error)
        raise ValueError(msg)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        isfinite = math.isfinite
        names = self.vars
        for vr, value in zip(vrs, values):
            name = names[vr].name
            if not isfinite(value):
                msg = f"{self.instance_name}: t = {self.time:.6g} s: non-finite value {value!r} at {name}; value refused"
                self.log(msg, Fmi2Status.error)
                if self._failed is None:
                    self._failed = msg
                continue
            setattr(self, name, value)
            if vr in self._param_names and self._initialized:
                self._dirty = True
        return None

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        super().set_integer(vrs, values)
        if self._initialized and any(vr in self._tunable for vr in vrs):
            self._dirty = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed is not None:
            self.log(f"{self._failed} (instance stopped at t = {self.time:.6g} s)", Fmi2Status.error)
            return False
        if self._dirty:
            try:
                self.retune_core(self.param_values())
            except ValueError as exc:
                self._failed = f"{self.instance_name}: t = {current_time:.6g} s: parameter out of range: {exc}"
                self.log(self._failed, Fmi2Status.error)
                return False
            self._dirty = False
        try:
            self.compute(current_time, step_size)
        except ArithmeticError as exc:
            self._failed = f"{self.instance_name}: {exc}"
            self.log(self._failed, Fmi2Status.error)
            return False
        self.time = current_time + step_size
        return True

    # -- FMU state: registered variables plus the complete core state -------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "vars": {v.name: v.getter() for v in self.vars.values() if v.setter is not None},
            "core": None if self.core is None else self.core_state(),
            "time": self.time,
            "failed": self._failed,
            "initialized": self._initialized,
            "dirty": self._dirty,  # a tunable change set before the save still takes effect at the next step
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        for name, value in state["vars"].items():
            setattr(self, name, value)
        self.time = state["time"]
        self._failed = state["failed"]
        self._initialized = state["initialized"]
        if state["core"] is not None:
            # A fresh core from the restored parameters (the plant has no retune), then its saved state;
            # publish() refreshes the outputs and any cached output (the plant's G1_true).
            self.core = self.make_core(self.param_values())
            self.set_core_state(state["core"])
            self.publish()
        self._dirty = bool(state.get("dirty", False))

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return json.dumps(state).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return json.loads(state.decode("utf-8"))
