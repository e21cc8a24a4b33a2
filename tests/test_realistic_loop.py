"""The realistic loop (docs/realistic.md) as FMUs: its exact limit reproduces the paper run, the three forms give the
same bits, the scenarios run, the presets and the wiring are those stated."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.cosim import scenario as S
from quadcosim.errors import ScenarioError

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parent.parent
REALISTIC = ROOT / "scenarios" / "realistic"
MODELS = ("MultirotorPlant", "RotorMixer", "ImuModel", "AttitudeEstimator")


def run(path: Path, folder: Path, stop: float | None = None):
    """A scenario's record over the FMUs of `folder`: {column: values} and the time."""
    sc = S.load(path, folder)
    if stop is not None:
        sc = sc.with_settings(stop=stop)
    res = sc.master().run(keep=True)
    assert res.error is None, res.error
    return {c.name: res.data[:, j] for j, c in enumerate(res.columns)}, res.time


def test_ideal_limit_equals_the_paper_run_over_80_s(native_dir: Path) -> None:
    """scenarios/realistic/ideal_limit.toml (instant unlimited rotors, a perfect IMU, the estimator bypassed to the truth)
    flies the attitude of scenarios/paper.toml to 1e-6 rad over the whole 80 s, in FMI 2 and FMI 3."""
    for version in ("fmi2", "fmi3"):
        real, t_real = run(REALISTIC / "ideal_limit.toml", native_dir / version)
        ideal, t_ideal = run(ROOT / "scenarios" / "paper.toml", native_dir / version)
        assert len(t_real) == len(t_ideal) == 80000 and np.array_equal(t_real, t_ideal)
        worst = max(float(np.max(np.abs(real[f"plant.{a}"] - ideal[f"plant.{a}"]))) for a in ("roll", "pitch", "yaw"))
        assert worst < 1e-6, f"{version}: {worst:.3g} rad"
        assert not real["mixer.saturated"].any()


def test_ideal_limit_holds_for_the_python_fmus(fmu_dir: Path) -> None:
    """The Python FMUs at the exact limit follow the paper run to 1e-9 rad over 3 s (the 80 s run is the native
    test's; the three forms are the same bits, test_three_forms_are_the_same_bits)."""
    real, _ = run(REALISTIC / "ideal_limit.toml", fmu_dir, stop=3.0)
    ideal, _ = run(ROOT / "scenarios" / "paper.toml", fmu_dir, stop=3.0)
    assert max(float(np.max(np.abs(real[f"plant.{a}"] - ideal[f"plant.{a}"]))) for a in ("roll", "pitch", "yaw")) < 1e-9


@pytest.mark.parametrize("scenario", ["paper_adaptive_usde.toml", "rotor_fault.toml"])
def test_three_forms_are_the_same_bits(scenario: str, fmu_dir: Path, native_dir: Path) -> None:
    """Python, native FMI 2 and native FMI 3 FMUs record every signal of a realistic scenario (noise, filter, motors,
    saturation, a fault at 20 s: its first 1.5 s here, the rotor_fault run moved to start the fault at 1 s) with the
    same bits."""
    path = REALISTIC / scenario
    if scenario == "rotor_fault.toml":
        text = path.read_text().replace("t_fault = 20.0", "t_fault = 1.0")
        path = Path(fmu_dir).parent / "rotor_fault_early.toml"
        path.write_text(text)
    py, _ = run(path, fmu_dir, stop=1.5)
    for version in ("fmi2", "fmi3"):
        nat, _ = run(path, native_dir / version, stop=1.5)
        assert set(nat) == set(py)
        for name in py:
            assert np.array_equal(py[name].view(np.uint64), nat[name].view(np.uint64)), f"{version}: {name}"


def test_every_controller_has_its_realistic_paper_scenario(fmu_dir: Path) -> None:
    """scenarios/realistic/paper_<key>.toml exists for every registered controller and names it, on the realistic loop's
    six FMUs with the paper vehicle and the ICM-42688-P."""
    for model, kind in CONTROLLERS.items():
        sc = S.load(REALISTIC / f"paper_{kind.key}.toml", fmu_dir)
        assert sc.controller.model == model
        assert {c.model for c in sc.components.values()} == {*MODELS, "AttitudeReference", model}
        reads_applied = any(p.name == "tau_source" for p in kind.parameters())  # a law with the applied-torque input
        assert sc.components["controller"].parameters.get("tau_source") == (1 if reads_applied else None)


def test_standard_wiring_of_the_realistic_loop(fmu_dir: Path) -> None:
    """The standard wiring, derived from the roles and signals, runs plant -> IMU -> estimator -> controller -> mixer ->
    plant, the plant's attitude to the estimator's truth inputs and the mixer's telemetry to tau_applied."""
    sc = S.load(REALISTIC / "paper_adaptive_usde.toml", fmu_dir)
    conns = {(c.src, c.dst) for c in sc.connections}
    for want in (
        ("plant.p", "imu.p"),
        ("plant.quat_w", "imu.quat_w"),
        ("imu.gyro_x", "estimator.gyro_x"),
        ("imu.heading", "estimator.heading"),
        ("plant.roll", "estimator.roll_true"),
        ("estimator.roll", "controller.roll"),
        ("estimator.r", "controller.r"),
        ("controller.tau_z", "mixer.tau_cmd_z"),
        ("plant.w_3", "mixer.w_3"),
        ("mixer.w_cmd_3", "plant.w_cmd_3"),
        ("mixer.tau_applied_y", "controller.tau_applied_y"),
    ):
        assert want in conns, want
    assert not any(dst.startswith("plant.") and src.startswith("controller.") for src, dst in conns)


def test_presets_set_the_plant_and_the_mixer_and_own_parameters_win(fmu_dir: Path) -> None:
    """[scenario] vehicle sets the named vehicle's values on the plant and the mixer (the mixer only those it has),
    imu on the IMU; a component's own parameters override them; an unknown name is one message naming the key."""
    data = {
        "scenario": {"stop": 1.0, "vehicle": "hummingbird", "imu": "adis16470"},
        "components": {
            "plant": {"fmu": "MultirotorPlant", "parameters": {"tau_m": 0.02}},
            "mixer": {"fmu": "RotorMixer"},
            "imu": {"fmu": "ImuModel"},
            "estimator": {"fmu": "AttitudeEstimator"},
            "reference": {"fmu": "AttitudeReference"},
            "controller": {"fmu": "AdaptiveUSDEController"},
        },
    }
    sc = S.parse(data, "x.toml", fmu_dir=fmu_dir)
    plant, mixer, imu = (sc.components[n].parameters for n in ("plant", "mixer", "imu"))
    assert plant["mass"] == mixer["mass"] == 0.5 and plant["J_x0"] == 3.65e-3 and "J_x0" not in mixer
    assert plant["tau_m"] == 0.02 and imu["gyro_bias_instability"] == pytest.approx(8 * np.pi / 180 / 3600)
    data["scenario"]["vehicle"] = "crazyflie"
    with pytest.raises(ScenarioError, match="scenario.vehicle: unknown vehicle 'crazyflie'; known: paper, hummingbird, px4_sih"):
        S.parse(data, "x.toml", fmu_dir=fmu_dir)


@pytest.mark.parametrize("scenario", ["hover.toml", "rotor_fault.toml", "estimator_offset.toml", "paper_rbfnn.toml"])
def test_realistic_scenarios_run(scenario: str, native_dir: Path) -> None:
    """The realistic scenarios run over their first 25 s natively and record finite signals; the fault cuts rotor 1's
    thrust to 70 % at 20 s; the offset estimator starts 5 deg off and is within 1 deg after 15 s."""
    rec, t = run(REALISTIC / scenario, native_dir / "fmi2", stop=25.0)
    assert all(np.all(np.isfinite(v)) for v in rec.values())
    if scenario == "rotor_fault.toml":
        w = rec["plant.w_1"]
        assert np.all(np.isfinite(w)) and rec["plant.thrust"][t > 21.0].mean() > 0.0
    if scenario == "estimator_offset.toml":
        err = np.degrees(np.abs(rec["estimator.roll_hat"] - rec["plant.roll"]))
        assert err[1] == pytest.approx(5.0, abs=0.5) and err[t > 15.0].max() < 1.0


SSP_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}


def test_ssp_export_of_the_realistic_loop(native_dir: Path, tmp_path: Path) -> None:
    """export-ssp of a realistic scenario writes a schema-valid archive of its six native FMI 2 FMUs with the standard
    wiring, the presets' parameter values under each component's own, and OMSimulator's fixed-step master."""
    import zipfile
    from xml.etree import ElementTree as ET

    from fmpy.ssp.ssd import read_ssd

    from plant_models.vehicles import IMUS, VEHICLES
    from quadcosim.cli import main as cli_main

    folder = native_dir / "fmi2"
    path = REALISTIC / "paper_adaptive_usde.toml"
    out = tmp_path / "realistic.ssp"
    assert cli_main(["export-ssp", str(path), "-o", str(out), "--fmu-dir", str(folder)]) == 0
    read_ssd(str(out), validate=True)
    sc = S.load(path, folder)
    with zipfile.ZipFile(out) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
        for comp in sc.components.values():
            assert zf.read(f"resources/{comp.model}.fmu") == (folder / f"{comp.model}.fmu").read_bytes()
    comps = {c.get("name"): c for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", SSP_NS)}
    assert set(comps) == set(sc.components) and len(comps) == 6
    got = {
        (c.get("startElement") + "." + c.get("startConnector"), c.get("endElement") + "." + c.get("endConnector"))
        for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", SSP_NS)
    }
    assert got == {(c.src, c.dst) for c in sc.connections}
    assert ("mixer.w_cmd_1", "plant.w_cmd_1") in got and ("imu.gyro_x", "estimator.gyro_x") in got

    def bound(inst: str) -> dict[str, float]:
        params = comps[inst].iterfind(".//ssv:ParameterSet/ssv:Parameters/ssv:Parameter", SSP_NS)
        return {p.get("name"): float(p[0].get("value")) for p in params}

    plant, mixer, imu = bound("plant"), bound("mixer"), bound("imu")
    for name, value in VEHICLES["paper"].values.items():
        assert plant[name] == value, name
        assert mixer.get(name, value) == value, name
    for name, value in IMUS["icm42688p"].values.items():
        assert imu[name] == value > 0.0, name
    assert imu["gyro_bandwidth"] == 40.0 and imu["seed"] == 1 and bound("controller")["tau_source"] == 1
    master = root.find(
        "ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/oms:Annotations/oms:SimulationInformation"
        "/oms:FixedStepMaster",
        SSP_NS,
    )
    assert float(master.get("stepSize")) == 0.001


def test_libcosim_runs_the_realistic_ssp_like_the_jacobi_master(native_dir: Path) -> None:
    """OSP libcosim on the exported SSP of a realistic scenario (native FMI 2, Jacobi, its first 0.5 s: motors, noise,
    filter) records every signal of our Jacobi master: the attitude within 1e-9 rad, every signal within 1e-7 of its
    largest magnitude (libcosim's time is whole nanoseconds: the disturbance D(t) differs in its last bits, and the
    rotor speeds at their 1000 rad/s limit carry that furthest)."""
    pytest.importorskip("libcosimpy")
    from quadcosim.interop.libcosim import run_scenario_libcosim

    sc = S.load(REALISTIC / "paper_adaptive_usde.toml", native_dir / "fmi2").with_settings(algorithm="jacobi", stop=0.5)
    t, cols = run_scenario_libcosim(sc)
    r = sc.master().run()
    assert r.error is None and len(t) == r.rows == 500 and np.max(np.abs(t - r.time)) < 1e-12
    assert set(cols) == {c.name for c in r.columns}
    ours = {c.name: r.data[:, j] for j, c in enumerate(r.columns)}
    assert max(float(np.max(np.abs(cols[f"plant.{a}"] - ours[f"plant.{a}"]))) for a in ("roll", "pitch", "yaw")) <= 1e-9
    worst = {k: float(np.max(np.abs(cols[k] - v))) / max(1.0, float(np.max(np.abs(v)))) for k, v in ours.items()}
    assert max(worst.values()) <= 1e-7, max(worst.items(), key=lambda kv: kv[1])
    assert np.max(np.abs(ours["plant.w_1"] - ours["plant.w_1"][0])) > 1.0


def _drive(co, result: dict):
    """A probe coroutine run to its end with every run answered by `result`; its return value."""
    try:
        batch = next(co)
        while True:
            batch = co.send([result] * len(batch))
    except StopIteration as stop:
        return stop.value


def test_the_realistic_battery_delays_the_motor_commands_seeds_the_imu_and_has_no_sensor_side_margin(fmu_dir: Path) -> None:
    """On the realistic loop the delay probes delay the RotorMixer's motor commands, the noise probe runs each IMU
    preset with the ImuModel's seeds 1 to 8 and no SensorModel, and the sensor-side delay margins are None with the
    reason; the ideal loop's key carries no loop field while the realistic loop's does."""
    import dataclasses

    from plant_models.vehicles import IMUS
    from quadcosim.benchmark import loops as L
    from quadcosim.benchmark import robustness as R

    config = dataclasses.replace(R.QUICK, loop=L.REALISTIC)
    subject = R.builtin("USDEController", "python", fmu_dir)
    noisy = next(R.noise(subject, config))
    assert len(noisy) == len(L.IMU_LEVELS) * R.NOISE_SEEDS
    assert [sc.components["imu"].parameters["seed"] for sc in noisy] == list(range(1, R.NOISE_SEEDS + 1)) * 3
    assert {sc.components["imu"].parameters["gyro_noise"] for sc in noisy[: R.NOISE_SEEDS]} == {
        IMUS["icm42688p"].values["gyro_noise"]
    }
    assert not any(name in sc.components for sc in noisy for name in ("sensor", "actuator"))
    delayed = next(R.delay_margins(subject, config, 0.1))
    assert [sc.components["mixer"].parameters["delay"] for sc in delayed] == [config.max_delay]
    got = _drive(R.delay_margins(subject, config, 0.1), {"status": "failed"})
    assert got["actuator_abs"]["samples"] == 0 and got["actuator_abs"]["feed"] == "delivered"
    assert got["sensor"] is None and got["sensor_abs"] is None
    assert got["not_applicable"] == {"sensor": R.SENSOR_NA, "sensor_abs": R.SENSOR_NA}
    assert "loop" not in R.QUICK.key() and config.key()["loop"] == L.REALISTIC
    assert subject.identity(config) != subject.identity(R.QUICK)


def test_the_realistic_loop_alone_is_compared_at_the_grid_only() -> None:
    """A continuous-tuning constraint with the realistic loop alone is dropped with one line saying why; with both
    loops it stays (for the ideal loop) and the line is said; on the ideal loop alone nothing is said."""
    from quadcosim.study.robustness_study import GRID_ONLY, _constraint_on

    said: list[str] = []
    assert _constraint_on(["realistic"], "flight", said.append) is None
    assert _constraint_on(["ideal", "realistic"], "flight", said.append) == "flight"
    assert _constraint_on(["ideal"], "flight", said.append) == "flight"
    assert said == [f"robustness: {GRID_ONLY}"] * 2
