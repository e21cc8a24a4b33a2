"""The C cores of the three controllers that fly (native/src/core/qc_cascade_pid_law.c, qc_indi_law.c, qc_geometric_law.c, over
qc_attitude.c and qc_butterworth.c) equal their Python cores bit for bit, refusals and messages included, with every
parameter drawn from its specification."""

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

from fmu_src.control import attitude as att
from fmu_src.control.cascade_pid_law import (
    CascadeAttitudeGains,
    CascadePIDController,
    CascadeRateGains,
    TorqueAuthority,
    attitude_error,
)
from fmu_src.control.estimator import ControllerError
from fmu_src.control.geometric_law import GeometricController, GeometricGains
from fmu_src.control.indi_law import ActuatorFeedback, INDIController, INDIGains, NominalInertia
from fmu_src.control.paramspec import fmu_parameters
from quadcosim.fmus.native import CFLAGS, WARNINGS
from quadcosim.fmus.native.codegen import group_header

ROOT = Path(__file__).resolve().parent.parent
CORE = ROOT / "native" / "src" / "core"
SOURCES = ["qc_math", "qc_fmt", "qc_attitude", "qc_butterworth", "qc_cascade_pid_law", "qc_indi_law", "qc_geometric_law"]
# The warnings the firmware's static analysis asks of every core, beyond the builder's.
STRICT = ["-Wconversion", "-Wdouble-promotion", "-Wshadow", "-Wcast-qual", "-Wstrict-prototypes", "-Wmissing-prototypes"]
LAWS = {
    0: (CascadePIDController, (CascadeAttitudeGains, CascadeRateGains, TorqueAuthority), ("rate_sp", "integral")),
    1: (INDIController, (INDIGains, NominalInertia, ActuatorFeedback), ("alpha_f", "nu")),
    2: (GeometricController, (GeometricGains, NominalInertia), ("e_R", "e_Omega")),
}
MSG = 512


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> ctypes.CDLL:
    """The cores and the shim compiled with the builder's flags and the strict warnings, the parameter structs
    generated from the dataclasses (quadcosim/fmus/native/codegen.py)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is not on PATH: the native cores cannot be compiled")
    out = tmp_path_factory.mktemp("flying")
    for group in {g for _, groups, _ in LAWS.values() for g in groups}:
        name, text = group_header(group)
        (out / name).write_text(text)
    flags = [f for f in CFLAGS if f != "-fvisibility=hidden"]
    objects = []
    for name in SOURCES:
        obj = out / f"{name}.o"
        cmd = [gcc, *flags, *WARNINGS, *STRICT, f"-I{out}", f"-I{CORE}", f"-I{ROOT / 'native' / 'include'}", "-c"]
        run = subprocess.run([*cmd, str(CORE / f"{name}.c"), "-o", str(obj)], capture_output=True, text=True)
        assert run.returncode == 0 and not run.stderr, f"gcc {name}.c:\n{run.stderr}"
        objects.append(str(obj))
    shim = ROOT / "native" / "tests" / "qc_flying_shim.c"
    cmd = [gcc, *flags, *WARNINGS, f"-I{out}", f"-I{CORE}", f"-I{ROOT / 'native' / 'include'}", "-shared"]
    run = subprocess.run([*cmd, str(shim), *objects, "-o", str(out / "shim.so"), "-lm"], capture_output=True, text=True)
    assert run.returncode == 0 and not run.stderr, run.stderr
    so = ctypes.CDLL(str(out / "shim.so"))
    vp, dp, cp, ci, cd = ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_char_p, ctypes.c_int, ctypes.c_double
    so.shim_size.restype, so.shim_size.argtypes = ctypes.c_size_t, [ci]
    so.shim_cascade_setup.argtypes = [vp, ci, dp, dp, dp, cp]
    so.shim_indi_setup.argtypes = [vp, ci, dp, dp, dp, cp]
    so.shim_geometric_setup.argtypes = [vp, ci, dp, dp, cp]
    so.shim_step.argtypes = [ci, vp, cd, cd, dp, dp, cp]
    so.shim_check.argtypes = [ci, vp, cp]
    so.shim_kinematics.argtypes, so.shim_kinematics.restype = [dp, cd, dp], None
    return so


def bits(values) -> list[bytes]:
    return [struct.pack("<d", float(x)) for x in values]


def doubles(values) -> ctypes.Array:
    values = list(values)
    return (ctypes.c_double * len(values))(*values)


class CLaw:
    """One C core over the shim."""

    def __init__(self, so: ctypes.CDLL, law: int, groups: list) -> None:
        self.so, self.law = so, law
        self.core = ctypes.create_string_buffer(so.shim_size(law))
        self.msg = ctypes.create_string_buffer(MSG)
        self.setup(groups, retune=0)

    def setup(self, groups: list, retune: int) -> None:
        arrays = [doubles(float(getattr(g, f.name)) for f in fields(g)) for g in groups]
        fn = (self.so.shim_cascade_setup, self.so.shim_indi_setup, self.so.shim_geometric_setup)[self.law]
        self._check(fn(self.core, retune, *arrays, self.msg))

    def _check(self, rc: int) -> None:
        if rc != 0:
            raise ControllerError(self.msg.value.decode())

    def step(self, t: float, h: float, inputs: list[float]) -> list[float]:
        out = (ctypes.c_double * 12)()
        self._check(self.so.shim_step(self.law, self.core, t, h, doubles(inputs), out, self.msg))
        return list(out)


def python_outputs(ctrl, names: tuple[str, str]) -> list[float]:
    return [*ctrl.tau, *ctrl.e_theta, *getattr(ctrl, names[0]), *getattr(ctrl, names[1])]


def draw(group: type, rng: random.Random):
    """A group with every parameter drawn from its specification's range (defaults' scale where it is open)."""
    values = {}
    for p in fmu_parameters(group):
        if p.integer:
            values[p.name] = rng.randint(int(p.min), int(p.max))
            continue
        lo = p.min if p.min is not None else -abs(p.default) - 1.0
        hi = p.max if p.max is not None else 3.0 * abs(p.default) + 1.0
        values[p.name] = rng.uniform(lo, hi) if rng.random() < 0.8 else p.default
        if p.name.endswith("cutoff"):
            values[p.name] = rng.uniform(0.0 if p.name == "d_cutoff" else 0.5, 120.0)
        if p.min == 0.0 and values[p.name] <= 0.0 and "must be finite and > 0" in _validation(group, p.name):
            values[p.name] = p.default
    return group(**values)


def _validation(group: type, name: str) -> str:
    try:
        group(**{name: 0.0}).validate()
    except ValueError as exc:
        return str(exc)
    return ""


def inputs(rng: random.Random, k: int) -> list[float]:
    """Attitude, rates, reference and its derivatives, applied torque: random, and large now and then."""
    scale = 3.0 if k % 17 == 0 else 0.6
    return [rng.uniform(-scale, scale) for _ in range(18)]


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("seed", range(6))
def test_steps_equal_python_bit_for_bit(lib, law: int, seed: int) -> None:
    """300 steps of random inputs with parameters drawn from the specification (INDI fed back its own torque and the
    applied one), a retune in the middle and a change of step size: every output of every step (torque and
    diagnostics) is the Python core's, bit for bit."""
    rng = random.Random(1000 * law + seed)
    cls, groups, names = LAWS[law]
    values = [ActuatorFeedback(tau_source=seed % 2) if g is ActuatorFeedback else draw(g, rng) for g in groups]
    py, c = cls(*values), CLaw(lib, law, values)
    for k in range(300):
        if k == 150:
            values = [draw(g, rng) if g is not ActuatorFeedback else values[i] for i, g in enumerate(groups)]
            py.retune(*[v for v in values if not isinstance(v, ActuatorFeedback)])
            c.setup(values, retune=1)
        h = 0.001 if k < 200 else 0.0025
        x = inputs(rng, k)
        args = (tuple(x[0:3]), tuple(x[3:6]), tuple(x[6:9]), tuple(x[9:12]), tuple(x[12:15]), tuple(x[15:18]))
        try:
            py.step(k * 0.001, h, *args)
        except ControllerError as exc:
            with pytest.raises(ControllerError) as cexc:
                c.step(k * 0.001, h, x)
            assert str(cexc.value) == str(exc)
            return
        assert bits(c.step(k * 0.001, h, x)) == bits(python_outputs(py, names)), f"step {k}"


def test_kinematics_equal_python_bit_for_bit(lib) -> None:
    """The quaternion, the rotation matrix, the reference's body rate and acceleration and PX4's attitude error of
    2000 random attitudes (yaw weights across [0, 1]) are the Python ones, bit for bit."""
    rng = random.Random(7)
    out = (ctypes.c_double * 22)()
    for k in range(2000):
        x = [rng.uniform(-3.5, 3.5) for _ in range(15)]
        w = rng.choice([0.0, 1.0, rng.random()])
        lib.shim_kinematics(doubles(x), w, out)
        q, qd = att.quat_from_euler(*x[0:3]), att.quat_from_euler(*x[6:9])
        r = att.dcm(q)
        omega, domega = att.body_motion(tuple(x[6:9]), tuple(x[9:12]), tuple(x[12:15]))
        e = attitude_error(q, qd, r, att.dcm(qd), w)
        want = [*q, *(v for row in r for v in row), *omega, *domega, *e]
        assert bits(out) == bits(want), f"draw {k}"


@pytest.mark.parametrize(
    ("law", "kw", "text"),
    [
        (0, {"yaw_weight": 1.5}, "yaw_weight = 1.5: must be in [0, 1]"),
        (0, {"rate_d_yaw": -1.0}, "rate_d_yaw = -1.0 s2/rad: must be finite and >= 0"),
        (0, {"tau_max_y": math.nan}, "tau_max_y = nan N.m: must be finite and > 0"),
        (1, {"k_rate": -2.0}, "k_rate = -2.0 1/s: must be finite and >= 0"),
        (1, {"tau_source": 3}, "tau_source = 3: must be 0 (commanded torque) or 1 (applied torque)"),
        (2, {"J_hat_z": 0.0}, "J_hat_z = 0.0 kg.m2: must be finite and > 0"),
    ],
)
def test_refusals_are_pythons(lib, law: int, kw: dict, text: str) -> None:
    """A parameter out of range is refused by the C core with the Python ValueError's text."""
    _, groups, _ = LAWS[law]
    values = [g(**{k: v for k, v in kw.items() if k in {f.name for f in fields(g)}}) for g in groups]
    with pytest.raises(ValueError) as exc:
        for v in values:
            v.validate()
    assert str(exc.value) == text
    with pytest.raises(ControllerError) as cexc:
        CLaw(lib, law, values)
    assert str(cexc.value) == text


@pytest.mark.parametrize("law", [0, 1])
def test_nyquist_refusal_is_pythons(lib, law: int) -> None:
    """A filter cutoff at or above the Nyquist frequency is refused at the step with the Python message."""
    cls, groups, _ = LAWS[law]
    name = "d_cutoff" if law == 0 else "filt_cutoff"
    values = [g(**({name: 700.0} if name in {f.name for f in fields(g)} else {})) for g in groups]
    with pytest.raises(ControllerError) as exc:
        cls(*values).step(0.25, 0.001, *([(0.0, 0.0, 0.0)] * 6))
    with pytest.raises(ControllerError) as cexc:
        CLaw(lib, law, values).step(0.25, 0.001, [0.0] * 18)
    assert str(cexc.value) == str(exc.value)
    assert str(exc.value).startswith("t = 0.25 s: ")


@pytest.mark.parametrize("law", sorted(LAWS))
def test_check_accepts_a_stepped_core_and_refuses_a_nan(lib, law: int) -> None:
    """check() accepts a core after some steps and refuses one whose torque was overwritten with NaN, naming it."""
    _, groups, _ = LAWS[law]
    c = CLaw(lib, law, [g() for g in groups])
    for k in range(5):
        c.step(k * 0.001, 0.001, [0.1] * 18)
    assert lib.shim_check(law, c.core, c.msg) == 0
    tau = struct.pack("<3d", *c.step(0.005, 0.001, [0.1] * 18)[:3])
    raw = bytearray(c.core.raw)
    offset = bytes(raw).find(tau)
    assert offset >= 0
    raw[offset : offset + 8] = struct.pack("<d", math.nan)
    ctypes.memmove(c.core, bytes(raw), len(raw))
    assert lib.shim_check(law, c.core, c.msg) != 0
    assert c.msg.value.decode() == "tau[0] = nan is not finite"


@pytest.mark.parametrize("law", sorted(LAWS))
def test_a_refused_step_leaves_the_c_core_as_it_was(lib, law: int) -> None:
    """A step whose torque is not finite fails in C with the Python text and leaves every byte of the core as it was."""
    cls, groups, _ = LAWS[law]
    py, c = cls(*[g() for g in groups]), CLaw(lib, law, [g() for g in groups])
    x = [0.1, 0.2, 0.3, 0.1, 0.0, -0.1, *([0.0] * 12)]
    for k in range(5):
        py.step(k * 0.001, 0.001, *(tuple(x[i : i + 3]) for i in range(0, 18, 3)))
        c.step(k * 0.001, 0.001, x)
    before = bytes(c.core.raw)
    x[3] = 1e308
    with pytest.raises(ControllerError) as exc:
        py.step(0.005, 0.001, *(tuple(x[i : i + 3]) for i in range(0, 18, 3)))
    with pytest.raises(ControllerError) as cexc:
        c.step(0.005, 0.001, x)
    assert str(cexc.value) == str(exc.value)
    assert bytes(c.core.raw) == before
