"""The realistic loop's C cores (native/src/core: qc_multirotor, qc_mixer, qc_imu, qc_attitude_estimator, qc_rotation)
equal their Python cores bit for bit, with every parameter drawn from its specification, refusals and messages
included."""

from __future__ import annotations

import ctypes
import math
import random
import shutil
import struct
import subprocess
from dataclasses import fields
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fmu_src.control.paramspec import fmu_parameters
from plant_models import rotation
from plant_models.attitude_estimator import EstimatorCore, EstimatorError, EstimatorParams
from plant_models.imu import ImuCore, ImuError, ImuParams
from plant_models.mixer import MixerCore, MixerError, MixerParams, allocate
from plant_models.multirotor import MultirotorError, MultirotorParams, start
from plant_models.rotors import geometry
from quadcosim.fmus.native import CFLAGS, WARNINGS
from quadcosim.fmus.native.codegen import group_header
from tests.spec_strategies import spec_values

ROOT = Path(__file__).resolve().parent.parent
CORE = ROOT / "native" / "src" / "core"
SOURCES = ["qc_attitude_estimator", "qc_imu", "qc_mixer", "qc_multirotor", "qc_rotation", "qc_rotors", "qc_spec"]
SOURCES += ["qc_math", "qc_noise", "qc_fmt"]
MSG_LEN = 512
H = 1e-3
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="session")
def clib(tmp_path_factory) -> ctypes.CDLL:
    """The realistic loop's cores and their shim compiled with the builder's flags into one shared library (gcc)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is not on PATH: the native cores cannot be compiled")
    folder = tmp_path_factory.mktemp("realistic_core")
    for group in (MultirotorParams, MixerParams, ImuParams, EstimatorParams):  # the generated parameter structs
        name, text = group_header(group)
        (folder / name).write_text(text)
    out = folder / "qc_realistic.so"
    flags = [f for f in CFLAGS if f != "-fvisibility=hidden"]
    files = [str(CORE / f"{s}.c") for s in SOURCES] + [str(ROOT / "native" / "tests" / "qc_realistic_shim.c")]
    includes = [f"-I{folder}", f"-I{CORE}", f"-I{ROOT / 'native' / 'include'}"]
    cmd = [gcc, *flags, *WARNINGS, *includes, "-shared", *files, "-o", str(out), "-lm"]
    run = subprocess.run(cmd, capture_output=True, text=True)
    assert run.returncode == 0 and not run.stderr, run.stderr
    return ctypes.CDLL(str(out))


def bits(values) -> list[int]:
    """The IEEE bit patterns of doubles (tells -0.0 from 0.0)."""
    return [struct.unpack("<Q", struct.pack("<d", float(v)))[0] for v in values]


def doubles(values) -> ctypes.Array:
    return (ctypes.c_double * len(values))(*[float(v) for v in values])


def flat(params) -> list[float]:
    """A parameter dataclass as the doubles of its C struct (its fields in declaration order)."""
    return [float(getattr(params, f.name)) for f in fields(params)]


class Core:
    """One C core over the shim: init, step and outputs (the FMU's inputs and outputs in declaration order), with the
    message of a failure."""

    def __init__(self, lib: ctypes.CDLL, name: str) -> None:
        self.lib, self.name = lib, name
        self.mem = ctypes.create_string_buffer(getattr(lib, f"shim_{name}_size")())
        self.msg = ctypes.create_string_buffer(MSG_LEN)
        self.n_out = getattr(lib, f"shim_{name}_n_out")()

    def _rc(self, fn: str, *args) -> str | None:
        f = getattr(self.lib, f"shim_{self.name}_{fn}")
        cargs = [ctypes.c_double(a) if isinstance(a, float) else a for a in args]
        return None if f(self.mem, *cargs, self.msg) == 0 else self.msg.value.decode()

    def init(self, params, t0: float = 0.0) -> str | None:
        return self._rc("init", doubles(flat(params)), t0)

    def retune(self, params) -> str | None:
        return self._rc("retune", doubles(flat(params)))

    def step(self, t: float, h: float, u: list[float]) -> str | None:
        return self._rc("step", t, h, doubles(u), (ctypes.c_double * self.n_out)())

    def check(self) -> str | None:
        return self._rc("check")

    def outputs(self) -> list[float]:
        out = (ctypes.c_double * self.n_out)()
        getattr(self.lib, f"shim_{self.name}_outputs")(self.mem, out)
        return list(out)


def python_error(fn) -> str | None:
    """None when fn() succeeds, else the text of the ValueError or core error it raises."""
    try:
        fn()
    except (ValueError, ArithmeticError) as exc:
        return str(exc)
    return None


def valid(cls: type, values: dict):
    """The parameter dataclass of the drawn values, each value its validate() refuses (a zero inertia, w_min above
    w_max) put back to its default, the others kept."""
    values = dict(values)
    defaults = {f.name: f.default for f in fields(cls)}
    for _ in range(len(defaults)):
        try:
            cls(**values).validate()
        except ValueError as exc:
            values[str(exc).split(" = ", 1)[0]] = defaults[str(exc).split(" = ", 1)[0]]
            continue
        return cls(**values)
    raise AssertionError(f"{cls.__name__}: no valid parameters from {values}")


def estimator_state(lib: ctypes.CDLL, c: Core) -> list[float]:
    """The C estimator's quaternion and bias estimate (its state beyond the outputs)."""
    out = (ctypes.c_double * 7)()
    lib.shim_attitude_estimator_state(c.mem, out)
    return list(out)


# -- the portable rotation helpers -----------------------------------------------------------------------------------


def test_rotation_helpers_match(clib) -> None:
    """from_euler, to_euler, unwrap, wrap and the held-rate rotation give the Python doubles for 5000 random arguments
    (pitch through +-90 deg, yaw over several turns, rates up to 100 rad/s)."""
    rng = random.Random(7)
    dp = ctypes.POINTER(ctypes.c_double)
    clib.shim_rot_unwrap.restype = clib.shim_rot_wrap.restype = ctypes.c_double
    clib.shim_rot_unwrap.argtypes = [ctypes.c_double, ctypes.c_double]
    clib.shim_rot_wrap.argtypes = [ctypes.c_double]
    clib.shim_rot_rotate.argtypes = [dp, dp, ctypes.c_double]
    for _ in range(5000):
        e = [rng.uniform(-4, 4), rng.uniform(-1.6, 1.6), rng.uniform(-20, 20)]
        q = (ctypes.c_double * 4)()
        clib.shim_rot_from_euler(doubles(e), q)
        assert bits(q) == bits(rotation.from_euler(*e))
        out = (ctypes.c_double * 3)()
        clib.shim_rot_to_euler(q, out)
        assert bits(out) == bits(rotation.to_euler(tuple(q)))
        assert bits([clib.shim_rot_unwrap(e[0], e[2])]) == bits([rotation.unwrap(e[0], e[2])])
        assert bits([clib.shim_rot_wrap(e[2])]) == bits([rotation.wrap(e[2])])
        w = [rng.uniform(-100, 100) for _ in range(3)]
        want = rotation.rotated(tuple(q), *w, H)
        clib.shim_rot_rotate(q, doubles(w), H)
        assert bits(q) == bits(want)


def test_allocation_matches(clib) -> None:
    """mixer.allocate gives the C thrusts and saturation flag for 5000 demands across and beyond the limits, both
    configurations."""
    rng = random.Random(8)
    clib.shim_allocate.argtypes = (
        [ctypes.POINTER(ctypes.c_double)] * 2 + [ctypes.c_double] * 3 + [ctypes.POINTER(ctypes.c_double)]
    )
    for _ in range(5000):
        geo = [float(rng.randint(0, 1)), rng.uniform(0.1, 0.5), 1e-5 * rng.uniform(0.5, 2), 2e-7 * rng.uniform(0.5, 2)]
        tau = [rng.uniform(-6, 6), rng.uniform(-6, 6), rng.uniform(-1, 1)]
        thrust, f_min, f_max = rng.uniform(-5, 50), rng.choice([0.0, 0.2, -10.0]), rng.uniform(5, 12)
        f = (ctypes.c_double * 4)()
        changed = clib.shim_allocate(doubles(geo), doubles(tau), thrust, f_min, f_max, f)
        want, wchanged = allocate(geometry(int(geo[0]), *geo[1:]), tau, thrust, f_min, f_max)
        assert bits(f) == bits(want) and bool(changed) == wchanged


# -- the four cores, every parameter from its specification ----------------------------------------------------------


def run_both(c: Core, py, steps, h: float) -> None:
    """Step the C core and the Python core on the same inputs (FMU order) and compare every output bit for bit, or the
    failure's text; `steps` gives (t, u) pairs."""
    for t, u in steps:
        err_c = c.step(t, h, u)
        err_py = python_error(lambda t=t, u=u: py.advance(t, h, u))
        assert err_c == err_py
        if err_py is not None:
            return
        assert bits(c.outputs()) == bits(py.outputs_now()), f"t = {t}"
    assert c.check() is None


@SETTINGS
@given(values=spec_values(fmu_parameters(MultirotorParams)), seed=st.integers(0, 2**31 - 1))
def test_multirotor_matches_python(clib, values: dict, seed: int) -> None:
    """The plant's C core gives the Python outputs (attitude, rates, quaternion, rotor speeds, rotor thrust and torque,
    truth) bit for bit over 60 steps of random speed commands, crossing the inertia switch and the fault, or fails with
    the same message."""
    values = {**values, "t_switch": 0.0205, "t_fault": 0.0303} if seed % 2 else values
    p = valid(MultirotorParams, values)
    rng = random.Random(seed)
    c = Core(clib, "multirotor")
    assert c.init(p) is None
    py = start(p, 0.0)
    assert bits(c.outputs()) == bits(py.outputs_now())
    lo, hi = 1.2 * p.w_min - 50, 1.2 * p.w_max + 50
    run_both(c, py, [(k * H, [rng.uniform(lo, hi) for _ in range(4)]) for k in range(60)], H)


@SETTINGS
@given(values=spec_values(fmu_parameters(MixerParams)), seed=st.integers(0, 2**31 - 1))
def test_mixer_matches_python(clib, values: dict, seed: int) -> None:
    """The mixer's C core gives the Python speed commands, delivered torque and thrust and saturation flag bit for bit
    over 60 steps of random torque and thrust demands (saturating and not) and measured speeds."""
    p = valid(MixerParams, values)
    rng = random.Random(seed)
    c = Core(clib, "mixer")
    assert c.init(p) is None
    py = MixerCore(p)
    assert bits(c.outputs()) == bits(py.outputs_now())
    scale = p.k_f * p.w_max * p.w_max * p.arm
    steps = []
    for k in range(60):
        tau = [rng.uniform(-3, 3) * scale for _ in range(3)]
        steps.append((k * H, [*tau, rng.uniform(-1, 5) * p.mass * p.gravity, *(rng.uniform(p.w_min, p.w_max) for _ in range(4))]))
    run_both(c, py, steps, H)


@SETTINGS
@given(values=spec_values(fmu_parameters(ImuParams)), seed=st.integers(0, 2**31 - 1), h=st.sampled_from([1e-3, 2.5e-4, 0.01]))
def test_imu_matches_python(clib, values: dict, seed: int, h: float) -> None:
    """The IMU's C core gives the Python gyro, accelerometer and heading bit for bit over 60 steps of random rates and
    attitudes, every noise, bias, scale, misalignment, low-pass and sample-rate parameter drawn from its
    specification."""
    p = valid(ImuParams, values)
    rng = random.Random(seed)
    c = Core(clib, "imu")
    assert c.init(p) is None
    py = ImuCore(p)
    steps = []
    for k in range(60):
        q = rotation.from_euler(rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3))
        steps.append((k * h, [*(rng.uniform(-10, 10) for _ in range(3)), *q]))
    run_both(c, py, steps, h)


@SETTINGS
@given(values=spec_values(fmu_parameters(EstimatorParams)), seed=st.integers(0, 2**31 - 1))
def test_estimator_matches_python(clib, values: dict, seed: int) -> None:
    """The estimator's C core gives the Python outputs, estimate, bias and its quaternion bit for bit over 60 steps of
    random IMU samples (free fall included), in both modes, with a retune halfway."""
    p = valid(EstimatorParams, values)
    rng = random.Random(seed)
    c = Core(clib, "attitude_estimator")
    assert c.init(p) is None
    py = EstimatorCore(p)
    for k in range(60):
        if k == 30:
            p2 = EstimatorParams(**{**p.__dict__, "k_acc": rng.uniform(0, 5), "bias_max": rng.uniform(0, 1)})
            assert c.retune(p2) is None
            py.retune(p2)
        f = [0.0, 0.0, 0.0] if k == 7 else [rng.uniform(-12, 12) for _ in range(3)]
        u = [*(rng.uniform(-2, 2) for _ in range(3)), *f, rng.uniform(-3.2, 3.2), *(rng.uniform(-1, 1) for _ in range(3))]
        run_both(c, py, [(k * H, u)], H)
        assert bits(estimator_state(clib, c)) == bits([*py.q, *py.b])


# -- long runs and refusals ------------------------------------------------------------------------------------------


def test_loop_of_the_four_cores_matches_over_two_seconds(clib) -> None:
    """Plant, IMU (a MEMS preset with noise and biases), estimator and mixer wired as the realistic loop (a fixed
    torque profile in place of the controller) give the same bits in C and Python over 2000 steps at 1 kHz."""
    from plant_models.vehicles import IMUS

    params = {
        "multirotor": MultirotorParams(t_switch=0.5, t_fault=1.0, eta_2=0.7, J_r=5e-5),
        "mixer": MixerParams(),
        "imu": ImuParams(**IMUS["icm42688p"].values, gyro_bias_x=0.01, gyro_bandwidth=80.0, seed=4),
        "attitude_estimator": EstimatorParams(),
    }
    cores = {n: Core(clib, n) for n in params}
    for name, p in params.items():
        assert cores[name].init(p) is None
    py = {
        "multirotor": start(params["multirotor"], 0.0),
        "mixer": MixerCore(params["mixer"]),
        "imu": ImuCore(params["imu"]),
        "attitude_estimator": EstimatorCore(params["attitude_estimator"]),
    }

    def both(name: str, t: float, u: list[float]) -> list[float]:
        assert cores[name].step(t, H, u) is None
        return py[name].advance(t, H, u)

    for k in range(2000):
        t = k * H
        plant = py["multirotor"].outputs_now()  # roll, pitch, yaw, p, q, r, quaternion, w_1..4, ...
        m = both("imu", t, plant[3:10])
        o = both("attitude_estimator", t, [*m, *plant[0:3]])
        tau = [0.5 * math.sin(3 * t) - 0.3 * o[0], 0.4 * math.cos(2 * t) - 0.3 * o[1], 0.05 - 0.1 * o[5]]
        cmd = both("mixer", t, [*tau, 0.0, *plant[10:14]])
        both("multirotor", t, cmd[0:4])
    for name, c in cores.items():
        assert bits(c.outputs()) == bits(py[name].outputs_now()), name


PARAM_CASES = [
    (cls, f.name, bad)
    for cls in (MultirotorParams, MixerParams, ImuParams, EstimatorParams)
    for f in fields(cls)
    for bad in ((-(10**7), 10**7, 3) if f.metadata["integer"] else (math.inf, -1.0e7, 1.0e7, 0.5))
]
CORES = {MultirotorParams: "multirotor", MixerParams: "mixer", ImuParams: "imu", EstimatorParams: "attitude_estimator"}


@pytest.mark.parametrize(("cls", "name", "bad"), PARAM_CASES, ids=[f"{c.__name__}.{n}={b}" for c, n, b in PARAM_CASES])
def test_parameter_refusals_have_the_python_text(clib, cls: type, name: str, bad: float) -> None:
    """Every parameter set to Inf, far below, far above or to 0.5 (an Integer one: far below, far above, 3) is refused
    by the C core's init with the text the Python core's start raises, or accepted by both."""
    params = cls(**{name: bad})
    make = {MultirotorParams: lambda: start(params, 0.0), MixerParams: lambda: MixerCore(params)}
    make |= {ImuParams: lambda: ImuCore(params), EstimatorParams: lambda: EstimatorCore(params)}
    assert Core(clib, CORES[cls]).init(params) == python_error(make[cls])


def test_step_refusals_have_the_python_text(clib) -> None:
    """A non-finite speed command, torque command, measured speed or IMU sample is refused with the Python text."""
    cases = [
        ("multirotor", start(MultirotorParams(), 0.0), MultirotorParams(), [700.0, math.nan, 700.0, 700.0]),
        ("mixer", MixerCore(MixerParams()), MixerParams(), [0.0, math.inf, 0.0, 0.0, 700.0, 700.0, 700.0, 700.0]),
        ("mixer", MixerCore(MixerParams()), MixerParams(), [0.0, 0.0, 0.0, math.nan, 700.0, 700.0, -math.inf, 700.0]),
        ("attitude_estimator", EstimatorCore(EstimatorParams()), EstimatorParams(), [0.0] * 5 + [-9.8, math.nan, 0, 0, 0]),
    ]
    for name, py, params, u in cases:
        c = Core(clib, name)
        assert c.init(params) is None
        want = python_error(lambda py=py, u=u: py.advance(0.25, H, u))
        assert want is not None and c.step(0.25, H, u) == want
    for err in (MultirotorError, MixerError, EstimatorError, ImuError):
        assert issubclass(err, ArithmeticError)


def test_restored_c_core_replays(clib) -> None:
    """A C core copied out after 500 steps and copied into a fresh one continues with the same bits (the FMU state is
    the core's bytes), and a tampered copy is refused by its check."""
    ip = ImuParams(gyro_noise=1e-3, gyro_bias_instability=1e-3, gyro_random_walk=1e-4, rate=400.0, seed=3)
    a, b = Core(clib, "imu"), Core(clib, "imu")
    assert a.init(ip) is None
    u = [0.1, 0.0, -0.1, *rotation.from_euler(0.1, 0.2, 0.3)]
    for k in range(500):
        a.step(k * H, H, u)
    ctypes.memmove(b.mem, a.mem, len(a.mem))
    for k in range(500, 800):
        a.step(k * H, H, u)
        b.step(k * H, H, u)
        assert bits(a.outputs()) == bits(b.outputs())
    b.mem[len(b.mem) - 8 : len(b.mem)] = struct.pack("<d", math.nan)
    assert b.check() is not None
