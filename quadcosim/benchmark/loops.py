"""The benchmark's two loops: the ideal loop of the paper (plant, reference, controller; a SensorModel and an
ActuatorModel for a figure) and the realistic loop of docs/realistic.md (MultirotorPlant, ImuModel, AttitudeEstimator,
RotorMixer), with each figure defined the same way on both (docs/benchmark.md):

| figure | ideal loop | realistic loop |
|---|---|---|
| delay margin | `delay` of an ActuatorModel (the torque command) | `delay` of the RotorMixer (the motor-command path) |
| torque limit | `tau_max_x/y/z` of an ActuatorModel | w_max of plant and mixer lowered to give that roll authority |
| noise | white SensorModel noise at three levels | IMU presets: ICM-42688-P, ADIS16470, ADIS16470 x 4 |

On the realistic loop the torque limit lowers the rotors' speed limit until the roll torque authority about hover is
the limit (yaw's shrinks with it); its noise levels are the IMU presets (low: the nominal loop's ICM-42688-P).
| gain margin, Monte Carlo | the plant's inertias and disturbance | the same parameters of MultirotorPlant |

The realistic loop is scenarios/realistic/paper_<key>.toml: the paper vehicle, the ICM-42688-P at 1 kHz with a 40 Hz
gyro low-pass and a 0.01 rad heading aid (seed 1), the complementary filter, the controller fed the delivered torque.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from plant_models import rotors
from plant_models.vehicles import IMUS, VEHICLES, torque_authority

from ..cosim.scenario import fmu_variables

IDEAL, REALISTIC = "ideal", "realistic"
LOOPS = (IDEAL, REALISTIC)
REALISTIC_MODELS = {"plant": "MultirotorPlant", "mixer": "RotorMixer", "imu": "ImuModel", "estimator": "AttitudeEstimator"}
VEHICLE = "paper"
IMU = {"gyro_bandwidth": 40.0, "heading_noise": 0.01, "seed": 1}  # as scenarios/realistic/paper_<key>.toml
# (level, IMU preset, factor on its noise densities and bias instabilities)
IMU_LEVELS: tuple[tuple[str, str, float], ...] = (
    ("low", "icm42688p", 1.0),
    ("mid", "adis16470", 1.0),
    ("high", "adis16470", 4.0),
)


def realistic_components(fmus: dict[str, Path], controller: Path, reference: Path, params: dict[str, dict]) -> dict:
    """The scenario's components of the realistic loop (`fmus`: role -> FMU of the four realistic models), each with the
    vehicle's values where its FMU takes them, the loop's IMU settings and the overrides of `params` (by role)."""
    vehicle = dict(VEHICLES[VEHICLE].values)
    mixer_names = ("config", "arm", "k_f", "k_m", "w_min", "w_max", "mass", "gravity")
    base = {
        "plant": vehicle,
        "mixer": {k: v for k, v in vehicle.items() if k in mixer_names},
        "imu": {**IMUS["icm42688p"].values, **IMU},
        "estimator": {},
    }
    comps: dict[str, Any] = {}
    for role in ("plant", "mixer", "imu", "estimator"):
        comps[role] = {"fmu": str(fmus[role]), "role": role, "parameters": {**base[role], **params.get(role, {})}}
    comps["reference"] = {"fmu": str(reference), "role": "reference"}
    # the applied torque to a controller that reads it (tau_source); the cascade and the geometric law have no such input
    var = fmu_variables(Path(controller)).get("tau_source")
    feed = {"tau_source": 1} if var is not None and var.causality == "parameter" else {}
    comps["controller"] = {"fmu": str(controller), "role": "controller", "parameters": {**feed, **params.get("controller", {})}}
    return comps


def delay(loop: str, n: int, side: str = "actuator") -> dict[str, dict]:
    """The overrides (by role) of `n` samples of delay on the command path (`side` "actuator"; on the realistic loop the
    mixer's motor commands) or the measurement path ("sensor": the ideal loop's SensorModel; the realistic loop has no
    delay on its IMU path, a ValueError)."""
    if loop != REALISTIC:
        return {side: {"delay": n}}
    if side != "actuator":
        raise ValueError("the realistic loop has no sensor-side delay")
    return {"mixer": {"delay": n}}


def authority() -> float:
    """The realistic loop's roll torque authority about hover (N.m): the top of its torque-limit grid."""
    return torque_authority(VEHICLES[VEHICLE].values)[0]


def torque(loop: str, limit: float) -> dict[str, dict]:
    """The overrides of a torque limit: an ActuatorModel's saturation, or on the realistic loop the rotor speed limit
    w_max whose margin above the hover thrust gives `limit` N.m of roll torque (sum |ax_i| = 4 L sin 45 deg)."""
    if loop != REALISTIC:
        return {"actuator": {f"tau_max_{a}": limit for a in "xyz"}}
    v = VEHICLES[VEHICLE].values
    g = rotors.geometry(0, v["arm"], v["k_f"], v["k_m"])
    f_max = v["mass"] * 9.80665 / 4.0 + limit / sum(abs(a) for a in g.ax)
    w_max = math.sqrt(f_max / v["k_f"])
    return {"plant": {"w_max": w_max}, "mixer": {"w_max": w_max}}


def noise_levels(loop: str, ideal_levels: tuple[tuple[str, float, float], ...], seed: int) -> list[tuple[str, dict, dict]]:
    """(level, overrides by role, what it is) of the noise figure's levels named in `ideal_levels`, drawn from `seed`
    (the SensorModel's seed; on the realistic loop the ImuModel's, at the IMU level of the same name)."""
    if loop != REALISTIC:
        out = []
        for lvl, sa, sr in ideal_levels:
            sensor = {**{f"noise_{c}": sa for c in ("roll", "pitch", "yaw")}, **{f"noise_{c}": sr for c in "pqr"}, "seed": seed}
            out.append((lvl, {"sensor": sensor}, {"angle_std_rad": sa, "rate_std_rad_s": sr}))
        return out
    levels, names = [], {lvl for lvl, _, _ in ideal_levels}
    for lvl, preset, factor in (x for x in IMU_LEVELS if x[0] in names):
        imu = {k: factor * v for k, v in IMUS[preset].values.items()}
        what = {"imu": preset, "factor": factor, "gyro_noise": imu["gyro_noise"]}
        levels.append((lvl, {"imu": {**{k: 0.0 for k in IMUS["icm42688p"].values}, **imu, "seed": seed}}, what))
    return levels
