"""The C cores of the native FMUs (native/src) equal the Python cores bit for bit, refusals and messages included."""

from __future__ import annotations

import ctypes
import math
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from fmu_src.control import portable_math as pmath
from fmu_src.control.controllers import CONTROLLERS
from fmu_src.control.estimator import ControllerError
from fmu_src.control.paramspec import fmu_parameters, from_flat
from plant_models.actuator import ActuatorCore, ActuatorParams
from plant_models.noise import normal, stream_key
from plant_models.quadrotor import PlantError, PlantParams, QuadrotorCore
from plant_models.reference import ReferenceCore, ReferenceParams
from plant_models.sensor import CHANNELS, SensorCore, SensorError, SensorParams
from quadcosim.fmus.native import CFLAGS, WARNINGS
from quadcosim.fmus.native.build import core_sources
from quadcosim.fmus.native.codegen import read_model_description
from tests.spec_strategies import with_domain

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parent.parent
NATIVE = ROOT / "native"
MODELS = ["QuadrotorPlant", "AttitudeReference", *CONTROLLERS, "SensorModel", "ActuatorModel"]
MSG_LEN = 512


@pytest.fixture(scope="session")
def shim(fmu_dir: Path, tmp_path_factory) -> ctypes.CDLL:
    """The cores, every model (its model file generated from the registry) and the test shim compiled into one
    shared library with the builder's flags (gcc)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is not on PATH: the native cores cannot be compiled")
    out = tmp_path_factory.mktemp("native")
    mds = {m: read_model_description(fmu_dir / f"{m}.fmu") for m in MODELS}
    c_files = core_sources(mds, out)
    (out / "qc_shim_models.h").write_text("".join(f"QC_SHIM_MODEL({m})\n" for m in MODELS))
    shutil.copyfile(NATIVE / "tests" / "qc_test_shim.c", out / "qc_test_shim.c")
    objects = []
    for name in [*c_files, "qc_test_shim.c"]:
        stem = Path(name).stem
        defs = [f"-DQC_MODEL=qc_model_{stem}"] if stem in MODELS else []
        obj = out / (stem + ".o")
        flags = [f for f in CFLAGS if f != "-fvisibility=hidden"]  # the shim's functions are called through ctypes
        cmd = [gcc, *flags, *WARNINGS, f"-I{out}", *defs, "-c", str(out / name), "-o", str(obj)]
        run = subprocess.run(cmd, capture_output=True, text=True)
        assert run.returncode == 0 and not run.stderr, f"gcc {name}:\n{run.stderr}"
        objects.append(str(obj))
    lib = out / "qc_test_shim.so"
    run = subprocess.run([gcc, "-shared", "-o", str(lib), *objects, "-lm"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    so = ctypes.CDLL(str(lib))
    vp, dp, cp = ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_char_p
    for name, res, args in (
        ("shim_model", vp, [cp]),
        ("shim_core_size", ctypes.c_size_t, [vp]),
        ("shim_n_vars", ctypes.c_size_t, [vp]),
        ("shim_var_name", cp, [vp, ctypes.c_size_t]),
        ("shim_var_causality", ctypes.c_int, [vp, ctypes.c_size_t]),
        ("shim_defaults", None, [vp, dp]),
        ("shim_init", ctypes.c_int, [vp, vp, dp, ctypes.c_double, cp]),
        ("shim_retune", ctypes.c_int, [vp, vp, dp, cp]),
        ("shim_publish", None, [vp, vp, dp]),
        ("shim_step", ctypes.c_int, [vp, vp, dp, ctypes.c_double, ctypes.c_double, cp]),
        ("shim_refresh", ctypes.c_int, [vp, vp, dp]),
        ("shim_refresh_checked", ctypes.c_int, [vp, vp, dp, ctypes.c_double, cp]),
        ("shim_repr", None, [ctypes.c_double, cp]),
        ("shim_fmt_g", None, [ctypes.c_double, ctypes.c_int, cp]),
        ("shim_repr_value", None, [ctypes.c_double, ctypes.c_int, cp]),
        ("shim_py_square", ctypes.c_double, [ctypes.c_double, ctypes.POINTER(ctypes.c_int)]),
    ):
        fn = getattr(so, name)
        fn.restype, fn.argtypes = res, args
    return so


class CoreError(Exception):
    """A hook returned QC_FAIL or QC_FAIL_OUTPUTS (rc); the message is the exception's text."""

    def __init__(self, text: str, rc: int) -> None:
        super().__init__(text)
        self.rc = rc


class Native:
    """One model instance over the shim: the variable array by name, and the hooks."""

    def __init__(self, lib: ctypes.CDLL, model: str) -> None:
        self.lib = lib
        self.m = lib.shim_model(model.encode())
        assert self.m, f"{model} is not in the shim"
        n = lib.shim_n_vars(self.m)
        self.names = [lib.shim_var_name(self.m, i).decode() for i in range(n)]
        self.vr = {name: i for i, name in enumerate(self.names)}
        self.outputs = [nm for i, nm in enumerate(self.names) if lib.shim_var_causality(self.m, i) == 2]
        self.inputs = [nm for i, nm in enumerate(self.names) if lib.shim_var_causality(self.m, i) == 1]
        self.v = (ctypes.c_double * n)()
        lib.shim_defaults(self.m, self.v)
        self.core = ctypes.create_string_buffer(lib.shim_core_size(self.m))
        self.msg = ctypes.create_string_buffer(MSG_LEN)

    def set(self, values: dict[str, float]) -> None:
        for name, value in values.items():
            self.v[self.vr[name]] = value

    def _check(self, rc: int) -> None:
        if rc != 0:
            raise CoreError(self.msg.value.decode(), rc)

    def init(self, t0: float = 0.0) -> None:
        self._check(self.lib.shim_init(self.m, self.core, self.v, t0, self.msg))
        self.lib.shim_publish(self.m, self.core, self.v)

    def retune(self) -> None:
        self._check(self.lib.shim_retune(self.m, self.core, self.v, self.msg))

    def step(self, t: float, h: float) -> None:
        self._check(self.lib.shim_step(self.m, self.core, self.v, t, h, self.msg))

    def refresh(self) -> None:
        self.lib.shim_refresh(self.m, self.core, self.v)

    def refresh_checked(self, t: float) -> None:
        self._check(self.lib.shim_refresh_checked(self.m, self.core, self.v, t, self.msg))

    def out(self) -> list[float]:
        return [self.v[self.vr[name]] for name in self.outputs]


def bits(values) -> list[bytes]:
    """The float64 bit patterns (distinguishes -0.0 from 0.0 and compares NaN payloads)."""
    return [struct.pack("<d", float(x)) for x in values]


def python_error(fn) -> str | None:
    """The text of the exception fn() raises (None if it returns)."""
    try:
        fn()
    except Exception as exc:  # noqa: BLE001 - every exception class the Python core raises is compared by text
        return str(exc)
    return None


# -- formatting ----------------------------------------------------------------------------------------


def _c_text(fn, *args) -> str:
    buf = ctypes.create_string_buffer(64)
    fn(*args, buf)
    return buf.value.decode()


SPECIAL = [
    0.0,
    -0.0,
    1.0,
    2.0,
    0.1,
    1e16,
    1e15,
    9999999999999998.0,
    1e-4,
    1e-5,
    1.5e300,
    5e-324,
    2.2250738585072014e-308,
    1.7976931348623157e308,
    math.inf,
    -math.inf,
    math.nan,
    -math.nan,
    123456789.125,
    0.3,
    2.0**-1074,
    1 / 3,
]


@settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(x=st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(SPECIAL))
def test_repr_and_g_match_python(shim, x: float) -> None:
    """qc_repr is Python's repr, qc_fmt_g is Python's format 'g', on random and special doubles."""
    assert _c_text(shim.shim_repr, x) == repr(x)
    for p in (3, 6):
        assert _c_text(shim.shim_fmt_g, x, p) == format(x, f".{p}g")


def test_repr_powers_of_two(shim) -> None:
    """qc_repr agrees with repr on every power of two and its neighbours (the lopsided rounding intervals)."""
    for k in range(-1074, 1024):
        x = math.ldexp(1.0, k)
        for y in (x, math.nextafter(x, 0.0), math.nextafter(x, math.inf), -x):
            if math.isfinite(y):
                assert _c_text(shim.shim_repr, y) == repr(y)


def test_repr_value_integer(shim) -> None:
    """An Integer variable's value prints as a Python int, a Real one as a float."""
    assert _c_text(shim.shim_repr_value, 1000.0, 1) == "1000"
    assert _c_text(shim.shim_repr_value, 0.0, 1) == "0"
    assert _c_text(shim.shim_repr_value, 1000.0, 0) == "1000.0"


@settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(x=st.floats(allow_nan=True, allow_infinity=True) | st.floats(-1e4, 1e4) | st.sampled_from([1.5e154, -2e154, 1e-160]))
def test_square_is_the_portable_pow(shim, x: float) -> None:
    """qc_py_square(x) is the Python cores' portable_math.pow(x, 2.0) (x * x, rounded once), errors included."""
    err = ctypes.c_int(0)
    got = shim.shim_py_square(x, ctypes.byref(err))
    try:
        want = pmath.pow(x, 2.0)
    except OverflowError:
        assert err.value == 2  # QC_PY_RANGE
        return
    assert err.value == 0 and bits([got]) == bits([want]) == bits([x * x])


# -- the reference -------------------------------------------------------------------------------------

REF_SPECS = fmu_parameters(ReferenceParams)


def small() -> st.SearchStrategy[float]:
    return st.floats(-3.0, 3.0, allow_nan=False) | st.sampled_from([0.0, -0.0, 0.5, 0.2])


def ref_domain() -> st.SearchStrategy[dict]:
    """Reference parameters: all axes equal (the folded `same` branch) or each its own."""

    def build(mode, same, vals):
        out = {"mode": mode}
        for k, name in enumerate(("amp", "omega", "phase", "offset")):
            for j, axis in enumerate(("roll", "pitch", "yaw")):
                v = vals[3 * k + (0 if same and name in ("omega", "phase") else j)]
                out[f"{name}_{axis}"] = abs(v) if name == "omega" and v != 0.0 else v  # omega >= 0 (-0.0 kept)
        out["t_step"], out["t_rise"] = vals[12], abs(vals[13]) + 0.01
        return out

    return st.builds(build, st.integers(0, 2), st.booleans(), st.lists(small(), min_size=14, max_size=14))


def ref_params() -> st.SearchStrategy[dict]:
    """Every reference parameter from its specification, half the time with the joint draws above."""
    return with_domain(REF_SPECS, ref_domain())


steps = st.lists(st.floats(1e-4, 0.5), min_size=1, max_size=6)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=ref_params(), t0=st.floats(-2.0, 5.0), hs=steps)
def test_reference_matches_python(shim, values: dict, t0: float, hs: list[float]) -> None:
    """AttitudeReference: every output after initialization and after each step has the Python core's bits (or both
    refuse the parameters with the same text)."""
    nat = Native(shim, "AttitudeReference")
    nat.set(values)
    expected = python_error(lambda: ReferenceCore(from_flat(ReferenceParams, values), t0))
    if expected is not None:
        with pytest.raises(CoreError) as got:
            nat.init(t0)
        assert str(got.value) == expected
        return
    core = ReferenceCore(from_flat(ReferenceParams, values), t0)
    nat.init(t0)
    ang, vel, acc = core.outputs()
    assert bits(nat.out()) == bits([*ang, *vel, *acc])
    t = t0
    for h in hs:
        nat.step(t, h)
        core.t = t + h
        ang, vel, acc = core.outputs()
        assert bits(nat.out()) == bits([*ang, *vel, *acc])
        t += h


def test_reference_retune_and_refusals(shim) -> None:
    """A retune takes effect at the next step; an invalid parameter is refused with the Python text."""
    nat = Native(shim, "AttitudeReference")
    nat.init(0.0)
    nat.set({"amp_roll": 0.7, "omega_pitch": 2.0})
    nat.retune()
    core = ReferenceCore(from_flat(ReferenceParams, {"amp_roll": 0.7, "omega_pitch": 2.0}), 0.0)
    nat.step(0.0, 0.1)
    core.t = 0.1
    ang, vel, acc = core.outputs()
    assert bits(nat.out()) == bits([*ang, *vel, *acc])
    for bad in ({"t_rise": 0.0}, {"t_rise": -1.0}, {"omega_yaw": -2.0}, {"mode": 3}):
        expected = python_error(lambda b=bad: ReferenceParams(**{**{p.name: p.default for p in REF_SPECS}, **b}).validate())
        assert expected is not None
        fresh = Native(shim, "AttitudeReference")
        fresh.set(bad)
        with pytest.raises(CoreError) as exc:
            fresh.init(0.0)
        assert str(exc.value) == expected
        nat.set({**{p.name: p.default for p in REF_SPECS}, **bad})
        with pytest.raises(CoreError) as exc:
            nat.retune()
        assert str(exc.value) == expected


def step_error_text(exc: BaseException) -> str:
    """What a C hook says for a Python exception: the core's own text, or '<class>: <text>' for a math error."""
    if isinstance(exc, (PlantError, ControllerError, SensorError)):
        return str(exc)
    return f"{type(exc).__name__}: {exc}"


# -- the plant -----------------------------------------------------------------------------------------

PITCH_LIMIT = 1.5533430342749532
PLANT_DEFAULTS = {p.name: p.default for p in fmu_parameters(PlantParams)}


def plant_domain() -> st.SearchStrategy[dict]:
    """Plant parameters around the paper's, the inertia switch inside the first steps more often than not."""
    j = st.floats(0.05, 2.0)
    rate = st.floats(-3.0, 3.0) | st.just(0.0) | st.just(-0.0)
    return st.fixed_dictionaries(
        {
            "J_x0": j, "J_y0": j, "J_z0": j, "J_x1": j, "J_y1": j, "J_z1": j,
            "t_switch": st.floats(-0.5, 1.0) | st.just(40.0),
            "dist_amp": st.floats(0.0, 1.0) | st.just(0.0),
            "dist_freq": st.floats(0.0, 5.0) | st.just(0.0),
            "roll0": st.floats(-1.5, 1.5), "pitch0": st.floats(-1.2, 1.2) | st.just(0.0), "yaw0": st.floats(-3.0, 3.0),
            "p0": rate, "q0": rate, "r0": rate,
            "substeps": st.integers(1, 4),
            "pitch_limit": st.sampled_from([PITCH_LIMIT, 1.3, 1.5707963267948966 - 1e-9]),
        }
    )  # fmt: skip


def plant_values() -> st.SearchStrategy[dict]:
    """Every plant parameter from its specification, half the time with the draws around the paper's above."""
    return with_domain(fmu_parameters(PlantParams), plant_domain())


torque = st.tuples(*[st.floats(-3.0, 3.0) | st.just(0.0) | st.just(-0.0)] * 3)
plant_steps = st.lists(st.tuples(st.floats(1e-4, 0.3) | st.sampled_from([1e-3, 0.01]), torque), min_size=1, max_size=8)


def plant_outputs(core: QuadrotorCore, tau) -> list[float]:
    """The Python plant slave's outputs (publish + refresh_outputs) in declaration order."""
    return [*core.x, *core.inertia_now(), *core.theta_true_now(), *core.disturbance_now(), *core.g1_true(tau)]


def run_plant(nat: Native, values: dict, t0: float, steps) -> None:
    """Step the C plant and the Python core side by side: equal bits, or the same refusal."""
    nat.set(values)
    expected = python_error(lambda: QuadrotorCore(from_flat(PlantParams, values)).reset(t0))
    if expected is not None:
        with pytest.raises(CoreError) as got:
            nat.init(t0)
        assert str(got.value) == expected
        return
    core = QuadrotorCore(from_flat(PlantParams, values))
    core.reset(t0)
    nat.init(t0)
    nat.set({"tau_x": 0.0, "tau_y": 0.0, "tau_z": 0.0})
    nat.refresh()
    assert bits(nat.out()) == bits(plant_outputs(core, (0.0, 0.0, 0.0)))
    t = t0
    for h, tau in steps:
        nat.set(dict(zip(("tau_x", "tau_y", "tau_z"), tau, strict=True)))
        nat.refresh()
        assert bits(nat.out()) == bits(plant_outputs(core, tau)), "G1_true for the new torque"
        try:
            core.step(t, h, tau)
        except (ArithmeticError, ValueError) as exc:
            with pytest.raises(CoreError) as got:
                nat.step(t, h)
            assert str(got.value) == step_error_text(exc)
            return
        nat.step(t, h)
        nat.refresh()
        assert bits(nat.out()) == bits(plant_outputs(core, tau)), f"after the step from t = {t!r} over h = {h!r}"
        t += h


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=plant_values(), t0=st.floats(-1.0, 1.0) | st.just(0.0), steps=plant_steps)
def test_plant_matches_python(shim, values: dict, t0: float, steps) -> None:
    """QuadrotorPlant: states, truth outputs and G1_true equal the Python core's bits over random steps (or both refuse)."""
    run_plant(Native(shim, "QuadrotorPlant"), values, t0, steps)


def test_plant_refusals(shim) -> None:
    """The plant refuses what the Python core refuses, with the same text: parameters, pitch limit, non-finite state."""
    for bad in (
        {"J_x0": 0.0},
        {"J_z1": 0.0},
        {"pitch_limit": 0.0},
        {"pitch_limit": math.pi / 2},
        {"pitch0": PITCH_LIMIT},
        {"pitch0": -1.56},
        {"dist_amp": -1.0},
        {"dist_freq": -0.5},
        {"substeps": 0},
        {"J_y0": 0.0, "dist_amp": -1.0},
    ):
        values = {**PLANT_DEFAULTS, **bad}
        expected = python_error(lambda v=values: from_flat(PlantParams, v).validate())
        assert expected is not None, bad
        nat = Native(shim, "QuadrotorPlant")
        nat.set(values)
        with pytest.raises(CoreError) as got:
            nat.init(0.0)
        assert str(got.value) == expected, bad
    cases = [
        # pitch driven past the limit
        ({"pitch0": 1.5, "q0": 3.0}, 0.0, [(0.05, (0.0, 0.0, 0.0))] * 5),
        # a huge yaw torque at zero attitude: Inf times tan(0) = NaN, the state goes non-finite without a math error
        ({"roll0": 0.0, "pitch0": 0.0, "dist_amp": 0.0}, 0.0, [(0.01, (0.0, 0.0, 1e308))]),
        # a huge roll torque: sin of an infinite stage angle, Python's "math domain error"
        ({}, 0.0, [(0.01, (1e308, 0.0, 0.0))]),
        # the disturbance's argument w t overflows at the last stage
        ({"dist_freq": 1.7e308}, 0.5, [(1.0, (0.0, 0.0, 0.0))]),
    ]
    for extra, t0, steps in cases:
        values = {**PLANT_DEFAULTS, **extra}
        core = QuadrotorCore(from_flat(PlantParams, values))
        core.reset(t0)
        with pytest.raises((ArithmeticError, ValueError)):
            t = t0
            for h, tau in steps:
                core.step(t, h, tau)
                t += h
        run_plant(Native(shim, "QuadrotorPlant"), values, t0, steps)  # the same refusal, same text


def slave_class(model: str) -> type:
    """The Python FMU's slave class of a model, from the script the build writes from its registry entry."""
    from quadcosim.fmus.python import slave_script

    namespace: dict = {}
    exec(compile(slave_script(model), f"<{model} slave>", "exec"), namespace)  # noqa: S102 - the generated script itself
    return namespace[model]


def python_slave(cls: type, values: dict, t0: float = 0.0):
    """A Python FMU slave (pythonfmu's Fmi2Slave) with these parameters, in initialization mode."""
    slave = cls(instance_name="py", resources="/tmp", visible=False)
    for name, value in values.items():
        setattr(slave, name, value)
    slave.setup_experiment(t0, None, None)
    slave.enter_initialization_mode()
    return slave


def slave_init_error(slave) -> str:
    """The text of the Python slave's refused initialization, without its instance name."""
    with pytest.raises(Exception) as exc:  # noqa: B017 - FmiCallRefused, whatever the runtime raises
        slave.exit_initialization_mode()
    text = str(exc.value)
    assert text.startswith("py: "), text
    return text[4:]


def test_plant_slave_refusals(shim) -> None:
    """What the plant's slave refuses beyond the core: 1/J not finite, D(t0) overflowing, G1_true not finite."""
    QuadrotorPlant = slave_class("QuadrotorPlant")

    values = {**PLANT_DEFAULTS, "J_y1": 5e-324}
    nat = Native(shim, "QuadrotorPlant")
    nat.set(values)
    with pytest.raises(CoreError) as got:
        nat.init(0.0)
    assert got.value.rc == -1 and f"parameter out of range: {got.value}" == slave_init_error(python_slave(QuadrotorPlant, values))
    values = {**PLANT_DEFAULTS, "dist_freq": 1.7e308}  # D(t0) = sin(w t0) with w t0 = inf
    nat = Native(shim, "QuadrotorPlant")
    nat.set(values)
    with pytest.raises(CoreError) as got:
        nat.init(2.0)
    want = slave_init_error(python_slave(QuadrotorPlant, values, 2.0))
    assert got.value.rc == -2 and f"fmi2ExitInitializationMode: {got.value}" == want
    # G1_true of a huge torque: refresh_checked refuses it, keeps the last value, and names the time
    slave = python_slave(QuadrotorPlant, PLANT_DEFAULTS)
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, 0.01)
    nat = Native(shim, "QuadrotorPlant")
    nat.init(0.0)
    nat.step(0.0, 0.01)
    nat.refresh_checked(0.01)
    before = bits(nat.out())
    slave.set_real([0, 1, 2], [1.7e308, 1.7e308, 1.7e308])
    slave.get_real([18, 19, 20])
    nat.set({"tau_x": 1.7e308, "tau_y": 1.7e308, "tau_z": 1.7e308})
    with pytest.raises(CoreError) as got:
        nat.refresh_checked(0.01)
    assert slave._failed == f"py: {got.value}"
    assert bits(nat.out()) == before
    nat.refresh()  # the unchecked hook writes what it computes (the layer checks it)
    assert not math.isfinite(nat.v[nat.vr["G1_true_x"]])


def test_reference_slave_refusals(shim) -> None:
    """The reference's slave refuses parameters whose outputs would overflow, and a math error at initialization, in its
    words."""
    AttitudeReference = slave_class("AttitudeReference")

    defaults = {p.name: p.default for p in REF_SPECS}
    for values in (
        {**defaults, "amp_pitch": 1e300, "omega_pitch": 1e10},  # sine: |amp| w overflows
        {**defaults, "mode": 2, "amp_yaw": 1e308, "t_step": 0.001, "t_rise": 0.01},  # step: 1.875 |amp| / t_rise overflows
        {**defaults, "offset_roll": 1.7e308, "amp_roll": 1e308},  # |offset| + |amp| overflows
    ):
        nat = Native(shim, "AttitudeReference")
        nat.set(values)
        with pytest.raises(CoreError) as got:
            nat.init(0.0)
        want = slave_init_error(python_slave(AttitudeReference, values))
        assert got.value.rc == -1 and f"parameter out of range: {got.value}" == want, (values, want)
    values = {**defaults, "omega_roll": 1e110}  # sin(w t0) with w t0 = inf: Python's ValueError at initialization
    nat = Native(shim, "AttitudeReference")
    nat.set(values)
    with pytest.raises(CoreError) as got:
        nat.init(1e200)
    want = slave_init_error(python_slave(AttitudeReference, values, 1e200))
    assert (
        got.value.rc == -2
        and f"fmi2ExitInitializationMode: {got.value}" == want == "fmi2ExitInitializationMode: math domain error"
    )


# -- the controllers -----------------------------------------------------------------------------------


def controller_domain(model: str) -> st.SearchStrategy[dict]:
    """Parameters of a controller drawn jointly inside the validated ranges (theta_min < theta_hat0 < theta_max...)."""
    names = {p.name for p in CONTROLLERS[model].parameters()}

    def adaptive(gamma, axes):
        out = {"Gamma": gamma}
        for axis, (lo, span, frac) in zip("xyz", axes, strict=True):
            hi = lo + span
            out |= {f"theta_min_{axis}": lo, f"theta_max_{axis}": hi, f"theta_hat0_{axis}": min(lo + frac * span, hi)}
        return out

    parts = [st.just({})]
    if "k_Theta" in names:  # the backstepping law's gains
        parts.append(
            st.fixed_dictionaries({"k_Theta": st.floats(0.1, 20.0), "k_Omega": st.floats(0.1, 40.0),
                                   "cond_max": st.floats(1.0, 1e9) | st.sampled_from([1e8, 1.0, 30.0])})
        )  # fmt: skip
    if "k" in names:
        parts.append(st.fixed_dictionaries({"k": st.floats(1e-3, 1.0) | st.just(0.01), "x2_hold": st.integers(0, 1)}))
    if "Gamma" in names:
        axis = st.tuples(st.floats(-3.0, 2.0) | st.just(0.0), st.floats(0.01, 10.0), st.floats(0.0, 1.0))
        parts.append(st.builds(adaptive, st.floats(0.1, 100.0), st.tuples(axis, axis, axis)))
    if "omega0" in names:
        parts.append(st.fixed_dictionaries({"omega0": st.floats(0.5, 500.0) | st.just(100.0)}))
    if "b_rbf" in names:
        centre = st.floats(-2.0, 2.0) | st.sampled_from([0.0, -0.0, 0.5])  # shared centres: one zeta for several nodes
        parts.append(
            st.fixed_dictionaries(
                {"Gamma_w": st.floats(0.1, 50.0), "sigma_w": st.floats(0.0, 1.0) | st.just(0.0), "b_rbf": st.floats(0.3, 100.0),
                 **{f"c_tau_{j}": centre for j in range(1, 10)}, **{f"c_x2_{j}": centre for j in range(1, 10)}}
            )
        )  # fmt: skip

    def merge(*dicts):
        out = {}
        for d in dicts:
            out |= d
        return out

    return st.builds(merge, *parts)


def controller_values(model: str) -> st.SearchStrategy[dict]:
    """Every parameter of the controller from its specification, half the time with the joint draws above."""
    return with_domain(CONTROLLERS[model].parameters(), controller_domain(model))


INPUTS = ["roll", "pitch", "yaw", "p", "q", "r", "roll_ref", "pitch_ref", "yaw_ref", "roll_ref_dot", "pitch_ref_dot",
          "yaw_ref_dot", "roll_ref_ddot", "pitch_ref_ddot", "yaw_ref_ddot", "tau_applied_x", "tau_applied_y",
          "tau_applied_z"]  # fmt: skip
measurement = st.tuples(
    st.floats(-1.5, 1.5), st.floats(-1.4, 1.4) | st.just(0.0), st.floats(-3.0, 3.0),
    *[st.floats(-5.0, 5.0) | st.just(0.0)] * 3, *[st.floats(-1.0, 1.0)] * 3, *[st.floats(-2.0, 2.0)] * 3,
    *[st.floats(-5.0, 5.0)] * 3, *[st.floats(-3.0, 3.0) | st.just(0.0)] * 3,
)  # fmt: skip
ctrl_steps = st.lists(st.tuples(st.sampled_from([1e-3, 1e-3, 0.01]) | st.floats(1e-4, 0.05), measurement),
                      min_size=1, max_size=6)  # fmt: skip


def controller_outputs(ctrl) -> list[float]:
    """The Python controller slave's outputs (publish) in declaration order: the standard 12, then the law's own."""
    return [*ctrl.tau, *ctrl.e_theta, *ctrl.theta_used, *ctrl.lumped_hat, *getattr(ctrl, "diagnostics", ())]


def run_controller(nat: Native, model: str, values: dict, steps, retune_at: int = -1, retuned: dict | None = None) -> None:
    """Step the C controller and the Python one side by side: equal bits, or the same refusal."""
    kind = CONTROLLERS[model]
    nat.set(values)
    expected = python_error(lambda: kind.build(values))
    if expected is not None:
        with pytest.raises(CoreError) as got:
            nat.init(0.0)
        assert str(got.value) == expected
        return
    ctrl = kind.build(values)
    nat.init(0.0)
    assert bits(nat.out()) == bits(controller_outputs(ctrl))
    t = 0.0
    for k, (h, u) in enumerate(steps):
        u = (*u, *(0.0,) * (len(INPUTS) - len(u)))  # a case without the applied torque: zeros there
        nat.set({name: x for name, x in zip(INPUTS, u, strict=True) if name in nat.vr})  # a law's own inputs only
        if k == retune_at and retuned is not None:  # as the FMU does it: the inputs of the step set, then a retune
            nat.set(retuned)
            ctrl.catch_up(u[15:18])  # the controller slave's retune_core: the last step's update first
            expected = python_error(lambda: kind.retune(ctrl, {**values, **retuned}))
            if expected is not None:
                with pytest.raises(CoreError) as got:
                    nat.retune()
                assert str(got.value) == expected
                return
            nat.retune()
        try:
            ctrl.step(t, h, u[0:3], u[3:6], u[6:9], u[9:12], u[12:15], u[15:18])
        except (ArithmeticError, ValueError) as exc:
            with pytest.raises(CoreError) as got:
                nat.step(t, h)
            assert str(got.value) == step_error_text(exc)
            return
        nat.step(t, h)
        assert bits(nat.out()) == bits(controller_outputs(ctrl)), f"step {k} of {model}"
        t += h


@pytest.mark.parametrize("model", list(CONTROLLERS))
def test_controller_matches_python(shim, model: str) -> None:
    """Every controller: outputs after random steps (and a retune) equal the Python core's bits, or both refuse alike."""

    @settings(max_examples=150, deadline=None)
    @given(values=controller_values(model), steps=ctrl_steps, retune_at=st.integers(0, 5), retuned=controller_values(model))
    def check(values: dict, steps, retune_at: int, retuned: dict) -> None:
        tunable = {p.name for p in CONTROLLERS[model].parameters() if p.tunable}
        run_controller(Native(shim, model), model, values, steps, retune_at, {k: v for k, v in retuned.items() if k in tunable})

    check()


def test_controller_refusals(shim) -> None:
    """Singular algebraic loop, non-finite torque, overflowing RBF distance, bad parameters: the Python texts."""
    cases = [
        # theta_hat_x = -1: I + R diag(theta_hat) has a zero first column (det = 0.0)
        ("AdaptiveUSDEController", {"theta_min_x": -2.0, "theta_hat0_x": -1.0}, [(1e-3, (0.1,) * 15)]),
        ("AdaptiveController", {"theta_min_y": -3.0, "theta_hat0_y": -1.0}, [(1e-3, (0.0,) * 15)]),
        # cond_max = 1 is exceeded by any theta_hat != 0
        ("AdaptiveController", {"cond_max": 1.0}, [(1e-3, (0.1,) * 15)]),
        # body rates and reference rates that overflow v - G1_hat
        *[
            (m, {}, [(1e-3, (0.0,) * 3 + (1e308,) * 3 + (0.0,) * 3 + (-1e308,) * 3 + (0.0,) * 3)])
            for m in CONTROLLERS
            if m != "CascadePIDController"
        ],
        # the cascade's torque stays finite at such rates (limited set-point, no difference yet); the next step's rate
        # difference overflows its D term
        ("CascadePIDController", {}, [(1e-3, (0.0,) * 15), (1e-3, (0.0,) * 3 + (1e308,) * 3 + (0.0,) * 9)]),
        # a torque of 1e200 squared in the next step's basis function: Python's OverflowError
        ("RBFNNController", {}, [(1e-3, (0.0,) * 12 + (1e200, 0.0, 0.0)), (1e-3, (0.0,) * 15)]),
    ]
    for model, values, steps in cases:
        kind = CONTROLLERS[model]
        ctrl = kind.build(values)
        with pytest.raises((ArithmeticError, ValueError)):
            t = 0.0
            for h, u in steps:
                ctrl.step(t, h, u[0:3], u[3:6], u[6:9], u[9:12], u[12:15])
                t += h
        run_controller(Native(shim, model), model, values, steps)
    bad_values = [
        {"k_Theta": 0.0}, {"k_Omega": -1.0}, {"cond_max": 0.5}, {"k": 0.0}, {"Gamma": 0.0}, {"theta_min_y": 6.0},
        {"theta_hat0_z": 11.0}, {"theta_max_x": -1.0}, {"omega0": 0.0}, {"sigma_w": -0.1}, {"b_rbf": 0.0}, {"Gamma_w": 0.0},
        {"k": 0.0, "k_Theta": 0.0}, {"Gamma": 0.0, "k": -1.0}, {"omega0": 0.0, "cond_max": 0.0},
    ]  # fmt: skip
    for model, kind in CONTROLLERS.items():
        names = {p.name for p in kind.parameters()}
        for bad in bad_values:
            if not set(bad) <= names:
                continue
            expected = python_error(lambda b=bad, k=kind: k.build(b))
            assert expected is not None, (model, bad)
            nat = Native(shim, model)
            nat.set(bad)
            with pytest.raises(CoreError) as got:
                nat.init(0.0)
            assert str(got.value) == expected, (model, bad)
            # the same values as a retune (tunable ones only): ControllerKind.retune checks the gains first
            tunable = {p.name for p in kind.parameters() if p.tunable}
            if set(bad) <= tunable:
                ctrl, nat = kind.build({}), Native(shim, model)
                nat.init(0.0)
                expected = python_error(lambda b=bad, k=kind, c=ctrl: k.retune(c, b))
                nat.set(bad)
                with pytest.raises(CoreError) as got:
                    nat.retune()
                assert str(got.value) == expected, (model, bad, "retune")


# -- the sensor and the actuator ---------------------------------------------------------------------------------

SENSOR_SPECS, ACTUATOR_SPECS = fmu_parameters(SensorParams), fmu_parameters(ActuatorParams)


def sensor_domain() -> st.SearchStrategy[dict]:
    """Sensor parameters of the size a loop uses: each stage on or off per channel, a short delay, any seed."""
    out = {}
    for c in CHANNELS:
        out |= {
            f"noise_{c}": st.sampled_from([0.0, -0.0, 1e-3, 0.02]) | st.floats(0.0, 0.1),
            f"bias_{c}": st.sampled_from([0.0, -0.0, 1e-3]) | st.floats(-0.1, 0.1),
            f"bias_walk_{c}": st.sampled_from([0.0, 1e-3]) | st.floats(0.0, 0.5),
            f"quantum_{c}": st.sampled_from([0.0, 1e-4, 1e-3, 0.1]) | st.floats(0.0, 0.5),
            f"lowpass_{c}": st.sampled_from([0.0, 1e-3, 0.01]) | st.floats(0.0, 0.1),
        }
    return st.fixed_dictionaries({**out, "delay": st.integers(0, 12), "seed": st.integers(0, 2**31 - 1)})


def sensor_values() -> st.SearchStrategy[dict]:
    """Every sensor parameter from its specification, half the time with the draws of a loop's size above."""
    return with_domain(SENSOR_SPECS, sensor_domain())


def actuator_domain() -> st.SearchStrategy[dict]:
    """Actuator parameters of the size a loop uses: each stage on or off per axis, a short delay, the test excitation
    on or off per axis with a short period."""
    out = {}
    for a in "xyz":
        out |= {
            f"tau_max_{a}": st.sampled_from([0.0, -0.0, 0.5, 2.0]) | st.floats(0.0, 3.0),
            f"rate_max_{a}": st.sampled_from([0.0, 30.0, 500.0]) | st.floats(0.0, 1e3),
            f"lag_{a}": st.sampled_from([0.0, 1e-3, 0.02]) | st.floats(0.0, 0.1),
            f"excite_{a}": st.sampled_from([0.0, 0.0, 2e-3, 1.0]) | st.floats(0.0, 1.0),
        }
    excitation = {
        "excite_period": st.sampled_from([1000, 40, 7]) | st.integers(2, 2000),
        "excite_lines": st.sampled_from([32, 1, 3]) | st.integers(1, 64),
        "excite_top": st.sampled_from([500, 20, 3]) | st.integers(1, 1000),
    }
    return st.fixed_dictionaries({**out, "delay": st.integers(0, 12), **excitation})


def actuator_values() -> st.SearchStrategy[dict]:
    """Every actuator parameter from its specification, half the time with the draws of a loop's size above."""
    return with_domain(ACTUATOR_SPECS, actuator_domain())


sample = st.floats(-3.0, 3.0) | st.sampled_from([0.0, -0.0, 1e-300, 1.5e308, -1.7e308])
io_steps = st.lists(
    st.tuples(st.sampled_from([1e-3, 1e-3, 0.01]) | st.floats(1e-4, 0.05), st.tuples(*[sample] * 6)), min_size=1, max_size=16
)


def run_io_model(nat: Native, core_cls: type, params_cls: type, values: dict, steps, retune_at: int, retuned: dict) -> None:
    """Step the C sensor (actuator) and the Python core side by side: equal outputs after every step and a retune, or
    the same refusal with the same text."""
    nat.set(values)
    expected = python_error(lambda: core_cls(from_flat(params_cls, values)))
    if expected is not None:
        with pytest.raises(CoreError) as got:
            nat.init(0.0)
        assert str(got.value) == expected
        return
    core = core_cls(from_flat(params_cls, values))
    nat.init(0.0)
    assert bits(nat.out()) == bits(core.out)
    t = 0.0
    for k, (h, u) in enumerate(steps):
        u = list(u[: len(nat.inputs)])
        nat.set(dict(zip(nat.inputs, u, strict=True)))
        if k == retune_at:
            nat.set(retuned)
            expected = python_error(lambda: core.retune(from_flat(params_cls, {**values, **retuned})))
            if expected is not None:
                with pytest.raises(CoreError) as got:
                    nat.retune()
                assert str(got.value) == expected
                return
            nat.retune()
        try:
            want = core.step(t, h, u) if core_cls is SensorCore else core.step(h, u)
        except SensorError as exc:
            with pytest.raises(CoreError) as got:
                nat.step(t, h)
            assert str(got.value) == step_error_text(exc)
            return
        nat.step(t, h)
        assert bits(nat.out()) == bits(want), f"step {k}"
        t += h


def tunable_of(specs, retuned: dict) -> dict:
    names = {p.name for p in specs if p.tunable}
    return {k: v for k, v in retuned.items() if k in names}


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=sensor_values(), steps=io_steps, retune_at=st.integers(0, 20), retuned=sensor_values())
def test_sensor_matches_python(shim, values: dict, steps, retune_at: int, retuned: dict) -> None:
    """SensorModel: the measurement after every step (noise, bias, bias walk, quantisation, low-pass, delay, and a
    retune) has the Python core's bits, or both refuse the parameters or the step with the same text."""
    run_io_model(
        Native(shim, "SensorModel"), SensorCore, SensorParams, values, steps, retune_at, tunable_of(SENSOR_SPECS, retuned)
    )


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=actuator_values(), steps=io_steps, retune_at=st.integers(0, 20), retuned=actuator_values())
def test_actuator_matches_python(shim, values: dict, steps, retune_at: int, retuned: dict) -> None:
    """ActuatorModel: the applied torque after every step (excitation, delay, saturation, lag, rate limit, and a retune)
    has the Python core's bits, or both refuse the parameters with the same text."""
    run_io_model(
        Native(shim, "ActuatorModel"), ActuatorCore, ActuatorParams, values, steps, retune_at, tunable_of(ACTUATOR_SPECS, retuned)
    )


def test_sensor_noise_is_the_python_generators_draw(shim) -> None:
    """With noise on one channel only and nothing else, measurement k - x is noise times the Python generator's draw k
    of that channel's stream (the C SplitMix64, uniforms and Box-Muller, over 2000 samples and a large seed)."""
    seed = 2**31 - 1
    nat = Native(shim, "SensorModel")
    nat.set({"noise_q": 1.0, "seed": seed})
    nat.init(0.0)
    key = stream_key(seed, 4)
    for k in range(2000):
        nat.step(k * 1e-3, 1e-3)
        assert bits([nat.v[nat.vr["q_meas"]]]) == bits([0.0 + normal(key, k)]), k


def test_sensor_and_actuator_refusals(shim) -> None:
    """Parameters out of range (at initialization and as a retune) and a measurement that overflows: the Python texts."""
    for model, core_cls, params_cls, bad_values in (
        ("SensorModel", SensorCore, SensorParams, [
            {"noise_roll": -1.0}, {"bias_walk_r": -1e-3}, {"quantum_p": -0.5}, {"lowpass_yaw": -0.1}, {"delay": -1},
            {"delay": 1001}, {"seed": -2}, {"seed": 2**31}, {"noise_q": -1.0, "lowpass_r": -1.0},
        ]),
        ("ActuatorModel", ActuatorCore, ActuatorParams, [
            {"tau_max_x": -1.0}, {"rate_max_z": -2.0}, {"lag_y": -0.5}, {"delay": -3}, {"delay": 1001},
            {"lag_x": -1.0, "tau_max_z": -1.0}, {"excite_y": -1e-3}, {"excite_period": 1}, {"excite_lines": 65},
            {"excite_top": 501}, {"excite_period": 10, "excite_lines": 8},
        ]),
    ):  # fmt: skip
        specs = fmu_parameters(params_cls)
        for bad in bad_values:
            expected = python_error(lambda b=bad, c=core_cls, p=params_cls: c(from_flat(p, b)))
            assert expected is not None, bad
            nat = Native(shim, model)
            nat.set(bad)
            with pytest.raises(CoreError) as got:
                nat.init(0.0)
            assert str(got.value) == expected, bad
            retuned = tunable_of(specs, bad)
            if retuned == bad:
                core, nat = core_cls(params_cls()), Native(shim, model)
                nat.init(0.0)
                nat.set(bad)
                with pytest.raises(CoreError) as got:
                    nat.retune()
                assert str(got.value) == python_error(lambda b=bad, c=core, p=params_cls: c.retune(from_flat(p, b))), bad
    overflowing = [
        ({"bias_roll": 1e308}, [(1e-3, (0.1,) * 6), (1e-3, (1e308, 0.0, 0.0, 0.0, 0.0, 0.0))]),  # v = inf
        ({"quantum_p": 1e-300}, [(1e-3, (0.0, 0.0, 0.0, 1e10, 0.0, 0.0))]),  # v / quantum = inf
    ]
    for values, steps in overflowing:
        core = SensorCore(from_flat(SensorParams, values))
        with pytest.raises(SensorError):
            for k, (h, u) in enumerate(steps):
                core.step(k * h, h, list(u))
        run_io_model(Native(shim, "SensorModel"), SensorCore, SensorParams, values, steps, -1, {})


@pytest.mark.parametrize("model", MODELS)
def test_every_parameter_of_every_model_is_drawn(model: str) -> None:
    """The strategies of the bit-identity tests vary every parameter of the model's specification away from its
    default (a parameter added to a specification is compared at other values than its default from the start)."""
    from hypothesis import find

    from quadcosim.fmus.catalog import parameter_groups

    infos = [p for g in parameter_groups(model) for p in fmu_parameters(g)]
    if model == "QuadrotorPlant":
        strategy = plant_values()
    elif model == "AttitudeReference":
        strategy = ref_params()
    elif model == "SensorModel":
        strategy = sensor_values()
    elif model == "ActuatorModel":
        strategy = actuator_values()
    else:
        strategy = controller_values(model)
    # Only that such a draw exists matters: no shrinking (shrinking a dictionary of 30 draws took minutes per parameter).
    quick = settings(database=None, max_examples=2000, phases=[Phase.generate])
    for p in infos:
        find(strategy, lambda d, p=p: d[p.name] != p.default, settings=quick)


def test_core_is_plain_data(shim) -> None:
    """A core copied byte for byte (the FMI layers' FMU state) continues bit-identically, in another instance too."""
    for model in MODELS:
        a = Native(shim, model)
        a.init(0.0)
        for name in a.inputs:
            a.set({name: 0.1})
        t, h = 0.0, 1e-3
        for _ in range(5):
            a.step(t, h)
            t += h
        saved, v_saved = a.core.raw, list(a.v)
        a.step(t, h)
        after = bits(a.out())
        b = Native(shim, model)
        ctypes.memmove(b.core, saved, len(saved))
        for i, x in enumerate(v_saved):
            b.v[i] = x
        b.step(t, h)
        ctypes.memmove(a.core, saved, len(saved))
        a.step(t, h)
        assert bits(b.out()) == after == bits(a.out()), model


# -- closed loop ---------------------------------------------------------------------------------------

PLANT_OUT = ["roll", "pitch", "yaw", "p", "q", "r"]
REF_OUT = ["roll_ref", "pitch_ref", "yaw_ref", "roll_ref_dot", "pitch_ref_dot", "yaw_ref_dot", "roll_ref_ddot",
           "pitch_ref_ddot", "yaw_ref_ddot"]  # fmt: skip


def python_closed_loop(model: str, plant_values: dict, n: int, h: float) -> list[list[float]]:
    """The Python cores in Gauss-Seidel order (controller, plant, reference); one row per step, taken before the plant steps."""
    plant = QuadrotorCore(from_flat(PlantParams, plant_values))
    plant.reset(0.0)
    ref = ReferenceCore(ReferenceParams(), 0.0)
    ctrl = CONTROLLERS[model].build({})
    rows = []
    for k in range(n):
        t = k * h
        ang, vel, acc = ref.outputs()
        x = plant.x
        ctrl.step(t, h, x[0:3], x[3:6], ang, vel, acc)
        tau = ctrl.tau
        rows.append([*plant_outputs(plant, tau), *controller_outputs(ctrl), *ang, *vel, *acc])
        plant.step(t, h, tau)
        ref.t = t + h
    return rows


def native_closed_loop(shim, model: str, plant_values: dict, n: int, h: float) -> list[list[float]]:
    """The C models driven as `python_closed_loop` drives the Python cores, through the hooks."""
    plant, ref, ctrl = Native(shim, "QuadrotorPlant"), Native(shim, "AttitudeReference"), Native(shim, model)
    plant.set(plant_values)
    for m in (plant, ref, ctrl):
        m.init(0.0)
    pv, rv, cv = plant.vr, ref.vr, ctrl.vr
    rows = []
    for k in range(n):
        t = k * h
        for name in PLANT_OUT:
            ctrl.v[cv[name]] = plant.v[pv[name]]
        for name in REF_OUT:
            ctrl.v[cv[name]] = ref.v[rv[name]]
        ctrl.step(t, h)
        for a in "xyz":
            plant.v[pv[f"tau_{a}"]] = ctrl.v[cv[f"tau_{a}"]]
        plant.refresh()
        rows.append([*plant.out(), *ctrl.out(), *(ref.v[rv[name]] for name in REF_OUT)])
        plant.step(t, h)
        ref.step(t, h)
    return rows


@pytest.mark.parametrize("model", list(CONTROLLERS))
def test_closed_loop_matches_python(shim, model: str) -> None:
    """Each controller with the plant and the reference, 2000 steps of 1 ms through the inertia switch: every signal equal."""
    plant_values = {**PLANT_DEFAULTS, "t_switch": 1.0005}
    n, h = 2000, 1e-3
    want = python_closed_loop(model, plant_values, n, h)
    got = native_closed_loop(shim, model, plant_values, n, h)
    for k, (a, b) in enumerate(zip(want, got, strict=True)):
        assert bits(a) == bits(b), f"{model}: first difference at step {k} (t = {k * h:.3f} s)"
    assert all(math.isfinite(x) for x in want[-1]) and want[-1] != want[0]


# -- the generated variable table ----------------------------------------------------------------------


def test_variable_table_is_the_python_fmus(shim, fmu_dir: Path) -> None:
    """Each model's C table (codegen.vars_header) lists the Python FMU's variables in order, with its start values
    and units."""
    import xml.etree.ElementTree as ET

    from quadcosim.fmus.native import codegen as gen

    for model in MODELS:
        root = ET.fromstring(gen.read_model_description(fmu_dir / f"{model}.fmu"))
        svs = root.find("ModelVariables").findall("ScalarVariable")
        nat = Native(shim, model)
        assert nat.names == [sv.get("name") for sv in svs], model
        for i, sv in enumerate(svs):
            start = sv[0].get("start")
            if start is not None:
                assert bits([nat.v[i]]) == bits([float(start)]), (model, sv.get("name"))
        header = gen.vars_header(gen.read_model_description(fmu_dir / f"{model}.fmu"))
        if model == "QuadrotorPlant":  # an Integer parameter has no unit in FMI 2.0: the parameter spec's
            assert '{"substeps", QC_PARAMETER, QC_FIXED, QC_INTEGER, 1.0, 1, 1, 1.0, 1000.0, "1", 0},' in header
            assert (
                '{"pitch_limit", QC_PARAMETER, QC_FIXED, QC_REAL, 1.5533430342749532, 1, 1, 0.0, 1.5707963267948966, "rad", 0},'
                in header
            )


def test_variable_table_refuses_bad_descriptions(fmu_dir: Path) -> None:
    """The table's generator refuses out-of-order value references, names that are not C identifiers, and broken XML,
    naming them; `python -m quadcosim.fmus.native` writes every generated file of a model, or says why not."""
    from quadcosim.fmus.native import codegen as gen

    md = gen.read_model_description(fmu_dir / "AttitudeReference.fmu").decode()
    for bad, words in (
        (md.replace('valueReference="3"', 'valueReference="30"', 1), "valueReference '30', expected 3"),
        (md.replace('name="roll_ref"', 'name="roll-ref"', 1), "name is not a C identifier"),
        (md[:200], "does not parse"),
    ):
        with pytest.raises(gen.CodegenError, match=words):
            gen.vars_header(bad.encode())
    out = fmu_dir.parent / "generated"
    cli = [sys.executable, "-m", "quadcosim.fmus.native"]
    run = subprocess.run([*cli, str(fmu_dir / "ESOController.fmu"), str(out)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    assert "#define QC_N_VARS" in (out / "ESOController_vars.h").read_text()
    assert {p.name for p in out.iterdir()} == {
        "ESOController_vars.h", "ESOController.c", "qc_ctrl_eso.h", "qc_ctrl_eso.c", "qc_backstepping_gains.h", "qc_eso_params.h",
        "qc_torque_feed.h",
    }  # fmt: skip
    run = subprocess.run([*cli, "/nonexistent.fmu", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 1 and "cannot read modelDescription.xml" in run.stderr and "Traceback" not in run.stderr
