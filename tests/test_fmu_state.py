"""FMU state: fmi2GetFMUstate / fmi2SetFMUstate and serialization restore the full internal state, bit for
bit, for every FMU alone and for the closed loop (integration tier)."""

from __future__ import annotations

import math

import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.fmus.catalog import MODELS

from .fmi_helpers import Driven
from .test_fmu_quality import controller_inputs, gain_change

pytestmark = pytest.mark.integration
H = 1e-3
# A tunable parameter per FMU, changed right before the save: the change is pending (it takes effect at
# the next step) and must still take effect after a restore. The plant has no tunable parameter.
# The sensor's is its noise: the draws after the restore must be the same draws.
PENDING = {
    "AttitudeReference": ("amp_roll", 0.3),
    "QuadrotorPlant": None,
    "SensorModel": ("noise_q", 0.01),
    "ActuatorModel": ("tau_max_y", 0.02),
    "MultirotorPlant": None,
    "RotorMixer": None,
    "ImuModel": None,
    "AttitudeEstimator": ("k_acc", 0.5),
}
# A parameter that a fresh instance gets a different value for at initialization: the restore brings back
# the saved one.
OTHER_INIT = {
    "QuadrotorPlant": ("J_x0", 0.2),
    "AttitudeReference": ("omega_roll", 0.8),
    "SensorModel": ("bias_roll", 0.1),
    "ActuatorModel": ("lag_x", 0.01),
    "MultirotorPlant": ("J_x0", 0.2),
    "RotorMixer": ("arm", 0.2),
    "ImuModel": ("gyro_bias_x", 0.01),
    "AttitudeEstimator": ("k_bias", 0.3),
}
# The realistic loop's inputs (docs/realistic.md), smooth in k: rotor speeds about hover, a rotation about x.
REALISTIC_INPUTS = {
    "MultirotorPlant": lambda k: {f"w_cmd_{i}": 500.0 + 50.0 * math.sin(2.0 * k * H + i) for i in range(1, 5)},
    "RotorMixer": lambda k: {
        **{f"tau_cmd_{a}": 0.05 * math.sin(2.0 * k * H + j) for j, a in enumerate("xyz")},
        "thrust_cmd": 19.6 + math.sin(k * H),
        **{f"w_{i}": 500.0 + 20.0 * math.sin(3.0 * k * H + i) for i in range(1, 5)},
    },
    "ImuModel": lambda k: {
        **{w: 0.3 * math.sin(1.1 * k * H + j) for j, w in enumerate("pqr")},
        **dict(zip(("quat_w", "quat_x"), (math.cos(0.1 * math.sin(k * H)), math.sin(0.1 * math.sin(k * H))), strict=True)),
    },
    "AttitudeEstimator": lambda k: {
        **{f"gyro_{a}": 0.3 * math.sin(1.1 * k * H + j) for j, a in enumerate("xyz")},
        **{f"acc_{a}": 9.80665 * v for a, v in zip("xyz", (0.1 * math.sin(k * H), -0.1, 0.99), strict=True)},
        "heading": 0.2 * math.sin(0.7 * k * H),
    },
}


def set_inputs(d: Driven, model: str, k: int) -> None:
    if model == "QuadrotorPlant":
        for j, a in enumerate("xyz"):
            d.set(f"tau_{a}", 0.05 * math.sin(2.0 * k * H + j))
    elif model.endswith("Controller"):
        for name, value in controller_inputs(k).items():
            d.set(name, value)
    elif model == "SensorModel":
        for j, name in enumerate(("roll", "pitch", "yaw", "p", "q", "r")):
            d.set(name, 0.3 * math.sin(1.1 * k * H + j))
    elif model == "ActuatorModel":
        for j, a in enumerate("xyz"):
            d.set(f"tau_cmd_{a}", 0.05 * math.sin(2.0 * k * H + j))
    elif model in REALISTIC_INPUTS:
        for name, value in REALISTIC_INPUTS[model](k).items():
            d.set(name, value)


def outputs(d: Driven) -> list[str]:
    return [v.name for v in d.md.modelVariables if v.causality == "output"]


def run(d: Driven, model: str, k0: int, n: int) -> list[list[float]]:
    """Steps k0 .. k0 + n - 1 with the fixed input history; all outputs after each step."""
    names = outputs(d)
    rows = []
    for k in range(k0, k0 + n):
        set_inputs(d, model, k)
        d.slave.doStep(k * H, H)
        rows.append(d.get(*names))
    return rows


@pytest.mark.parametrize("model", list(MODELS))
def test_state_restored_in_place_and_in_a_fresh_instance(fmu_dir, model):
    """After save, run on, restore (same instance, and a fresh one from the serialized bytes), the run repeats bit for bit."""
    n1, n2 = 60, 60
    d = Driven(fmu_dir / f"{model}.fmu", "saved")
    names = outputs(d)
    pending, other = PENDING.get(model, ("k_Omega", 13.0)), OTHER_INIT.get(model, ("k_Theta", 7.0))
    if model in CONTROLLERS and pending[0] not in {v.name for v in d.md.modelVariables}:  # a law without backstepping
        pending, other = gain_change(model), gain_change(model, above=False)
    fresh = Driven(fmu_dir / f"{model}.fmu", "fresh", params=dict([other]))
    try:
        warm = run(d, model, 0, n1)
        if pending:
            d.set(*pending)
        state = d.slave.getFMUstate()
        blob = d.slave.serializeFMUstate(state)
        at_save = d.get(*names)
        first = run(d, model, n1, n2)
        assert d.get(*names) != at_save

        d.slave.setFMUstate(state)
        assert d.get(*names) == at_save
        again = run(d, model, n1, n2)
        assert again == first

        d.slave.setFMUstate(d.slave.deSerializeFMUstate(blob))
        assert run(d, model, n1, n2) == first

        assert run(fresh, model, 0, n1) != warm  # the fresh instance really runs another parameter value
        fresh.slave.setFMUstate(fresh.slave.deSerializeFMUstate(blob))
        assert fresh.get(*names) == at_save
        assert run(fresh, model, n1, n2) == first
    finally:
        d.free()
        fresh.free()
    if pending:
        # The pending change mattered: without it the continuation differs.
        e = Driven(fmu_dir / f"{model}.fmu", "unchanged")
        try:
            run(e, model, 0, n1)
            assert run(e, model, n1, n2) != first
        finally:
            e.free()


def closed_loop(fmu_dir):
    names = {"controller": "AdaptiveUSDEController", "plant": "QuadrotorPlant", "reference": "AttitudeReference"}
    return {role: Driven(fmu_dir / f"{m}.fmu", role) for role, m in names.items()}


def loop_steps(fmus: dict[str, Driven], k0: int, n: int) -> list[list[float]]:
    """Gauss-Seidel controller -> plant -> reference, the standard wiring; every output after each step."""
    ctrl, plant, ref = fmus["controller"], fmus["plant"], fmus["reference"]
    sense = ["roll", "pitch", "yaw", "p", "q", "r"]
    refs = [f"{a}_ref{s}" for s in ("", "_dot", "_ddot") for a in ("roll", "pitch", "yaw")]
    taus = ["tau_x", "tau_y", "tau_z"]
    rows = []
    for k in range(k0, k0 + n):
        t = k * H
        for name, value in zip(sense + refs, plant.get(*sense) + ref.get(*refs), strict=True):
            ctrl.set(name, value)
        ctrl.slave.doStep(t, H)
        for name, value in zip(taus, ctrl.get(*taus), strict=True):
            plant.set(name, value)
        plant.slave.doStep(t, H)
        ref.slave.doStep(t, H)
        rows.append([v for role in ("controller", "plant", "reference") for v in fmus[role].get(*outputs(fmus[role]))])
    return rows


def test_closed_loop_restored_from_serialized_states_repeats_bit_for_bit(fmu_dir):
    """Saving all three FMUs mid-run, running on, and restoring them from serialized bytes repeats the loop exactly."""
    fmus = closed_loop(fmu_dir)
    try:
        loop_steps(fmus, 0, 300)
        blobs = {role: d.slave.serializeFMUstate(d.slave.getFMUstate()) for role, d in fmus.items()}
        first = loop_steps(fmus, 300, 300)
        for role, d in fmus.items():
            d.slave.setFMUstate(d.slave.deSerializeFMUstate(blobs[role]))
        second = loop_steps(fmus, 300, 300)
    finally:
        for d in fmus.values():
            d.free()
    assert second == first
    assert first[0] != first[-1]
