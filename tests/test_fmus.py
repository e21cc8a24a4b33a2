"""Built FMUs: validation, several instances in one process, error statuses (integration tier)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_src.control.controllers import CONTROLLERS as CONTROLLER_KINDS
from quadcosim.cosim import scenario as S
from quadcosim.cosim.master import ComponentSpec, Master
from quadcosim.cosim.scenario import standard_connections
from quadcosim.fmus.catalog import MODELS
from quadcosim.fmus.python import validate_fmu

from .fmi_helpers import Driven

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.integration
CONTROLLERS = list(CONTROLLER_KINDS)


@pytest.mark.parametrize("model", list(MODELS))
def test_fmpy_validate_finds_no_problem(fmu_dir, model):
    """`fmpy validate` reports zero problems for each built FMU."""
    assert validate_fmu(fmu_dir / f"{model}.fmu") == []


def _loop(fmu_dir, controller, suffix="", params=None):
    comps = [
        ComponentSpec(f"controller{suffix}", fmu_dir / f"{controller}.fmu", "controller", params or {}),
        ComponentSpec(f"plant{suffix}", fmu_dir / "QuadrotorPlant.fmu", "plant"),
        ComponentSpec(f"reference{suffix}", fmu_dir / "AttitudeReference.fmu", "reference"),
    ]
    return comps, standard_connections(f"controller{suffix}", f"plant{suffix}", f"reference{suffix}")


def _columns(result, suffix):
    return {
        c.name.replace(suffix + ".", "."): result.data[:, i]
        for i, c in enumerate(result.columns)
        if c.instance.endswith(suffix) or not suffix
    }


def test_two_instances_of_each_fmu_match_one_alone(fmu_dir):
    """Two closed loops of the same FMUs (different gains) in one master equal each loop run alone, bit for bit."""
    alone_a = Master(*_loop(fmu_dir, "AdaptiveUSDEController", "_a"), step=1e-3, stop=2.0).run()
    alone_b = Master(*_loop(fmu_dir, "AdaptiveUSDEController", "_b", {"k_Omega": 12.0}), step=1e-3, stop=2.0).run()
    ca, na = _loop(fmu_dir, "AdaptiveUSDEController", "_a")
    cb, nb = _loop(fmu_dir, "AdaptiveUSDEController", "_b", {"k_Omega": 12.0})
    both = Master(ca + cb, na + nb, step=1e-3, stop=2.0).run()
    for alone, suffix in ((alone_a, "_a"), (alone_b, "_b")):
        got = {c.name: both.data[:, i] for i, c in enumerate(both.columns) if c.instance.endswith(suffix)}
        for i, c in enumerate(alone.columns):
            assert np.array_equal(got[c.name], alone.data[:, i]), c.name
    # The two loops really differ (different k_Omega): the comparison above is not vacuous.
    assert not np.array_equal(alone_a.data, alone_b.data)


def test_all_fmus_together_match_each_alone(fmu_dir):
    """All five controllers, each with its own plant and reference, in one master equal their separate runs."""
    comps, conns, alone = [], [], {}
    for j, model in enumerate(CONTROLLERS):
        c, n = _loop(fmu_dir, model, f"_{j}")
        comps += c
        conns += n
        alone[j] = Master(c, n, step=1e-3, stop=1.0).run()
    together = Master(comps, conns, step=1e-3, stop=1.0).run()
    cols = {c.name: together.data[:, i] for i, c in enumerate(together.columns)}
    for res in alone.values():
        assert res.error is None
        for i, c in enumerate(res.columns):
            assert np.array_equal(cols[c.name], res.data[:, i]), c.name


def _error_messages(d: Driven) -> list[str]:
    return [m for m in d.messages if m.startswith("3:")]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_refused_and_reported(fmu_dir, bad):
    """NaN or Inf at a controller input is refused with a log naming variable, value and time; the step fails."""
    d = Driven(fmu_dir / "AdaptiveUSDEController.fmu")
    try:
        d.step(1e-3)
        d.set("pitch", bad)
        with pytest.raises(FMICallException):
            d.step(1e-3)
        msg = " ".join(_error_messages(d))
        assert "pitch" in msg and repr(bad) in msg and "t = 0.001 s" in msg
        assert all(math.isfinite(v) for v in d.get("tau_x", "tau_y", "tau_z", "G1_hat_x", "theta_hat_x"))
    finally:
        d.free()


def test_non_finite_input_at_the_plant_is_refused(fmu_dir):
    """NaN at a plant torque input fails the next step; the plant's outputs stay finite."""
    d = Driven(fmu_dir / "QuadrotorPlant.fmu")
    try:
        d.set("tau_y", math.nan)
        with pytest.raises(FMICallException):
            d.step(1e-3)
        assert "tau_y" in " ".join(_error_messages(d))
        assert all(math.isfinite(v) for v in d.get("roll", "pitch", "yaw", "G1_true_y"))
    finally:
        d.free()


@pytest.mark.parametrize(
    "model,params,needle",
    [
        ("AdaptiveUSDEController", {"k": 0.0}, "k = 0.0"),
        ("AdaptiveUSDEController", {"k": -1.0}, "k = -1.0"),
        ("AdaptiveUSDEController", {"theta_min_x": 10.0, "theta_max_x": 10.0, "theta_hat0_x": 10.0}, "theta_min_x"),
        ("AdaptiveUSDEController", {"Gamma": math.nan}, "Gamma"),
        ("ESOController", {"omega0": 0.0}, "omega0"),
        ("RBFNNController", {"b_rbf": 0.0}, "b_rbf"),
        ("QuadrotorPlant", {"J_y1": 0.0}, "J_y1"),
        ("QuadrotorPlant", {"J_x0": -0.1}, "J_x0"),
        ("QuadrotorPlant", {"substeps": 0}, "substeps"),
        ("AttitudeReference", {"t_rise": 0.0}, "t_rise"),
    ],
)
def test_parameter_out_of_range_fails_initialization(fmu_dir, model, params, needle):
    """A parameter out of range fails initialization with an error log naming the parameter and its value."""
    log: list[str] = []
    with pytest.raises(FMICallException):
        Driven(fmu_dir / f"{model}.fmu", params=params, log=log)
    errors = " ".join(m for m in log if m.startswith("3:"))
    assert needle in errors, log


def test_singularity_ends_in_an_error_status_with_time_and_angle(fmu_dir):
    """The plant driven to pitch = 90 deg fails the step with a log naming time and angle; outputs stay finite."""
    d = Driven(fmu_dir / "QuadrotorPlant.fmu", params={"dist_amp": 0.0, "roll0": 0.0, "pitch0": 0.0, "yaw0": 0.0})
    try:
        d.set("tau_y", 0.5)
        with pytest.raises(FMICallException):
            for _ in range(5000):
                d.step(1e-3)
        msg = " ".join(_error_messages(d))
        assert "pitch = " in msg and "deg" in msg and "t = " in msg
        assert 0.5 < d.t < 1.0  # pitch = 1.5625 t^2 reaches 89 deg near t = 0.7 s
        assert all(math.isfinite(v) for v in d.get("roll", "pitch", "yaw", "p", "q", "r", "G1_true_x"))
        # The instance stays failed: another step fails again instead of running on.
        with pytest.raises(FMICallException):
            d.step(1e-3)
    finally:
        d.free()


def test_paper_literal_gamma_25_stops_with_a_clear_error(fmu_dir):
    """With the paper's theta_min = -5 and Gamma = 25 the run stops with an FMU error, not NaN results."""
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir).with_settings(stop=1.0)
    sc = sc.with_parameters({f"controller.theta_min_{a}": -5.0 for a in "xyz"})
    result = sc.master().run()
    assert result.error is not None
    assert 0.1 < result.error.time < 0.5
    assert "plant" in str(result.error) and "pitch" in str(result.error)
    assert np.all(np.isfinite(result.data))


@pytest.mark.parametrize(
    "model,name,value",
    [
        ("QuadrotorPlant", "J_x1", 0.7),
        ("QuadrotorPlant", "substeps", 2),
        ("AdaptiveUSDEController", "theta_hat0_x", 1.0),
    ],
)
def test_fixed_parameter_after_initialization_is_refused(fmu_dir, model, name, value):
    """Setting a fixed parameter after initialization is refused with a log naming it; the next step fails."""
    d = Driven(fmu_dir / f"{model}.fmu")
    try:
        d.step(1e-3)
        d.set(name, value)
        with pytest.raises(FMICallException):
            d.step(1e-3)
        msg = " ".join(_error_messages(d))
        assert name in msg and "fixed" in msg and "t = 0.001 s" in msg
    finally:
        d.free()
