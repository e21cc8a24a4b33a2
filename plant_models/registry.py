"""The one registry of FMUs: every model the project builds, of any role, described once.

An entry (`Model`) names the FMU, its role, its description, its parameter groups, its variables (inputs and outputs
with units, descriptions and direct dependencies, and where its parameters go among them: fmu_src/control/varspec.py),
how its Python core starts and which core modules' docstrings state its equations. Its C core follows from the Python
core's module: plant_models/<m>.py is native/src/core/qc_<m>.{h,c}, with the contract of native/README.md. The
controllers are entries too, one per entry of the controller registry (fmu_src/control/controllers.py).

Everything that lists FMUs reads `MODELS`: the Python FMUs (one slave script written per entry, over
plant_models/model_slave.py or fmu_src/controller_slave.py), the native FMUs (the generated model files), scenario
validation (the roles, the optional inputs), the standard wiring (the variables' signals) and the master's
Gauss-Seidel order (the roles' order).

The Python core of a model (not a controller) provides, as its slave calls them:

    start(*groups, t0) -> core        the entry's `start`: the core of these parameters at the start time t0;
                                      ValueError naming the first bad parameter
    core.outputs_now() -> list        the outputs that are not direct, in declaration order, at the core's time
                                      (after start: the initial outputs; an ArithmeticError or ValueError here fails
                                      the initialization)
    core.advance(t, h, u) -> list     one step t -> t + h with the inputs u (declaration order) held; returns what
                                      outputs_now() then gives. PlantError-like ArithmeticError (text "t = ... s: ...")
                                      or ValueError fails the step
    core.direct(t, u) -> list         only with direct outputs (an output with `depends`): their values for the inputs
                                      u at time t; ArithmeticError (text "t = ... s: ...") when not finite
    core.retune(*groups)              only with tunable parameters: take them (validated; unchanged when refused)
    core.get_state() / set_state(s)   the complete state as plain JSON-able data; a restored core continues exactly
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from fmu_src.control.controllers import CONTROLLERS, ControllerKind
from fmu_src.control.paramspec import ParamInfo, fmu_parameters
from fmu_src.control.varspec import INPUT, OUTPUT, PARAMETERS, Var, inp, out

from . import actuator, attitude_estimator, imu, mixer, multirotor, quadrotor, reference, sensor


@dataclass(frozen=True)
class Role:
    """What a model does in a loop. `order` is its place in the Gauss-Seidel order (lower steps first), which is also
    the direction the signals flow from the plant: the standard wiring feeds an input from the nearest model upstream
    in this order (cyclically) that carries its signal."""

    name: str
    order: float
    required: bool  # the standard wiring needs exactly one of it (else at most one)
    description: str


PLANT = Role("plant", 3, True, "the vehicle: integrates its dynamics over a step with its inputs held")
CONTROLLER = Role("controller", 1, True, "computes the torque from the measurements and the reference")
REFERENCE = Role("reference", 4, True, "the attitude reference and its derivatives")
SENSOR = Role("sensor", 0, False, "between the plant and the controller: what the controller measures")
ACTUATOR = Role("actuator", 2, False, "between the controller and the plant: the torque the plant receives")
# The realistic loop's (docs/realistic.md): plant -> imu -> estimator -> controller -> mixer -> plant.
IMU = Role("imu", 0, False, "the inertial sensors on the plant: gyroscope, accelerometer and a heading aid")
ESTIMATOR = Role("estimator", 0.5, False, "between the IMU and the controller: the attitude and rates the controller reads")
MIXER = Role("mixer", 2, False, "between the controller and the plant: torque and thrust to rotor speed commands")


@dataclass(frozen=True)
class Model:
    """One FMU of the project."""

    model_name: str  # FMU model name (modelIdentifier)
    role: Role
    description: str  # the FMU's description attribute
    groups: tuple[type, ...]  # its parameter dataclasses (fmu_src/control/paramspec.py), in FMU order
    variables: tuple[Var | object, ...]  # inputs and outputs in value-reference order, PARAMETERS where its groups go
    start: Callable[..., Any] | None  # start(*groups, t0) -> its Python core (None: a controller, built by `controller`)
    docs: tuple[str, ...]  # the core modules whose docstrings state its equations, in the order they are shown
    controller: ControllerKind | None = None  # a controller: its entry in the controller registry

    def __post_init__(self) -> None:
        names = [v.name for v in self.vars]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.model_name}: two variables share a name")
        if sum(v is PARAMETERS for v in self.variables) != 1:
            raise ValueError(f"{self.model_name}: PARAMETERS must stand once among its variables")
        ins = {v.name for v in self.inputs}
        for v in self.outputs:
            if not set(v.depends) <= ins:
                raise ValueError(f"{self.model_name}: output {v.name} depends on {v.depends}, not all of them inputs")

    @property
    def vars(self) -> tuple[Var, ...]:
        """Its inputs and outputs in value-reference order (the parameters left out)."""
        return tuple(v for v in self.variables if isinstance(v, Var))

    @property
    def inputs(self) -> tuple[Var, ...]:
        """Its inputs, in declaration order."""
        return tuple(v for v in self.vars if v.causality == INPUT)

    @property
    def outputs(self) -> tuple[Var, ...]:
        """Its outputs, in declaration order."""
        return tuple(v for v in self.vars if v.causality == OUTPUT)

    @property
    def optional_inputs(self) -> tuple[str, ...]:
        """The inputs a scenario may leave unconnected."""
        return tuple(v.name for v in self.inputs if v.optional)

    @property
    def core_module(self) -> str:
        """The Python module of its core (a controller's: its law's); its C core is named after it."""
        return self.controller.law.module if self.controller else self.start.__module__

    @property
    def c_core(self) -> str:
        """The C name of its core: qc_<module> (plant_models/sensor.py -> qc_sensor), a controller's qc_ctrl_<key>."""
        return f"qc_ctrl_{self.controller.key}" if self.controller else f"qc_{self.core_module.rsplit('.', 1)[1]}"

    @property
    def c_header(self) -> str:
        """The header of the hand-written C core its native FMU needs (native/src/core/): its core's (qc_<module>.h),
        a controller's estimator's (named after the estimator's module: usde.py -> qc_usde.h), or its law's when it
        has no estimator."""
        kind = self.controller
        if kind is None:
            return f"{self.c_core}.h"
        module = kind.make.__module__ if kind.make is not None else kind.law.module
        return f"qc_{module.rsplit('.', 1)[1]}.h"

    def parameters(self) -> list[ParamInfo]:
        """Every FMU parameter, in FMU order."""
        return [p for g in self.groups for p in fmu_parameters(g)]


def controller_model(kind: ControllerKind) -> Model:
    """The FMU of a controller of the controller registry."""
    return Model(
        kind.model_name, CONTROLLER, kind.fmu_description, kind.parameter_groups, kind.variables, None, kind.core_modules, kind
    )


_WHAT = {
    "roll": "roll angle",
    "pitch": "pitch angle",
    "yaw": "yaw angle",
    "p": "body rate p",
    "q": "body rate q",
    "r": "body rate r",
}


def _channel_unit(c: str) -> str:
    return "rad" if c in sensor.ANGLES else "rad/s"


TORQUES = ("tau_x", "tau_y", "tau_z")

QUADROTOR_PLANT = Model(
    "QuadrotorPlant",
    PLANT,
    "Quadrotor rigid-body attitude dynamics (paper eqs. (1)-(2)) with an inertia switch at t_switch (eq. (40)) and "
    "external disturbance torques D(t); RK4 with the torque held over a step",
    (quadrotor.PlantParams,),
    (
        *(inp(name, "N.m", f"control torque about body {name[-1]}, held over the step") for name in TORQUES),
        *(
            out(name, "rad", f"{what} (Euler angle, state)")
            for name, what in (("roll", "roll angle phi"), ("pitch", "pitch angle theta"), ("yaw", "yaw angle psi"))
        ),
        *(out(name, "rad/s", f"body rate {name} (state)") for name in ("p", "q", "r")),
        *(out(f"J_{a}", "kg.m2", f"true inertia J_{a} (truth)") for a in "xyz"),
        *(out(f"theta_true_{a}", "1", f"true theta_{a} = 1/J_{a} - 1 (truth)") for a in "xyz"),
        *(out(f"D_{a}", "N.m", f"disturbance torque D_{a}(t) (truth)") for a in "xyz"),
        *(
            out(
                f"G1_true_{a}",
                "rad/s2",
                f"true lumped term G1_{a} = [dR/dt Omega + R J^-1(-Omega x J Omega + D) + (R - I) tau]_{a} (truth)",
                depends=TORQUES,
            )
            for a in "xyz"
        ),
        PARAMETERS,
    ),
    quadrotor.start,
    ("plant_models.quadrotor",),
)

ATTITUDE_REFERENCE = Model(
    "AttitudeReference",
    REFERENCE,
    "Attitude reference: sine (default, 0.2 sin(0.5 t) rad on every axis, the paper scenario's assumption), constant or "
    "quintic smoothed step; angle, rate and acceleration",
    (reference.ReferenceParams,),
    (
        *(out(f"{a}_ref", "rad", f"reference {a} angle") for a in reference.AXES),
        *(out(f"{a}_ref_dot", "rad/s", f"first time derivative of the reference {a} angle") for a in reference.AXES),
        *(out(f"{a}_ref_ddot", "rad/s2", f"second time derivative of the reference {a} angle") for a in reference.AXES),
        PARAMETERS,
    ),
    reference.ReferenceCore,
    ("plant_models.reference",),
)

SENSOR_MODEL = Model(
    "SensorModel",
    SENSOR,
    "Attitude and body-rate sensor: white noise, constant bias, bias random walk (counter-based, seeded), quantisation, "
    "first-order low-pass and a delay of n samples per channel; every default passes through",
    (sensor.SensorParams,),
    (
        *(inp(c, _channel_unit(c), f"true {_WHAT[c]} (from the plant)") for c in sensor.CHANNELS),
        *(
            out(
                f"{c}_meas",
                _channel_unit(c),
                f"measured {_WHAT[c]}, sample of the start of the step (to the controller's input {c})",
                signal=c,
            )
            for c in sensor.CHANNELS
        ),
        PARAMETERS,
    ),
    sensor.SensorCore,
    ("plant_models.sensor", "plant_models.noise"),
)

ACTUATOR_MODEL = Model(
    "ActuatorModel",
    ACTUATOR,
    "Torque actuator: a delay of n samples, saturation, first-order motor lag and rate limit per axis; outputs the "
    "applied torque; every default passes the command through",
    (actuator.ActuatorParams,),
    (
        *(
            inp(f"tau_cmd_{a}", "N.m", f"commanded torque about body {a} (from the controller's tau_{a})", signal=f"tau_{a}")
            for a in actuator.AXES
        ),
        *(
            out(
                f"tau_applied_{a}",
                "N.m",
                f"torque applied about body {a}, held over the step (to the plant's tau_{a})",
                signal=f"tau_{a}",
            )
            for a in actuator.AXES
        ),
        PARAMETERS,
    ),
    actuator.ActuatorCore,
    ("plant_models.actuator",),
)

# -- the realistic loop (docs/realistic.md) ------------------------------------------------------------------------

ROTORS = ("1", "2", "3", "4")
_EULER = (("roll", "roll angle phi"), ("pitch", "pitch angle theta"), ("yaw", "yaw angle psi"))

MULTIROTOR_PLANT = Model(
    "MultirotorPlant",
    PLANT,
    "Multirotor on an attitude stand, in quaternions: four rotors (thrust k_f w^2, reaction torque k_m w^2, X or +) with "
    "first-order motors and speed limits, gyroscopic torque and a rotor fault; the paper's inertia switch and "
    "disturbance; Euler angles and body rates with QuadrotorPlant's names",
    (multirotor.MultirotorParams,),
    (
        *(inp(f"w_cmd_{i}", "rad/s", f"speed command of rotor {i} (from the mixer), held over the step") for i in ROTORS),
        *(out(name, "rad", f"{what} of the attitude quaternion (the yaw unwrapped)") for name, what in _EULER),
        *(out(name, "rad/s", f"body rate {name} (state)") for name in ("p", "q", "r")),
        *(out(f"quat_{c}", "1", f"attitude quaternion, component {c} (body to world; state)") for c in "wxyz"),
        *(out(f"w_{i}", "rad/s", f"speed of rotor {i} (state)") for i in ROTORS),
        out("thrust", "N", "total thrust of the rotors (taken by the stand)"),
        *(out(f"tau_rotor_{a}", "N.m", f"torque the rotors apply about body {a}") for a in "xyz"),
        *(out(f"J_{a}", "kg.m2", f"true inertia J_{a} (truth)") for a in "xyz"),
        *(out(f"theta_true_{a}", "1", f"true theta_{a} = 1/J_{a} - 1 (truth)") for a in "xyz"),
        *(out(f"D_{a}", "N.m", f"disturbance torque D_{a}(t) (truth)") for a in "xyz"),
        PARAMETERS,
    ),
    multirotor.start,
    ("plant_models.multirotor", "plant_models.rotors", "plant_models.rotation"),
)

ROTOR_MIXER = Model(
    "RotorMixer",
    MIXER,
    "Rotor mixer: the controller's torque and a collective thrust to four rotor speed commands by the inverse "
    "allocation, desaturated roll and pitch first, then yaw, then thrust; a command delay; the delivered torque from the "
    "measured rotor speeds (ESC telemetry)",
    (mixer.MixerParams,),
    (
        *(
            inp(f"tau_cmd_{a}", "N.m", f"commanded torque about body {a} (from the controller's tau_{a})", signal=f"tau_{a}")
            for a in "xyz"
        ),
        inp("thrust_cmd", "N", "collective thrust command (read when thrust_source = 1)", optional=True),
        *(inp(f"w_{i}", "rad/s", f"measured speed of rotor {i} (from the plant)") for i in ROTORS),
        *(out(f"w_cmd_{i}", "rad/s", f"speed command of rotor {i} (to the plant), after the delay") for i in ROTORS),
        *(out(f"tau_applied_{a}", "N.m", f"torque the rotors deliver about body {a}, from the measured speeds") for a in "xyz"),
        out("thrust_applied", "N", "thrust the rotors deliver, from the measured speeds"),
        out("saturated", "1", "1 in a step where the desaturation changed the command, else 0"),
        PARAMETERS,
    ),
    mixer.MixerCore,
    ("plant_models.mixer", "plant_models.rotors"),
)

IMU_MODEL = Model(
    "ImuModel",
    IMU,
    "IMU on the attitude stand: gyroscope and accelerometer with noise density, bias instability, random walk, constant "
    "bias, scale factor, misalignment, output low-pass and sample rate (counter-based noise, seeded), and a heading aid; "
    "every default is a perfect IMU",
    (imu.ImuParams,),
    (
        *(inp(name, "rad/s", f"true body rate {name} (from the plant)") for name in ("p", "q", "r")),
        *(inp(f"quat_{c}", "1", f"true attitude quaternion, component {c} (from the plant)") for c in "wxyz"),
        *(out(f"gyro_{a}", "rad/s", f"gyroscope about body {a}, held between samples") for a in "xyz"),
        *(out(f"acc_{a}", "m/s2", f"accelerometer (specific force) along body {a}, held between samples") for a in "xyz"),
        out("heading", "rad", "heading aid: the yaw with its bias and noise, in [-pi, pi)"),
        PARAMETERS,
    ),
    imu.ImuCore,
    ("plant_models.imu", "plant_models.noise"),
)

ATTITUDE_ESTIMATOR = Model(
    "AttitudeEstimator",
    ESTIMATOR,
    "Attitude estimator: Mahony, Hamel and Pflimlin's explicit complementary filter on SO(3) with gyro bias estimation, "
    "fusing gyroscope, accelerometer and a heading aid; mode 1 bypasses it to the true attitude",
    (attitude_estimator.EstimatorParams,),
    (
        *(inp(f"gyro_{a}", "rad/s", f"gyroscope about body {a} (from the IMU)") for a in "xyz"),
        *(inp(f"acc_{a}", "m/s2", f"accelerometer along body {a} (from the IMU)") for a in "xyz"),
        inp("heading", "rad", "heading aid (from the IMU)"),
        *(
            inp(f"{a}_true", "rad", f"true {a} angle (from the plant; read in mode 1)", signal=a, optional=True)
            for a in ("roll", "pitch", "yaw")
        ),
        *(out(name, "rad", f"{what} for the controller: the estimate (mode 0) or the truth (mode 1)") for name, what in _EULER),
        *(
            out(name, "rad/s", f"body rate {name} for the controller: the gyro minus its bias estimate (mode 0) or the gyro")
            for name in ("p", "q", "r")
        ),
        *(out(f"{a}_hat", "rad", f"the filter's estimate of the {a} angle") for a in ("roll", "pitch", "yaw")),
        *(
            out(f"bias_{a}", "rad/s", f"the gyro bias estimate about body {a} the published rates were corrected with")
            for a in "xyz"
        ),
        PARAMETERS,
    ),
    attitude_estimator.EstimatorCore,
    ("plant_models.attitude_estimator", "plant_models.rotation"),
)


# Every FMU, in build order: the plant, the reference, the registered controllers, the sensor, the actuator.
MODELS: dict[str, Model] = {
    m.model_name: m
    for m in (
        QUADROTOR_PLANT,
        ATTITUDE_REFERENCE,
        *(controller_model(kind) for kind in CONTROLLERS.values()),
        SENSOR_MODEL,
        ACTUATOR_MODEL,
        MULTIROTOR_PLANT,
        ROTOR_MIXER,
        IMU_MODEL,
        ATTITUDE_ESTIMATOR,
    )
}


def _roles() -> dict[str, Role]:
    """Every role, by name: the five of the paper's loop, then those the entries add (each named once)."""
    roles = {r.name: r for r in (PLANT, CONTROLLER, REFERENCE, SENSOR, ACTUATOR, IMU, ESTIMATOR, MIXER)}
    for m in MODELS.values():
        if roles.setdefault(m.role.name, m.role) != m.role:
            raise ValueError(f"{m.model_name}: role {m.role.name!r} differs from the role of that name: {roles[m.role.name]}")
    return roles


ROLES: dict[str, Role] = _roles()
