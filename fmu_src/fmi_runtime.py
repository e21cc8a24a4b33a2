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
from operator import attrgetter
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
        # Fast get/set: a plan per value-reference list the importer uses (it repeats the same few lists).
        self._attr_reals: dict[int, str] = {}  # Real variables held as plain attributes
        self._lazy: set[int] = set()  # outputs computed on demand by refresh_outputs()
        self._lazy_stale = True
        self._get_plans: dict[tuple[int, ...], tuple[Any, bool] | None] = {}
        self._set_plans: dict[tuple[int, ...], tuple[str, ...] | None] = {}

    # -- declaration --------------------------------------------------------------------------------
    def _register(self, name: str, var: Any, unit: str, description: str, **meta: Any) -> int:
        custom_getter = var.getter is not None
        self.register_variable(var)
        self.fmi_meta[name] = {"unit": unit, "description": description, **meta}
        if isinstance(var, Real) and not custom_getter:
            self._attr_reals[var.value_reference] = name
        return var.value_reference

    def add_input(self, name: str, unit: str, description: str, start: float = 0.0) -> None:
        setattr(self, name, start)
        vr = self._register(name, Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                       description=description), unit, description)
        self._input_names[vr] = name

    def add_output(self, name: str, unit: str, description: str, depends: tuple[str, ...] = (),
                   getter: Any = None, lazy: bool = False) -> None:
        """An output held in the attribute `name`; `depends` names the inputs it depends on directly (FMI
        ModelStructure). A `lazy` output is computed on demand: reading it calls `refresh_outputs()` first
        when an input was set or `publish()` ran since the last refresh (mark_outputs_stale)."""
        if getter is None:
            setattr(self, name, 0.0)
            if lazy:
                getter = self._lazy_getter(name)
        vr = self._register(name, Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                       initial=Fmi2Initial.exact, description=description, getter=getter),
                            unit, description, depends=tuple(depends))
        if lazy:
            self._attr_reals[vr] = name
            self._lazy.add(vr)

    def _lazy_getter(self, name: str) -> Any:
        def get() -> float:
            if self._lazy_stale:
                self.refresh_outputs()
            return getattr(self, name)

        return get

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

    def refresh_outputs(self) -> None:
        """Compute the lazy outputs into their attributes (a slave with lazy outputs overrides this)."""
        self._lazy_stale = False

    def mark_outputs_stale(self) -> None:
        """The lazy outputs must be recomputed before they are read next."""
        self._lazy_stale = True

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

    # The importer calls these once per FMI call; pythonfmu's defaults run one Python lambda per variable.
    def get_real(self, vrs: list[int]) -> list[float]:
        key = tuple(vrs)
        plan = self._get_plans.get(key, False)
        if plan is False:
            plan = self._get_plans[key] = self._plan_get(key)
        if plan is None:
            return super().get_real(vrs)
        fetch, lazy = plan
        if lazy and self._lazy_stale:
            self.refresh_outputs()
        return list(fetch(self))

    def _plan_get(self, vrs: tuple[int, ...]) -> tuple[Any, bool] | None:
        """(attribute fetcher returning a tuple, reads a lazy output) for Real attributes; None: pythonfmu's path."""
        names = [self._attr_reals.get(vr) for vr in vrs]
        if not names or None in names:
            return None
        if len(names) == 1:
            one = attrgetter(names[0])
            fetch = lambda obj: (one(obj),)  # noqa: E731
        else:
            fetch = attrgetter(*names)
        return fetch, any(vr in self._lazy for vr in vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._lazy_stale = True
        key = tuple(vrs)
        names = self._set_plans.get(key, False)
        if names is False:
            names = self._set_plans[key] = self._plan_set(key)
        # Fast path: inputs only, every value finite (a non-finite sum sends them one by one through the checks).
        if names is not None and math.isfinite(sum(values)):
            self.__dict__.update(zip(names, values, strict=True))
            return None
        isfinite = math.isfinite
        names = self.vars
        for vr, value in zip(vrs, values, strict=True):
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

    def _plan_set(self, vrs: tuple[int, ...]) -> tuple[str, ...] | None:
        """The attribute names when every value reference is a distinct input; None: the checked path."""
        names = tuple(self._input_names.get(vr) for vr in vrs)
        if not names or None in names or len(set(names)) != len(names):
            return None
        return names  # type: ignore[return-value]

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
            # A fresh core from the restored parameters (the plant has no retune), then its saved state.
            # The outputs are the restored variables (not published again: a pending tunable change
            # must not show before the next step).
            self.core = self.make_core(self.param_values())
            self.set_core_state(state["core"])
        # Inputs and core state were replaced: outputs computed on demand (the plant's G1_true) are recomputed.
        self.mark_outputs_stale()
        self._dirty = bool(state.get("dirty", False))

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return json.dumps(state).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return json.loads(state.decode("utf-8"))
