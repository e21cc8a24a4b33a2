"""The sensor and actuator FMUs in the closed loop and under their host (integration tier): exact pass-through in
Gauss-Seidel, what Jacobi (and OSP libcosim) does with them, the noise the loop sees, FMU state, misuse, scenarios."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_src.control.controllers import CONTROLLERS
from plant_models.noise import normal, stream_key
from quadcosim.cli import main as cli_main
from quadcosim.cosim import scenario as S
from quadcosim.cosim.metrics import SignalMap, lumped_truth
from quadcosim.errors import ScenarioError

from .fmi_helpers import Driven

# The controllers that read the applied torque (tau_applied_x/y/z and tau_source: backstepping's and INDI's laws).
APPLIED = [m for m, k in CONTROLLERS.items() if any(p.name == "tau_source" for p in k.parameters())]

pytestmark = pytest.mark.integration
ROOT = Path(__file__).resolve().parent.parent
SENSING = ROOT / "scenarios" / "sensing"
H = 1e-3


def load(path: Path, fmu_dir: Path, stop: float, **settings) -> S.Scenario:
    return S.load(path, fmu_dir).with_settings(stop=stop, **settings)


def with_controller(sc: S.Scenario, model: str) -> S.Scenario:
    ctrl = sc.controller
    ctrl.model, ctrl.fmu = model, ctrl.fmu.parent / f"{model}.fmu"
    return sc


def run(sc: S.Scenario):
    result = sc.master().run()
    assert result.error is None, result.error
    return result


def columns(result) -> dict[str, np.ndarray]:
    """Every recorded signal by name, as its IEEE bit patterns (so that -0.0 differs from 0.0)."""
    return {c.name: result.data[:, j].copy().view(np.uint64) for j, c in enumerate(result.columns)}


def assert_same_bits(plain, sensed) -> None:
    """Every signal of `plain` is in `sensed` with the same bits in every row."""
    a, b = columns(plain), columns(sensed)
    assert plain.rows == sensed.rows
    for name, values in a.items():
        assert np.array_equal(values, b[name]), name


# -- Gauss-Seidel: exact pass-through ----------------------------------------------------------------------------


def test_default_sensor_and_actuator_change_no_bit_of_the_paper_run(fmu_dir):
    """The paper scenario through a SensorModel and an ActuatorModel at their defaults (Gauss-Seidel, 41 s: across the
    inertia switch) records every signal of the plain paper run with the same bits; the sensor's row k is the
    plant's row k (sampled at t_k) and the actuator's the controller's."""
    plain = run(load(ROOT / "scenarios" / "paper.toml", fmu_dir, 41.0))
    sensed = run(load(SENSING / "passthrough.toml", fmu_dir, 41.0))
    assert_same_bits(plain, sensed)
    b = columns(sensed)
    for ch in ("roll", "pitch", "yaw", "p", "q", "r"):
        assert np.array_equal(b[f"sensor.{ch}_meas"], b[f"plant.{ch}"]), ch
    for a in "xyz":
        assert np.array_equal(b[f"actuator.tau_applied_{a}"], b[f"controller.tau_{a}"]), a


@pytest.mark.parametrize("model", APPLIED)
def test_applied_torque_feed_through_a_default_actuator_changes_no_bit(fmu_dir, model):
    """Each controller with tau_source = 1, fed the applied torque of a default actuator, runs the plain loop bit for
    bit (2 s, Gauss-Seidel): the estimator's update is deferred a step and gets the same torque."""
    plain = run(with_controller(load(ROOT / "scenarios" / "paper.toml", fmu_dir, 2.0), model))
    sc = with_controller(load(SENSING / "passthrough.toml", fmu_dir, 2.0), model).with_parameters({"controller.tau_source": 1})
    assert_same_bits(plain, run(sc))


# -- Jacobi: every FMU of the chain steps on the previous exchange -------------------------------------------------


def test_jacobi_is_gauss_seidel_with_one_sample_of_actuator_delay(fmu_dir):
    """The paper scenario in Jacobi equals Gauss-Seidel with an ActuatorModel of delay 1: plant and reference bit for
    bit, the controller's columns one row later (a Jacobi row is taken before the controller steps)."""
    jacobi = run(load(ROOT / "scenarios" / "paper.toml", fmu_dir, 3.0, algorithm="jacobi"))
    gs = load(ROOT / "scenarios" / "paper.toml", fmu_dir, 3.0).with_settings(name="gs_delay_1")
    actuator = S.ComponentDef("actuator", "ActuatorModel", fmu_dir / "ActuatorModel.fmu", "actuator", {"delay": 1})
    gs.components["actuator"] = actuator
    ctrl, plant, ref = gs.controller.name, gs.role("plant").name, gs.role("reference").name
    gs.connections = S.standard_connections(ctrl, plant, ref, actuator="actuator")
    delayed = run(gs)
    a, b = columns(jacobi), columns(delayed)
    for name, values in a.items():
        if name.startswith("controller."):
            assert np.array_equal(values[1:], b[name][:-1]), name
        else:
            assert np.array_equal(values, b[name]), name


def test_jacobi_chain_adds_one_step_per_fmu(fmu_dir):
    """In Jacobi the sensor's row k is the plant's row k - 1 and the actuator's row k the controller's row k - 1: plant
    -> sensor -> controller -> actuator -> plant holds three steps of delay (RBFNN, which survives them, 1 s)."""
    sc = with_controller(load(SENSING / "passthrough.toml", fmu_dir, 1.0, algorithm="jacobi"), "RBFNNController")
    c = columns(run(sc))
    for ch in ("roll", "pitch", "yaw", "p", "q", "r"):
        assert np.array_equal(c[f"sensor.{ch}_meas"][1:], c[f"plant.{ch}"][:-1]), ch
        assert not c[f"sensor.{ch}_meas"][0].any()  # the outputs before the first step are 0
    for a in "xyz":
        assert np.array_equal(c[f"actuator.tau_applied_{a}"][1:], c[f"controller.tau_{a}"][:-1]), a


def test_the_paper_controller_does_not_survive_the_jacobi_chain(fmu_dir):
    """The three steps of a Jacobi chain stop the paper's controller at its defaults (measured: 0.233 s), which one step
    of delay does not: the documented reason to run sensors and actuators in Gauss-Seidel."""
    result = load(SENSING / "passthrough.toml", fmu_dir, 1.0, algorithm="jacobi").master().run()
    assert result.error is not None and "pitch_limit" in str(result.error)
    assert 0.1 < result.rows * H < 0.5


def test_libcosim_runs_the_chain_as_our_jacobi(fmu_dir, tmp_path):
    """OSP libcosim, through the SSP export, runs plant, sensor, controller and actuator as our Jacobi master does:
    every signal but G1_true within 1e-12 (0.5 s)."""
    pytest.importorskip("libcosimpy")
    from quadcosim.interop.libcosim import run_scenario_libcosim

    sc = with_controller(load(SENSING / "passthrough.toml", fmu_dir, 0.5, algorithm="jacobi"), "RBFNNController")
    ours = run(sc)
    t, cols = run_scenario_libcosim(sc)
    assert len(t) == ours.rows
    checked = 0
    for j, c in enumerate(ours.columns):
        if c.name.startswith("plant.G1_true"):  # libcosim reads it before the new torque is set (interop/libcosim.py)
            continue
        assert np.max(np.abs(cols[c.name] - ours.data[:, j])) <= 1e-12, c.name
        checked += 1
    assert checked == len(ours.columns) - 3


# -- noise in the loop -----------------------------------------------------------------------------------------------


def test_noise_the_controller_sees_is_the_generators_draw(fmu_dir):
    """In Gauss-Seidel sensor.roll_meas - plant.roll at row k is noise_roll times draw k of stream 0, bit for bit,
    and the rate channel's of stream 3; the runs repeat exactly, and another seed draws other noise (1 s)."""
    sc = load(SENSING / "noise.toml", fmu_dir, 1.0)
    r = run(sc)
    c = {col.name: r.data[:, j] for j, col in enumerate(r.columns)}
    seed = sc.components["sensor"].parameters["seed"]
    for ch, stream, sigma in (("roll", 0, 0.0005), ("p", 3, 0.002)):
        want = [x + sigma * normal(stream_key(seed, stream), k) for k, x in enumerate(c[f"plant.{ch}"])]
        assert c[f"sensor.{ch}_meas"].tolist() == want, ch
    assert_same_bits(r, run(sc))
    other = run(sc.with_parameters({"sensor.seed": seed + 1}))
    assert not np.array_equal(other.data, r.data)


STAGED = {
    "SensorModel": {"noise_yaw": 0.01, "bias_walk_p": 0.02, "quantum_q": 1e-3, "lowpass_r": 0.005, "delay": 7, "seed": 3},
    "ActuatorModel": {"tau_max_x": 0.2, "lag_y": 0.01, "rate_max_z": 30.0, "delay": 4},
}


def _steps(inst: Driven, k0: int, n: int) -> list[list[float]]:
    """Steps k0 .. k0 + n - 1 with a fixed input history on every input; every output after each step."""
    inputs = [v.name for v in inst.md.modelVariables if v.causality == "input"]
    outs = [v.name for v in inst.md.modelVariables if v.causality == "output"]
    rows = []
    for k in range(k0, k0 + n):
        for j, name in enumerate(inputs):
            inst.set(name, 0.4 * math.sin(0.03 * k + j))
        inst.slave.doStep(k * H, H)
        rows.append(inst.get(*outs))
    return rows


@pytest.mark.parametrize("model", list(STAGED))
def test_state_with_every_stage_replays_in_a_fresh_instance(fmu_dir, model):
    """A sensor with noise, bias walk, quantisation, low-pass and delay (an actuator with every stage), saved mid-run
    through FMPy and serialized, then restored into a fresh instance, continues bit for bit."""
    d = Driven(fmu_dir / f"{model}.fmu", "saved", params=STAGED[model])
    fresh = Driven(fmu_dir / f"{model}.fmu", "fresh", params=STAGED[model])
    try:
        _steps(d, 0, 50)
        blob = d.slave.serializeFMUstate(d.slave.getFMUstate())
        first = _steps(d, 50, 50)
        fresh.slave.setFMUstate(fresh.slave.deSerializeFMUstate(blob))
        assert _steps(fresh, 50, 50) == first
    finally:
        d.free()
        fresh.free()


# -- misuse ----------------------------------------------------------------------------------------------------------


def test_sensor_measurement_that_overflows_fails_the_step_with_discard(fmu_dir):
    """1e308 at an input with a bias of 1e308 fails the step with Discard and the core's message; outputs stay finite."""
    d = Driven(fmu_dir / "SensorModel.fmu", "sensor", params={"bias_roll": 1e308})
    try:
        d.step(H)
        d.set("roll", 1e308)
        with pytest.raises(FMICallException) as err:
            d.step(H)
        assert err.value.status == 2
        errors = [m[2:] for m in d.messages if m.startswith("3:")]
        assert errors == ["sensor: t = 0.001 s: the roll measurement became non-finite (inf) for the input 1e+308"]
        assert all(math.isfinite(v) for v in d.get("roll_meas", "p_meas"))
    finally:
        d.free()


@pytest.mark.parametrize("model,name", [("SensorModel", "q"), ("ActuatorModel", "tau_cmd_y")])
def test_non_finite_input_is_refused(fmu_dir, model, name):
    """NaN at an input is refused with a log naming it, and the next step fails; the outputs stay finite."""
    d = Driven(fmu_dir / f"{model}.fmu", "inst")
    try:
        d.step(H)
        d.set(name, math.nan)
        with pytest.raises(FMICallException):
            d.step(H)
        assert [m[2:] for m in d.messages if m.startswith("3:")][0] == (
            f"inst: t = 0.001 s: non-finite value nan at {name}; value refused"
        )
        outs = [v.name for v in d.md.modelVariables if v.causality == "output"]
        assert all(math.isfinite(v) for v in d.get(*outs))
    finally:
        d.free()


@pytest.mark.parametrize(
    "model,params,message",
    [
        ("SensorModel", {"noise_p": -0.001}, "parameter noise_p = -0.001 rad/s: outside [0.0, None]"),
        ("SensorModel", {"delay": 1001}, "parameter delay = 1001 1: outside [0, 1000]"),
        ("ActuatorModel", {"lag_z": -1.0}, "parameter lag_z = -1.0 s: outside [0.0, None]"),
    ],
)
def test_parameter_out_of_range_fails_initialization(fmu_dir, model, params, message):
    """A parameter outside its declared range fails fmi2ExitInitializationMode with a message naming it and the time."""
    log: list[str] = []
    with pytest.raises(FMICallException):
        Driven(fmu_dir / f"{model}.fmu", params=params, log=log)
    assert [m[2:] for m in log if m.startswith("3:")] == [f"inst: {message} (t = 0 s)"]


def test_tunable_parameters_take_effect_and_fixed_ones_are_refused(fmu_dir):
    """A torque limit set between steps applies from the next step; the delay (fixed) set after initialization is
    refused and fails the next step."""
    d = Driven(fmu_dir / "ActuatorModel.fmu", "act")
    try:
        d.set("tau_cmd_x", 1.0)
        d.step(H)
        assert d.get("tau_applied_x") == [1.0]
        d.set("tau_max_x", 0.25)
        d.step(H)
        assert d.get("tau_applied_x") == [0.25]
        d.set("delay", 3)
        with pytest.raises(FMICallException):
            d.step(H)
        assert "parameter delay is fixed" in " ".join(d.messages)
    finally:
        d.free()


# -- scenarios -------------------------------------------------------------------------------------------------------


def test_standard_wiring_runs_through_the_sensor_and_the_actuator(fmu_dir):
    """With a sensor and an actuator the standard wiring is plant -> sensor -> controller -> actuator -> plant, and the
    applied torque goes to the controller's optional inputs."""
    sc = S.load(SENSING / "passthrough.toml", fmu_dir)
    pairs = {(c.src, c.dst) for c in sc.connections}
    assert ("plant.roll", "sensor.roll") in pairs and ("sensor.roll_meas", "controller.roll") in pairs
    assert ("controller.tau_x", "actuator.tau_cmd_x") in pairs and ("actuator.tau_applied_x", "plant.tau_x") in pairs
    assert ("actuator.tau_applied_z", "controller.tau_applied_z") in pairs
    assert not any(dst == "controller.roll" and src == "plant.roll" for src, dst in pairs)
    assert len(sc.connections) == 6 + 6 + 9 + 3 + 3 + 3


def test_applied_torque_without_an_actuator_is_a_scenario_error(fmu_dir, tmp_path, capsys):
    """tau_source = 1 with nothing connected to tau_applied_* exits 2 naming the key and what to add."""
    text = (ROOT / "scenarios" / "paper.toml").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(
        text.replace('fmu = "AdaptiveUSDEController"', 'fmu = "AdaptiveUSDEController"\nparameters = { tau_source = 1 }')
    )
    assert cli_main(["run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "components.controller.parameters.tau_source" in err and "add an ActuatorModel component" in err
    assert not (tmp_path / "out").exists()


def test_two_sensors_need_listed_connections(fmu_dir):
    """The standard wiring refuses a second sensor, saying how many of each role it found."""
    data = S.read_toml(SENSING / "passthrough.toml")
    data["components"]["sensor2"] = {"fmu": "SensorModel"}
    with pytest.raises(ScenarioError, match="at most one sensor, one actuator.*2 sensor"):
        S.parse(data, "two.toml", fmu_dir)


def test_lumped_truth_uses_the_applied_torque():
    """The truth of a lumped estimate, G1_true + R diag(theta_true) tau, takes the actuator's torque when there is one."""
    names = ["plant.roll", "plant.pitch", "plant.yaw", "ref.roll_ref", "ref.pitch_ref", "ref.yaw_ref"]
    names += [f"ctrl.tau_{a}" for a in "xyz"] + [f"plant.theta_true_{a}" for a in "xyz"] + [f"plant.G1_true_{a}" for a in "xyz"]
    names += [f"act.tau_applied_{a}" for a in "xyz"]
    data = np.zeros((1, len(names)))
    data[0, names.index("plant.theta_true_y")] = 2.0
    data[0, names.index("ctrl.tau_y")], data[0, names.index("act.tau_applied_y")] = 5.0, 1.5
    with_actuator = SignalMap.from_columns(names, "plant", "ref", "ctrl", "act")
    without = SignalMap.from_columns(names, "plant", "ref", "ctrl")
    assert lumped_truth(data, with_actuator, "USDEController")[0, 1] == 3.0
    assert lumped_truth(data, without, "USDEController")[0, 1] == 10.0


@pytest.mark.parametrize("name", sorted(p.stem for p in SENSING.glob("*.toml")))
def test_example_scenario_runs(fmu_dir, name):
    """Each scenario of scenarios/sensing/ loads, wires its sensor and actuator in, and runs its first 0.5 s."""
    sc = load(SENSING / f"{name}.toml", fmu_dir, 0.5)
    assert {c.role for c in sc.components.values()} & {"sensor", "actuator"}
    run(sc)


@pytest.mark.parametrize("controller", APPLIED)
@pytest.mark.parametrize("version", [2, 3])
def test_the_native_controllers_read_the_applied_torque_like_the_python_ones(fmu_dir, native_dir, controller, version):
    """tau_source = 1 behind an actuator that saturates at 0.5 N.m (Python FMUs for plant, reference, sensor and
    actuator): the native controller, FMI 2 and FMI 3, gives every signal of 3 s bit for bit as the Python one."""
    from quadcosim.cosim.master import ComponentSpec, Master

    def loop(ctrl_fmu: Path):
        models = {"controller": controller, "plant": "QuadrotorPlant", "reference": "AttitudeReference"}
        models |= {"sensor": "SensorModel", "actuator": "ActuatorModel"}
        params = {"actuator": {"tau_max_x": 0.5, "tau_max_y": 0.5, "tau_max_z": 0.5}, "controller": {"tau_source": 1}}
        paths = {r: fmu_dir / f"{m}.fmu" for r, m in models.items()} | {"controller": ctrl_fmu}
        comps = [ComponentSpec(r, paths[r], r, params.get(r, {})) for r in models]
        conns = S.standard_connections("controller", "plant", "reference", "sensor", "actuator", applied=True)
        return Master(comps, conns, step=H, stop=3.0).run()

    py = loop(fmu_dir / f"{controller}.fmu")
    nat = loop(native_dir / f"fmi{version}" / f"{controller}.fmu")
    assert py.error is None and nat.error is None
    assert [c.name for c in py.columns] == [c.name for c in nat.columns]
    assert py.data.tobytes() == nat.data.tobytes()


def test_two_sensing_loops_in_one_master_equal_each_alone(fmu_dir):
    """Two loops with a noisy sensor (other seeds) and a limiting actuator each, in one master, equal each loop run
    alone, bit for bit: instances of one FMU share nothing (1 s)."""
    from quadcosim.cosim.master import ComponentSpec, Master

    def loop(suffix: str, seed: int) -> tuple[list, list]:
        names = {r: f"{r}{suffix}" for r in ("controller", "plant", "reference", "sensor", "actuator")}
        models = {"controller": "AdaptiveUSDEController", "plant": "QuadrotorPlant", "reference": "AttitudeReference"}
        models |= {"sensor": "SensorModel", "actuator": "ActuatorModel"}
        params = {"sensor": {"noise_p": 0.01, "seed": seed}, "actuator": {"tau_max_x": 1.0}, "controller": {"tau_source": 1}}
        comps = [ComponentSpec(names[r], fmu_dir / f"{m}.fmu", r, params.get(r, {})) for r, m in models.items()]
        conns = S.standard_connections(
            names["controller"], names["plant"], names["reference"], names["sensor"], names["actuator"], applied=True
        )
        return comps, conns

    alone = {s: Master(*loop(s, seed), step=H, stop=1.0).run() for s, seed in (("_a", 1), ("_b", 2))}
    ca, na = loop("_a", 1)
    cb, nb = loop("_b", 2)
    both = Master(ca + cb, na + nb, step=H, stop=1.0).run()
    cols = {c.name: both.data[:, i] for i, c in enumerate(both.columns)}
    for res in alone.values():
        assert res.error is None
        for i, c in enumerate(res.columns):
            assert np.array_equal(cols[c.name], res.data[:, i]), c.name
    assert not np.array_equal(alone["_a"].data, alone["_b"].data)


def test_applied_torque_set_by_an_override_is_checked_too(fmu_dir):
    """A sweep's override tau_source = 1 on a scenario without an actuator is refused like the file's own value."""
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir)
    with pytest.raises(ScenarioError, match="add an ActuatorModel component"):
        sc.with_parameters({"controller.tau_source": 1}, where="sweep.toml")
    assert S.load(SENSING / "passthrough.toml", fmu_dir).with_parameters({"controller.tau_source": 1}).controller
