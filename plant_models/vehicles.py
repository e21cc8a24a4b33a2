"""Named parameter sets of the realistic loop: three vehicles (MultirotorPlant and RotorMixer) and two MEMS IMUs
(ImuModel), each with its source; a scenario picks one by name (docs/realistic.md).

A vehicle sets the same names in the plant and the mixer, so that the mixer inverts the plant's allocation. The paper's
vehicle is this project's choice of rotor constants for the paper's 2 kg and eq. (40) inertia (hover at half of the
maximum thrust); the two public airframes keep their published inertia throughout (no payload switch: J_*1 = J_*0), and
their disturbance amplitude is the paper's 0.2 N.m scaled by the ratio of their yaw torque authority to the paper
vehicle's (the smallest axis of all three), so that each rejects the same share of what it can push back. The values
are converted to SI here, with the conversion written out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import rotors

G0 = 9.80665  # m/s2, standard gravity
DEG = math.pi / 180.0
RPM = 2.0 * math.pi / 60.0  # rad/s per rpm


@dataclass(frozen=True)
class Preset:
    """A named set of FMU parameter values with where each number comes from."""

    key: str
    title: str
    source: str
    values: dict[str, float]
    notes: str = ""


def _paper() -> dict[str, float]:
    # w_max = 1000 rad/s (9549 rpm); hover, m g / 4 per rotor, at half of k_f w_max^2: k_f = 2 m g / (4 w_max^2) =
    # 9.80665e-6 N.s2/rad2 for m = 2 kg; k_m = 0.025 m k_f. MultirotorParams' and MixerParams' defaults are these.
    return {"arm": 0.25, "k_f": 9.80665e-6, "k_m": 2.4516625e-7, "w_min": 0.0, "w_max": 1000.0, "tau_m": 0.03, "mass": 2.0}


def _hummingbird() -> dict[str, float]:
    j = {"J_x0": 3.65e-3, "J_y0": 3.68e-3, "J_z0": 7.03e-3}
    return {
        **j,
        **{k[:-1] + "1": v for k, v in j.items()},
        "mass": 0.5,
        "arm": 0.17,
        "k_f": 5.57e-6,
        "k_m": 1.36e-7,
        "w_min": 0.0,
        "w_max": 1500.0,
        "tau_m": 0.005,
        "config": 0,
    }


def _px4_sih() -> dict[str, float]:
    j = {"J_x0": 0.025, "J_y0": 0.025, "J_z0": 0.03}
    w_max = 10000.0 * RPM  # SIH's ESC telemetry: rpm_max sqrt(u), rpm_max = 10000
    return {
        **j,
        **{k[:-1] + "1": v for k, v in j.items()},
        "mass": 1.0,
        "arm": 0.2 * math.sqrt(2.0),  # SIH_L_ROLL = SIH_L_PITCH = 0.2 m: each rotor 0.2 m off both axes (X)
        "k_f": 5.0 / (w_max * w_max),  # SIH_T_MAX = 5 N at u = 1 (thrust T_MAX u = T_MAX (w / w_max)^2)
        "k_m": 0.1 / (w_max * w_max),  # SIH_Q_MAX = 0.1 N.m at u = 1
        "w_min": 0.0,
        "w_max": w_max,
        "tau_m": 0.05,  # SIH_T_TAU
        "config": 0,
    }


def torque_authority(values: dict[str, float]) -> tuple[float, float, float]:
    """The largest torque about x, y and z each (N.m) the rotors give about hover with the others at zero: the
    smaller of the margins above and below the hover thrust, on every rotor, times the axis's moment arms."""
    from .multirotor import MultirotorParams

    v = {**MultirotorParams().__dict__, **values}
    g = rotors.geometry(int(v["config"]), v["arm"], v["k_f"], v["k_m"])
    f_hover = v["mass"] * v["gravity"] / 4.0
    f_max = v["k_f"] * v["w_max"] * v["w_max"]
    f_min = v["k_f"] * rotors.signed_square(v["w_min"])
    margin = min(f_max - f_hover, f_hover - f_min)
    return (
        margin * sum(abs(a) for a in g.ax),
        margin * sum(abs(a) for a in g.ay),
        margin * 4.0 * v["k_m"] / v["k_f"],
    )


def hover_fraction(values: dict[str, float]) -> float:
    """The hover thrust as a fraction of the four rotors' maximum thrust."""
    from .multirotor import MultirotorParams

    v = {**MultirotorParams().__dict__, **values}
    return v["mass"] * v["gravity"] / (4.0 * v["k_f"] * v["w_max"] * v["w_max"])


def _scaled_disturbance(values: dict[str, float]) -> dict[str, float]:
    ratio = torque_authority(values)[2] / torque_authority(_paper())[2]
    return {**values, "dist_amp": 0.2 * ratio}


VEHICLES: dict[str, Preset] = {
    p.key: p
    for p in (
        Preset(
            "paper",
            "the paper's vehicle (m = 2 kg, J of eq. (40)) with this project's rotors",
            "Shao et al., the paper's section IV (mass, inertia, disturbance); arm, k_f, k_m, speeds and tau_m chosen here "
            "(docs/realistic.md: hover at half of the maximum thrust, k_m / k_f = 0.025 m, a 30 ms motor)",
            _paper(),
        ),
        Preset(
            "hummingbird",
            "AscTec Hummingbird as RotorPy gives it",
            "RotorPy, rotorpy/vehicles/hummingbird_params.py (github.com/spencerfolk/rotorpy): mass, Ixx, Iyy, Izz, arm "
            "length d = 0.17 m (X), k_eta, k_m, tau_m, rotor_speed_min and _max, rotor_directions [1, -1, 1, -1]",
            _scaled_disturbance(_hummingbird()),
            "RotorPy's rotor drag, induced inflow and frame drag (k_d, k_z, c_D*) act only in translation: left out.",
        ),
        Preset(
            "px4_sih",
            "PX4 SIH quadrotor defaults (airframe 10040_sihsim_quadx)",
            "PX4-Autopilot src/modules/simulation/simulator_sih/sih_params.yaml (SIH_MASS, SIH_IXX, SIH_IYY, SIH_IZZ, "
            "SIH_L_ROLL, SIH_L_PITCH, SIH_T_MAX, SIH_Q_MAX, SIH_T_TAU) and sih.cpp (its quadrotor's force model, and "
            "rpm_max = 10000 of its ESC telemetry)",
            _scaled_disturbance(_px4_sih()),
            "SIH lags the thrust signal u (proportional to w^2) with SIH_T_TAU; about hover a first-order lag on w has the "
            "same time constant to first order. SIH's angular damping SIH_KDW = 0.025 N.m/(rad/s) is aerodynamics beyond "
            "k_f and k_m: left out.",
        ),
    )
}

# Datasheet numbers, converted: deg/s -> rad/s (x pi/180), deg/h -> rad/s (x pi/180/3600), ug -> m/s2 (x 9.80665e-6).
IMUS: dict[str, Preset] = {
    p.key: p
    for p in (
        Preset(
            "icm42688p",
            "TDK InvenSense ICM-42688-P",
            "ICM-42688-P datasheet DS-000347 rev. 1.7 (features): gyroscope noise 2.8 mdps/sqrt(Hz), accelerometer noise "
            "70 ug/sqrt(Hz)",
            {"gyro_noise": 2.8e-3 * DEG, "acc_noise": 70.0e-6 * G0},
            "The datasheet gives no bias instability: left at 0 (set gyro_bias_instability to model one).",
        ),
        Preset(
            "adis16470",
            "Analog Devices ADIS16470",
            "ADIS16470 data sheet rev. C (features): gyroscope rate noise density 0.008 deg/s/sqrt(Hz) rms, in-run bias "
            "stability 8 deg/h; accelerometer in-run bias stability 13 ug",
            {
                "gyro_noise": 0.008 * DEG,
                "gyro_bias_instability": 8.0 * DEG / 3600.0,
                "acc_bias_instability": 13.0e-6 * G0,
            },
            "The accelerometer's noise density is not among the numbers taken here: left at 0.",
        ),
    )
}


def preset_values(kind: str, name: str) -> dict[str, float]:
    """The values of the vehicle (kind 'vehicle') or IMU (kind 'imu') of this name; KeyError naming the choices."""
    table = {"vehicle": VEHICLES, "imu": IMUS}[kind]
    if name not in table:
        raise KeyError(f"no {kind} {name!r}; the {kind}s: {', '.join(table)}")
    return dict(table[name].values)
