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
from operator import attrgetter, itemgetter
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
        # Inputs and outputs live in two flat lists, in declaration order (`self.name` reads and writes its
        # slot through a class property): the slave reads `_u`, publishes into `_y`, and get_real/set_real
        # move whole lists. Parameters stay plain attributes.
        self._u: list[float] = []
        self._y: list[float] = []
        self._in_pos: dict[int, int] = {}  # value reference -> slot in _u
        self._out_pos: dict[int, int] = {}  # value reference -> slot in _y
        self._attr_reals: dict[int, str] = {}  # other Real variables held as plain attributes
        self._lazy: set[int] = set()  # outputs computed on demand by refresh_outputs()
        self._lazy_stale = True
        # A plan per value-reference list the importer uses (it repeats the same few lists): the last one of
        # each length is checked first, by list equality.
        self._get_last: dict[int, tuple] = {}
        self._set_last: dict[int, tuple] = {}
        self._plans: dict[tuple[str, tuple[int, ...]], tuple] = {}

    # -- declaration --------------------------------------------------------------------------------
    def _register(self, name: str, var: Any, unit: str, description: str, **meta: Any) -> int:
        custom_getter = var.getter is not None
        self.register_variable(var)
        self.fmi_meta[name] = {"unit": unit, "description": description, **meta}
        if isinstance(var, Real) and not custom_getter and var.causality != Fmi2Causality.output:
            self._attr_reals[var.value_reference] = name
        return var.value_reference

    def _slot(self, name: str, store: str, pos: int) -> None:
        """`self.name` is slot `pos` of the list `self.<store>` (a property on the slave class)."""
        cls = type(self)
        if name not in cls.__dict__:
            setattr(cls, name, property(lambda obj: getattr(obj, store)[pos],
                                        lambda obj, value: getattr(obj, store).__setitem__(pos, value)))

    def add_input(self, name: str, unit: str, description: str, start: float = 0.0) -> None:
        """An input, slot len(_u) of `self._u` (inputs in declaration order)."""
        pos = len(self._u)
        self._slot(name, "_u", pos)
        self._u.append(start)
        vr = self._register(name, Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                       description=description), unit, description)
        self._input_names[vr] = name
        self._in_pos[vr] = pos

    def add_output(self, name: str, unit: str, description: str, depends: tuple[str, ...] = (),
                   getter: Any = None, lazy: bool = False) -> int:
        """An output, slot len(_y) of `self._y` (returned; outputs in declaration order), unless `getter`
        serves it. `depends` names the inputs it depends on directly (FMI ModelStructure). A `lazy` output
        is computed on demand: reading it calls `refresh_outputs()` first when an input was set or
        `mark_outputs_stale()` was called since the last refresh."""
        pos = len(self._y)
        if getter is None:
            self._slot(name, "_y", pos)
            self._y.append(0.0)
            if lazy:
                getter = self._lazy_getter(name)
        vr = self._register(name, Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                       initial=Fmi2Initial.exact, description=description, getter=getter),
                            unit, description, depends=tuple(depends))
        if len(self._y) > pos:
            self._out_pos[vr] = pos
            if lazy:
                self._lazy.add(vr)
        return pos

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
    # Plans: (vrs, kind, a, b, lazy). get: kind 1 = outputs a..b-1 in order (a slice of _y), 2 = other
    # outputs (itemgetter `a` on _y), 3 = other attributes (attrgetter `a`), 0 = pythonfmu's path.
    def get_real(self, vrs: list[int]) -> list[float]:
        plan = self._get_last.get(len(vrs))
        if plan is None or plan[0] != vrs:
            plan = self._plan("get", vrs)
        kind = plan[1]
        if plan[4] and self._lazy_stale:
            self.refresh_outputs()
        if kind == 1:
            return self._y[plan[2]:plan[3]]
        if kind == 2:
            return list(plan[2](self._y))
        if kind == 3:
            return list(plan[2](self))
        return super().get_real(vrs)

    def _plan(self, what: str, vrs: list[int]) -> tuple:
        key = (what, tuple(vrs))
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = (list(vrs), *(self._plan_get(key[1]) if what == "get" else self._plan_set(key[1])))
        (self._get_last if what == "get" else self._set_last)[len(vrs)] = plan
        return plan

    def _plan_get(self, vrs: tuple[int, ...]) -> tuple:
        out = self._out_pos
        lazy = any(vr in self._lazy for vr in vrs)
        if vrs and all(vr in out for vr in vrs):
            pos = [out[vr] for vr in vrs]
            if pos == list(range(pos[0], pos[0] + len(pos))):
                return 1, pos[0], pos[0] + len(pos), lazy
            return 2, _tuple_getter(itemgetter, pos), None, lazy
        names = [self._attr_reals.get(vr) for vr in vrs]
        if vrs and None not in names:
            return 3, _tuple_getter(attrgetter, names), None, False
        return 0, None, None, False

    # set: kind 1 = every input in declaration order (the list is taken as it is), 2 = inputs (slots `a`),
    # 0 = the checked path (parameters, repeated references).
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._lazy_stale = True
        plan = self._set_last.get(len(vrs))
        if plan is None or plan[0] != vrs:
            plan = self._plan("set", vrs)
        kind = plan[1]
        # Fast path: every value finite (a non-finite sum sends them one by one through the checks).
        if kind and math.isfinite(sum(values)):
            if kind == 1:
                self._u = values
            else:
                u = self._u
                for pos, value in zip(plan[2], values, strict=True):
                    u[pos] = value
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
            if vr in self._param_names and self._initialized:
                if vr not in self._tunable:
                    self._refuse_fixed(name, value)
                    continue
                self._dirty = True
            setattr(self, name, value)
        return None

    def _refuse_fixed(self, name: str, value: Any) -> None:
        """A fixed parameter set after initialization: refused, logged, and the next step fails (FMI error)."""
        msg = (f"{self.instance_name}: t = {self.time:.6g} s: parameter {name} is fixed (variability 'fixed'): "
               f"it cannot change after initialization; value {value!r} refused")
        self.log(msg, Fmi2Status.error)
        if self._failed is None:
            self._failed = msg

    def _plan_set(self, vrs: tuple[int, ...]) -> tuple:
        pos = [self._in_pos.get(vr) for vr in vrs]
        if not pos or None in pos or len(set(pos)) != len(pos):
            return 0, None, None, False
        if pos == list(range(len(self._u))):
            return 1, None, None, False
        return 2, tuple(pos), None, False

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        if self._initialized:
            for vr, value in zip(vrs, values, strict=True):
                if vr in self._param_names and vr not in self._tunable:
                    self._refuse_fixed(self.vars[vr].name, value)
                    return None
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


def _tuple_getter(getter: Any, keys: list) -> Any:
    """itemgetter/attrgetter that always returns a tuple (one key alone returns the bare value)."""
    if len(keys) == 1:
        one = getter(keys[0])
        return lambda obj: (one(obj),)
    return getter(*keys)
