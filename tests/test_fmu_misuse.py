"""Python FMUs under misuse by their host: every wrong call is refused with a clear log and the instance survives it."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException

from fmu_src.control.controllers import CONTROLLERS as REGISTERED
from quadcosim.fmus.catalog import MODELS

from .fmi_helpers import Driven, named_times

pytestmark = pytest.mark.integration
ROOT = Path(__file__).resolve().parent.parent
H = 1e-3
DISCARD, FATAL = 2, 4
CONTROLLERS = [m for m in MODELS if m.endswith("Controller")]
# The laws without an estimator (the controllers that fly) take the attitude as a quaternion of its sines and cosines:
# any finite angle gives a finite torque, so only a rate overflows them.
LAWS_ON_SO3 = tuple(m for m, k in REGISTERED.items() if k.make is None)


def _outputs(d: Driven) -> list[str]:
    return [v.name for v in d.md.modelVariables if v.causality == "output"]


def _state_vars(d: Driven) -> list[str]:
    return [v.name for v in d.md.modelVariables if v.type == "Real"]


def _refused(call, status: int) -> None:
    """`call()` fails with this FMI status (FMPy raises for every status above fmi2Warning)."""
    with pytest.raises(FMICallException) as err:
        call()
    assert err.value.status == status, err.value


def _errors(d: Driven, since: int = 0) -> list[str]:
    return named_times([m[2:] for m in d.messages[since:] if m.startswith("3:")])


def _warm(model: str, fmu_dir: Path, name: str, steps: int = 3) -> Driven:
    d = Driven(fmu_dir / f"{model}.fmu", name)
    for _ in range(steps):
        d.step(H)
    return d


def _same_run_on(d: Driven, twin: Driven, steps: int = 3) -> None:
    """`d` (which was refused something) and `twin` (which was not) step on to the same values, bit for bit."""
    names = _state_vars(d)
    assert d.get(*names) == twin.get(*names)
    for _ in range(steps):
        d.step(H)
        twin.step(H)
    assert d.get(*names) == twin.get(*names)


@pytest.mark.parametrize("h", [0.0, -H, math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("model", list(MODELS))
def test_step_size_not_finite_and_positive_is_refused_and_changes_nothing(fmu_dir, model, h):
    """doStep with h = 0, < 0, NaN or Inf returns Discard with the step-size message; time and state stay as they were."""
    d, twin = _warm(model, fmu_dir, "inst"), _warm(model, fmu_dir, "twin")
    try:
        n = len(d.messages)
        _refused(lambda: d.slave.doStep(d.t, h), DISCARD)
        assert _errors(d, n) == [f"inst: fmi2DoStep at t = 0.003 s: step size h = {h!r} s must be finite and > 0; step refused"]
        _same_run_on(d, twin)
    finally:
        d.free()
        twin.free()


@pytest.mark.parametrize("model", list(MODELS))
def test_communication_point_other_than_the_current_time_is_refused(fmu_dir, model):
    """doStep(5.0) at t = 0.003 and then doStep(0.0) are both refused naming both times; the run then goes on unchanged."""
    d, twin = _warm(model, fmu_dir, "inst"), _warm(model, fmu_dir, "twin")
    try:
        n = len(d.messages)
        _refused(lambda: d.slave.doStep(5.0, H), DISCARD)
        _refused(lambda: d.slave.doStep(0.0, H), DISCARD)
        now = H + H + H  # the instance's time: the sum of its steps
        assert _errors(d, n) == [
            f"inst: fmi2DoStep: communication point t = {t!r} s is not the current time {now!r} s of the instance; step refused"
            for t in (5.0, 0.0)
        ]
        _same_run_on(d, twin)
    finally:
        d.free()
        twin.free()


def test_communication_point_within_the_tolerance_is_accepted(fmu_dir):
    """A master's t0 + k h differs from the instance's sum of steps by rounding: |t - time| <= 1e-9 max(1, |time|) passes."""
    d = Driven(fmu_dir / "QuadrotorPlant.fmu", start=100.0)
    try:
        d.slave.doStep(100.0 + 0.9e-7, H)  # the tolerance at t = 100 s is 1e-7 s
        now = 100.0 + 0.9e-7 + H
        d.slave.doStep(now - 0.9e-7, H)
        now = now - 0.9e-7 + H
        _refused(lambda: d.slave.doStep(now + 1.1e-7, H), DISCARD)
        _refused(lambda: d.slave.doStep(now - 1.1e-7, H), DISCARD)
        assert _errors(d) == [
            f"inst: fmi2DoStep: communication point t = {t!r} s is not the current time {now!r} s of the instance; step refused"
            for t in (now + 1.1e-7, now - 1.1e-7)
        ]
    finally:
        d.free()


def test_fresh_plant_stepped_from_45_s_is_refused_not_run_with_the_switched_inertia(fmu_dir):
    """A plant set up at t = 0 refuses doStep(45 s); one set up at 45 s runs there with the inertia after the switch."""
    d = Driven(fmu_dir / "QuadrotorPlant.fmu")
    late = Driven(fmu_dir / "QuadrotorPlant.fmu", start=45.0)
    try:
        _refused(lambda: d.slave.doStep(45.0, H), DISCARD)
        assert _errors(d) == [
            "inst: fmi2DoStep: communication point t = 45.0 s is not the current time 0.0 s of the instance; step refused"
        ]
        assert d.get("J_x", "J_y", "J_z") == [0.16, 0.16, 0.32]
        late.step(H)
        assert late.get("J_x", "J_y", "J_z") == [0.5, 0.8, 0.6]
    finally:
        d.free()
        late.free()


@pytest.mark.parametrize("model", list(MODELS))
def test_do_step_before_initialization_is_refused(fmu_dir, model):
    """doStep before fmi2ExitInitializationMode (after fmi2Reset, and in initialization mode) returns Discard with its message."""
    d = _warm(model, fmu_dir, "inst")
    try:
        d.slave.reset()  # back to the instantiated state (pythonfmu makes a fresh slave object)
        n = len(d.messages)
        _refused(lambda: d.slave.doStep(0.0, H), DISCARD)
        d.slave.setupExperiment(startTime=0.0)
        d.slave.enterInitializationMode()
        _refused(lambda: d.slave.doStep(0.0, H), DISCARD)
        assert _errors(d, n) == ["inst: fmi2DoStep called before initialization (fmi2ExitInitializationMode); step refused"] * 2
        d.slave.exitInitializationMode()
        d.t = 0.0
        d.step(H)  # initialized now: the instance steps
        assert _errors(d, n) == ["inst: fmi2DoStep called before initialization (fmi2ExitInitializationMode); step refused"] * 2
    finally:
        d.free()


@pytest.mark.parametrize("model", list(MODELS))
def test_do_step_after_terminate_is_refused(fmu_dir, model):
    """doStep after fmi2Terminate returns Discard with its message; the outputs stay readable and unchanged."""
    d = _warm(model, fmu_dir, "inst")
    try:
        before = d.get(*_outputs(d))
        d.slave.terminate()
        _refused(lambda: d.slave.doStep(d.t, H), DISCARD)
        assert _errors(d) == ["inst: fmi2DoStep called after fmi2Terminate; step refused"]
        assert d.get(*_outputs(d)) == before
    finally:
        d.slave.freeInstance()


@pytest.mark.parametrize(
    "model,name",
    [("QuadrotorPlant", "tau_x"), ("QuadrotorPlant", "tau_z")]
    + [(m, a) for m in CONTROLLERS for a in ("roll", "p") if a == "p" or m not in LAWS_ON_SO3],
)
def test_input_that_overflows_the_core_fails_the_step_with_discard(fmu_dir, model, name):
    """1e308 at an input fails the step with Discard (not Fatal) and a message naming the time; outputs keep their last values."""
    d = _warm(model, fmu_dir, "inst")
    try:
        outs = _outputs(d)
        before = d.get(*outs)
        d.set(name, 1e308)
        n = len(d.messages)
        _refused(lambda: d.step(H), DISCARD)
        errors = _errors(d, n)
        assert len(errors) == 1 and errors[0].startswith("inst: t = 0.003 s: "), errors
        after = d.get(*outs)
        assert all(math.isfinite(v) for v in after)
        lazy = {"G1_true_x", "G1_true_y", "G1_true_z"}  # recomputed for the torque set: not a step output
        assert [v for o, v in zip(outs, after, strict=True) if o not in lazy] == [
            v for o, v in zip(outs, before, strict=True) if o not in lazy
        ]
        _refused(lambda: d.step(H), DISCARD)  # the instance stays stopped
        assert _errors(d)[-1] == f"{errors[0]} (instance stopped at t = 0.003 s)"
    finally:
        d.free()


def test_plant_overflowing_intermediate_is_named(fmu_dir):
    """The plant's 'math domain error' from 1e308 N.m names the exception, the step and the largest input."""
    d = _warm("QuadrotorPlant", fmu_dir, "inst")
    try:
        d.set("tau_y", -1e308)
        _refused(lambda: d.step(H), DISCARD)
        assert _errors(d)[-1] == (
            "inst: t = 0.003 s: the step of h = 0.001 s failed: ValueError: math domain error "
            "(an intermediate result became non-finite; largest input |tau_y| = 1e+308)"
        )
    finally:
        d.free()


def test_g1_true_that_overflows_is_not_returned(fmu_dir):
    """G1_true for a torque of 1e308 N.m overflows: the read keeps the last finite value, logs it, and the next step fails."""
    d = _warm("QuadrotorPlant", fmu_dir, "inst")
    try:
        g1 = ["G1_true_x", "G1_true_y", "G1_true_z"]
        before = d.get(*g1)
        for axis in ("tau_x", "tau_y", "tau_z"):
            d.set(axis, 1.7e308)
        assert d.get(*g1) == before
        errors = _errors(d)
        assert len(errors) == 1 and errors[0].startswith("inst: t = 0.003 s: G1_true = (") and "is not finite" in errors[0]
        _refused(lambda: d.step(H), DISCARD)
        assert _errors(d)[-1] == f"{errors[0]} (instance stopped at t = 0.003 s)"
    finally:
        d.free()


def test_controller_step_size_zero_names_the_step_size(fmu_dir):
    """A controller stepped with h = 0 says the step size is wrong (it used to fail with 'float division by zero')."""
    d = _warm("AdaptiveUSDEController", fmu_dir, "ctrl")
    try:
        _refused(lambda: d.slave.doStep(d.t, 0.0), DISCARD)
        assert _errors(d) == ["ctrl: fmi2DoStep at t = 0.003 s: step size h = 0.0 s must be finite and > 0; step refused"]
        assert not any("division" in m for m in d.messages)
    finally:
        d.free()


CALLS = {
    "fmi2GetReal": lambda s, vr: s.getReal([vr]),
    "fmi2SetReal": lambda s, vr: s.setReal([vr], [1.0]),
    "fmi2GetInteger": lambda s, vr: s.getInteger([vr]),
    "fmi2SetInteger": lambda s, vr: s.setInteger([vr], [1]),
    "fmi2GetBoolean": lambda s, vr: s.getBoolean([vr]),
    "fmi2SetBoolean": lambda s, vr: s.setBoolean([vr], [True]),
    "fmi2GetString": lambda s, vr: s.getString([vr]),
    "fmi2SetString": lambda s, vr: s.setString([vr], ["x"]),
}


@pytest.mark.parametrize("vr", [9999, 0xFFFFFFFF])
@pytest.mark.parametrize("fname", list(CALLS))
@pytest.mark.parametrize("model", ["QuadrotorPlant", "AdaptiveUSDEController", "AttitudeReference"])
def test_unknown_value_reference_is_named_and_repeating_it_is_safe(fmu_dir, model, fname, vr):
    """An unknown value reference gets fmi2Fatal (pythonfmu's only failure status there) and its log; repeating it is safe."""
    d, twin = _warm(model, fmu_dir, "inst"), _warm(model, fmu_dir, "twin")
    try:
        n_vars = len(d.md.modelVariables)
        for repeat in range(3):
            n = len(d.messages)
            _refused(lambda: CALLS[fname](d.slave, vr), FATAL)
            assert _errors(d, n) == [f"inst: {fname}: unknown value reference {vr} (this FMU has 0..{n_vars - 1})"], repeat
        _same_run_on(d, twin)  # the instance was left as it was
    finally:
        d.free()
        twin.free()


@pytest.mark.parametrize(
    "fname,call,message",
    [
        (
            "fmi2SetReal",
            lambda d: d.slave.setReal([d.vr["roll"]], [0.1]),
            "fmi2SetReal: value reference {roll} is the output roll: only inputs and parameters can be set",
        ),
        (
            "fmi2SetReal",
            lambda d: d.slave.setReal([d.vr["substeps"]], [2.0]),
            "fmi2SetReal: value reference {substeps} is substeps, an Integer variable, not Real",
        ),
        (
            "fmi2GetInteger",
            lambda d: d.slave.getInteger([d.vr["tau_x"]]),
            "fmi2GetInteger: value reference {tau_x} is tau_x, a Real variable, not Integer",
        ),
        (
            "fmi2SetInteger",
            lambda d: d.slave.setInteger([d.vr["J_x0"]], [1]),
            "fmi2SetInteger: value reference {J_x0} is J_x0, a Real variable, not Integer",
        ),
    ],
)
def test_wrong_variable_kind_is_refused(fmu_dir, fname, call, message):
    """Setting an output, or a variable through the call of another type, is refused with a message naming the variable."""
    d, twin = _warm("QuadrotorPlant", fmu_dir, "inst"), _warm("QuadrotorPlant", fmu_dir, "twin")
    try:
        _refused(lambda: call(d), FATAL)
        assert _errors(d) == ["inst: " + message.format(**d.vr)]
        _same_run_on(d, twin)
    finally:
        d.free()
        twin.free()


def test_state_of_another_model_is_refused(fmu_dir):
    """A plant's FMU state restored into a controller is refused naming both models; the controller runs on unchanged."""
    plant = _warm("QuadrotorPlant", fmu_dir, "plant")
    ctrl, twin = _warm("AdaptiveUSDEController", fmu_dir, "ctrl"), _warm("AdaptiveUSDEController", fmu_dir, "twin")
    try:
        state = plant.slave.getFMUstate()
        _refused(lambda: ctrl.slave.setFMUstate(state), FATAL)
        assert _errors(ctrl) == [
            "ctrl: fmi2SetFMUstate: the state was saved by a QuadrotorPlant instance, not AdaptiveUSDEController"
        ]
        blob = plant.slave.serializeFMUstate(state)
        _refused(lambda: ctrl.slave.setFMUstate(ctrl.slave.deSerializeFMUstate(blob)), FATAL)
        assert _errors(ctrl)[-1] == _errors(ctrl)[0]
        _same_run_on(ctrl, twin)
    finally:
        plant.free()
        ctrl.free()
        twin.free()


@pytest.mark.parametrize(
    "blob,reason",
    [
        (b"\xff not json", "10 bytes that are not a serialized FMU state of QuadrotorPlant (no state header)"),
        (b'{"model": "QuadrotorPlant"}', "27 bytes of plain JSON: a state of an earlier version of the FMU"),
    ],
)
def test_unreadable_serialized_state_is_refused(fmu_dir, blob, reason):
    """Bytes that are no serialized state of ours are refused by fmi2DeSerializeFMUstate (fmi2Fatal, the reason in the
    log); the instance runs on unchanged."""
    d, twin = _warm("QuadrotorPlant", fmu_dir, "inst"), _warm("QuadrotorPlant", fmu_dir, "twin")
    try:
        _refused(lambda: d.slave.deSerializeFMUstate(blob), FATAL)
        assert f"fmi2DeSerializeFMUstate: {reason}" in d.messages[-1] and d.messages[-1].startswith("4:")
        _same_run_on(d, twin)
    finally:
        d.free()
        twin.free()


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda s: s.exitInitializationMode(), "fmi2ExitInitializationMode called a second time; call refused"),
        (lambda s: s.enterInitializationMode(), "fmi2EnterInitializationMode called after initialization; call refused"),
        (lambda s: s.setupExperiment(startTime=0.0), "fmi2SetupExperiment called after initialization; call refused"),
    ],
)
def test_calls_out_of_sequence_are_refused(fmu_dir, call, message):
    """Initialization calls after initialization (which used to reset the plant or its time silently) are refused."""
    d, twin = _warm("QuadrotorPlant", fmu_dir, "inst"), _warm("QuadrotorPlant", fmu_dir, "twin")
    try:
        _refused(lambda: call(d.slave), FATAL)
        assert _errors(d) == [f"inst: {message}"]
        _same_run_on(d, twin)
    finally:
        d.free()
        twin.free()


@pytest.mark.parametrize("start", [math.nan, math.inf])
def test_non_finite_start_time_is_refused(fmu_dir, start):
    """fmi2SetupExperiment with a start time that is not finite is refused (every later step would be refused)."""
    log: list[str] = []
    _refused(lambda: Driven(fmu_dir / "QuadrotorPlant.fmu", start=start, log=log), FATAL)
    assert named_times([m[2:] for m in log if m.startswith("3:")]) == [
        f"inst: fmi2SetupExperiment: start time {start!r} s must be finite; call refused"
    ]


LIMIT = "8.99e+307"  # half the largest double: the reference's outputs are kept below it


@pytest.mark.parametrize(
    "model,params,message",
    [
        (
            "AttitudeReference",
            {"amp_roll": 1e300, "omega_roll": 1e5},
            "parameter out of range: amp_roll = 1e+300 rad, omega_roll = 100000.0 rad/s: the reference rate |amp| omega "
            f"and acceleration |amp| omega^2 must stay below {LIMIT}",
        ),
        (
            "AttitudeReference",
            {"mode": 2, "t_rise": 1e-160},
            "parameter out of range: amp_roll = 0.2 rad, t_rise = 1e-160 s: the smoothed step's rate 1.875 |amp| / t_rise "
            f"and acceleration 5.774 |amp| / t_rise^2 must stay below {LIMIT} (and t_rise^2 > 0)",
        ),
        (
            "AttitudeReference",
            {"offset_pitch": -1e308},
            f"parameter out of range: offset_pitch = -1e+308 rad, amp_pitch = 0.2 rad: the reference angle |offset| + |amp| "
            f"must stay below {LIMIT} rad",
        ),
        (
            "QuadrotorPlant",
            {"J_y1": 1e-320},
            "parameter out of range: J_y1 = 1e-320 kg.m2: 1/J_y1 is not finite (the theta_true output)",
        ),
    ],
)
def test_parameters_that_make_an_output_overflow_fail_initialization(fmu_dir, model, params, message):
    """Parameters in range whose outputs would overflow (amp omega^2, amp / t_rise^2, 1/J) are refused at initialization."""
    log: list[str] = []
    _refused(lambda: Driven(fmu_dir / f"{model}.fmu", params=params, log=log), FATAL)
    assert named_times([m[2:] for m in log if m.startswith("3:")]) == [f"inst: {message}"]


def test_reference_retuned_to_overflow_fails_the_step(fmu_dir):
    """A tunable amplitude and frequency whose acceleration would overflow fail the next step with Discard, outputs unchanged."""
    d = _warm("AttitudeReference", fmu_dir, "ref")
    try:
        before = d.get(*_outputs(d))
        d.set("amp_pitch", 1e300)
        d.set("omega_pitch", 1e5)
        _refused(lambda: d.step(H), DISCARD)
        assert _errors(d) == [
            "ref: t = 0.003 s: parameter out of range: amp_pitch = 1e+300 rad, omega_pitch = 100000.0 rad/s: the reference "
            f"rate |amp| omega and acceleration |amp| omega^2 must stay below {LIMIT}"
        ]
        assert d.get(*_outputs(d)) == before
    finally:
        d.free()


HOSTILE = """
import gc, sys
sys.path.insert(0, {root!r})
from pathlib import Path
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from tests.fmi_helpers import Driven
fmu = Path({fmu_dir!r}) / "QuadrotorPlant.fmu"
md = read_model_description(str(fmu))
vr = {{v.name: v.valueReference for v in md.modelVariables}}
bad = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier)
bad.instantiate()
bad.setupExperiment(startTime=0.0)
bad.enterInitializationMode()
bad.setReal([vr["pitch_limit"]], [0.0])
try:
    bad.exitInitializationMode()
except FMICallException as exc:
    print("init", exc.status)
d = Driven(fmu, "plant")
for i in range(5):
    for call in (lambda: d.slave.getReal([9999]), lambda: d.slave.setReal([9999], [1.0]),
                 lambda: d.slave.setFMUstate(d.slave.deSerializeFMUstate(b"junk")), lambda: bad.getReal([9999])):
        try:
            call()
        except FMICallException as exc:
            print("refused", exc.status)
    gc.collect()
d.step(1e-3)
print("roll", d.get("roll")[0])
for s in (bad, d.slave):
    s.terminate()
    s.freeInstance()
    s.freeLibrary()  # (an FMU library of pythonfmu 0.7 left loaded at exit can corrupt the heap there: its own bug)
gc.collect()
print("done")
"""


def test_calls_after_a_fatal_do_not_crash_the_host(fmu_dir):
    """After fmi2Fatal (refused calls, a refused initialization), more calls, gc, terminate and free run: no segfault."""
    script = HOSTILE.format(root=str(ROOT), fmu_dir=str(fmu_dir))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    lines = proc.stdout.splitlines()
    assert lines[0] == "init 4"
    assert lines[1:21] == ["refused 4"] * 20
    assert lines[21].startswith("roll ") and math.isfinite(float(lines[21].split()[1]))
    assert lines[22:] == ["done"]
