"""Multi-rate co-simulation: a component with a communication step of its own (components.NAME.step), stepped at its
instants only with its own step size and holding its outputs in between, through the Python master and the compiled
engine alike; every single-rate run unchanged."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.benchmark.interface import INPUTS
from quadcosim.cosim import scenario as S
from quadcosim.cosim.master import ALGORITHMS, ComponentSpec, Master, RunResult, periods
from quadcosim.cosim.runner import run_identity
from quadcosim.errors import ScenarioError

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "scenarios" / "paper.toml"
REALISTIC = ROOT / "scenarios" / "sensing" / "realistic.toml"
H = 0.001


def _paper(fmu_dir: Path, stop: float, algorithm: str = "gauss-seidel", controller_step: float | None = None, **settings):
    sc = S.load(PAPER, fmu_dir).with_settings(stop=stop, algorithm=algorithm, **settings)
    sc.components["controller"].step = controller_step
    return sc


def _column(r: RunResult, name: str) -> np.ndarray:
    return r.data[:, [c.name for c in r.columns].index(name)]


def _equal(a: RunResult, b: RunResult, what: str) -> None:
    """Every column and time of two complete runs equal, bit for bit."""
    assert a.error is None and b.error is None, (what, a.error, b.error)
    assert [c.name for c in a.columns] == [c.name for c in b.columns], what
    assert a.rows == b.rows and np.array_equal(a.time, b.time), what
    diff = np.abs(a.data - b.data).max(axis=0)
    assert diff.max() == 0.0, f"{what}: {a.columns[int(np.argmax(diff))].name} differs by {diff.max():.3g}"


def _doc(fmu_dir: Path, step: object, stop: float = 1.0) -> dict:
    return {
        "scenario": {"stop": stop, "step": H, "fmus": "python"},
        "components": {
            "plant": {"fmu": "QuadrotorPlant"},
            "reference": {"fmu": "AttitudeReference"},
            "controller": {"fmu": "AdaptiveUSDEController", "step": step},
        },
    }


@pytest.mark.parametrize(
    "step, stop, says",
    [
        (0.0025, 1.0, "not a whole multiple of the communication step"),
        (0.0005, 1.0, "not a whole multiple of the communication step"),
        (-0.004, 1.0, "not a whole multiple of the communication step"),
        (0.004, 1.001, "is not a whole number of its steps"),
        ("fast", 1.0, "expected a number"),
    ],
)
def test_a_wrong_component_step_is_refused_by_name(fmu_dir, step, stop, says):
    """A component step that is no whole multiple of scenario.step, or does not divide the run, is one ScenarioError
    naming components.controller.step."""
    with pytest.raises(ScenarioError) as err:
        S.parse(_doc(fmu_dir, step, stop), "x.toml", fmu_dir=fmu_dir)
    assert "components.controller.step" in str(err.value) and says in str(err.value)
    assert "\n" not in str(err.value)


def test_a_setting_that_breaks_a_component_step_is_refused(fmu_dir):
    """with_settings checks the component steps again: a scenario step they are no multiple of is refused by name."""
    sc = S.parse(_doc(fmu_dir, 0.004), "x.toml", fmu_dir=fmu_dir)
    assert S.multirate(sc)
    with pytest.raises(ScenarioError, match=r"components\.controller\.step"):
        sc.with_settings(step=0.0025)


def test_the_master_refuses_a_wrong_step_and_too_long_a_cycle(fmu_dir):
    """Master names the component whose step is wrong, and refuses periods whose common multiple exceeds MAX_CYCLE."""
    plant = ComponentSpec("plant", fmu_dir / "QuadrotorPlant.fmu", "plant", step=0.0015)
    with pytest.raises(ValueError, match=r"plant: step = 0\.0015 s is not a whole multiple"):
        Master([plant], [], step=H, stop=1.0)
    specs = [ComponentSpec(f"c{m}", Path("x.fmu"), "plant", step=m * H) for m in (97, 89, 83)]
    with pytest.raises(ValueError, match="repeat together only every"):
        periods(specs, H, 97 * 89 * 83 * H)
    assert periods([ComponentSpec("a", Path("x.fmu"), "plant", step=0.004)], H, 1.0) == {"a": 4}


def test_a_component_at_the_scenario_step_changes_no_bit(fmu_dir):
    """A controller whose own step is the scenario's gives the single-rate run's bits and the same run identity."""
    single = _paper(fmu_dir, 0.5)
    same = _paper(fmu_dir, 0.5, controller_step=H)
    assert not S.multirate(same) and run_identity(same) != run_identity(_paper(fmu_dir, 0.5, controller_step=0.004))
    _equal(single.master().run(), same.master().run(), "controller.step = scenario.step")


@pytest.mark.parametrize("algorithm, first", [("gauss-seidel", 0), ("jacobi", 1)])
def test_a_slow_controller_holds_its_torque_between_its_instants(fmu_dir, algorithm, first):
    """At 250 Hz under a 1 kHz plant the torque the plant holds changes only at the controller's instants (Gauss-Seidel:
    rows 4j, its step's own output; Jacobi: rows 4j + 1, one master step later), and every one of them is new."""
    r = _paper(fmu_dir, 0.3, algorithm, 0.004, engine="python").master().run()  # (GS at 250 Hz diverges at 0.33 s)
    assert r.error is None and r.rows == 300
    tau = _column(r, "controller.tau_x")
    changed = np.flatnonzero(np.diff(tau) != 0.0) + 1
    assert len(changed) >= 70 and np.all((changed - first) % 4 == 0)


def test_a_slow_controller_steps_with_its_own_step_on_inputs_sampled_at_its_instants(fmu_dir):
    """Replaying the controller's core on the recorded inputs of rows 0, 4, 8, ... with h = 4 ms gives the recorded
    torque bit for bit (its doStep got its own step size); with h = 1 ms it does not."""
    sc = _paper(fmu_dir, 0.2, controller_step=0.004, engine="python")
    r = sc.master().run()
    sources = {c.dst.split(".", 1)[1]: c.src for c in sc.connections if c.dst.startswith("controller.")}
    inputs = np.stack([_column(r, sources[n]) for n in INPUTS], axis=1)
    tau = np.stack([_column(r, f"controller.tau_{a}") for a in "xyz"], axis=1)

    def replay(h: float) -> np.ndarray:
        core = CONTROLLERS[sc.controller.model].build(dict(sc.controller.parameters))
        out = []
        for k in range(0, r.rows, 4):
            u = [float(x) for x in inputs[k]]
            out.append(core.step(r.time[k], h, u[0:3], u[3:6], u[6:9], u[9:12], u[12:15]))
        return np.array(out)

    assert np.array_equal(replay(0.004), tau[::4])
    assert not np.array_equal(replay(H), tau[::4])


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("controller_step", [0.002, 0.004])
def test_the_compiled_engine_equals_the_python_master_on_multi_rate_runs(native_dir, algorithm, controller_step):
    """Native FMUs, 4 s of the paper loop with each built-in controller at 500 Hz and 250 Hz: the compiled engine
    records every column of the Python master's run with the same bits, in both orderings (a loop that diverges at
    this rate stops at the same step with the same error through both)."""
    completed = 0
    for model in CONTROLLERS:
        runs = {}
        for engine in ("python", "compiled"):
            sc = _paper(native_dir / "fmi2", 4.0, algorithm, controller_step, engine=engine)
            sc.components["controller"] = replace(
                sc.components["controller"], model=model, fmu=native_dir / "fmi2" / f"{model}.fmu"
            )
            runs[engine] = sc.master().run()
            assert runs[engine].engine == engine
        a, b = runs["python"], runs["compiled"]
        if a.error is not None:
            assert str(a.error) == str(b.error) and a.rows == b.rows and np.array_equal(a.data, b.data), model
            continue
        _equal(a, b, f"{model}, {algorithm}, controller step {controller_step}")
        completed += 1
    assert completed >= 3  # most controllers complete 4 s at these rates (measured: 4 or 5 of 5)


@pytest.mark.parametrize("controller_step", [0.002, 0.004])
def test_both_masters_agree_on_a_slow_controller_in_the_realistic_loop(native_dir, controller_step):
    """scenarios/sensing/realistic.toml (sensor and actuator at 1 kHz, the estimator fed the applied torque), the
    controller at 500 Hz and 250 Hz, 3 s, FMI 3: the compiled engine equals the Python master bit for bit, and the
    controller's torque differs from the 1 kHz run's."""
    base = S.load(REALISTIC, native_dir / "fmi3").with_settings(stop=3.0)
    runs = {}
    for engine in ("python", "compiled"):
        sc = base.with_settings(engine=engine)
        sc.components["controller"].step = controller_step
        runs[engine] = sc.master().run()
    _equal(runs["python"], runs["compiled"], f"realistic loop, controller step {controller_step}")
    single = base.master().run()
    assert not np.array_equal(_column(single, "controller.tau_x"), _column(runs["compiled"], "controller.tau_x"))


def test_tools_that_run_every_call_each_step_refuse_a_multi_rate_scenario(fmu_dir, tmp_path):
    """The perf tools' call lists (Master.program) and the SSP export refuse a multi-rate scenario by name."""
    from quadcosim.interop.ssp import export_ssp

    sc = _paper(fmu_dir, 0.1, controller_step=0.004)
    with pytest.raises(ValueError, match="controller steps every 4 communication steps"):
        with sc.master().program():
            pass
    with pytest.raises(ScenarioError, match=r"components\.controller\.step"):
        export_ssp(sc, tmp_path / "x.ssp")
