"""The FMUs of this project by name: the slave script each is built from and the role it plays in a scenario.

Plain data with no build dependencies (no pythonfmu), so that loading a scenario needs nothing more.
The controllers come from the registry, fmu_src/control/controllers.py.
"""

from __future__ import annotations

from pathlib import Path

from fmu_src.control.backstepping import APPLIED_TORQUE_INPUTS
from fmu_src.control.controllers import CONTROLLERS
from plant_models.actuator import ActuatorParams
from plant_models.quadrotor import PlantParams
from plant_models.reference import ReferenceParams
from plant_models.sensor import SensorParams

ROOT = Path(__file__).resolve().parent.parent.parent  # the repository (source checkout)
FMU_DIR = ROOT / "build" / "fmus"  # where `python build_fmu.py` puts them
NATIVE_DIR = ROOT / "build" / "fmus-native"  # the native (C) FMUs: fmi2/<Model>.fmu and fmi3/<Model>.fmu

# The implementations a scenario can run (`[scenario] fmus`, `--fmus`): kind -> folder under the project.
FMU_KINDS: dict[str, str] = {
    "python": "build/fmus",
    "native-fmi2": "build/fmus-native/fmi2",
    "native-fmi3": "build/fmus-native/fmi3",
    # processor in the loop (fmus/target/pil.py): the controllers computed by their firmware under QEMU, the other
    # models native FMI 2 (python build_fmu.py --pil TARGET)
    "pil-cortex-m7": "build/fmus-pil/cortex-m7",
    "pil-cortex-m4f": "build/fmus-pil/cortex-m4f",
    "pil-aarch64-linux": "build/fmus-pil/aarch64-linux",
}
DEFAULT_KIND = "python"

PLANT, REFERENCE = "QuadrotorPlant", "AttitudeReference"
SENSOR, ACTUATOR = "SensorModel", "ActuatorModel"

# The hand-written slave scripts (relative to the repository root). A controller's is written from its registry
# entry at build time (fmus/python.py: the shared fmu_src/controller_slave.py under the model's name).
SLAVE_SCRIPTS: dict[str, str] = {
    PLANT: "plant_models/QuadrotorPlant.py",
    REFERENCE: "plant_models/AttitudeReference.py",
    SENSOR: "plant_models/SensorModel.py",
    ACTUATOR: "plant_models/ActuatorModel.py",
}

# Every model, in build order: the plant, the reference, the registered controllers, the sensor, the actuator.
MODELS: tuple[str, ...] = (PLANT, REFERENCE, *CONTROLLERS, SENSOR, ACTUATOR)

# Model name -> its role in a scenario (plant, controller, reference, sensor or actuator).
ROLES: dict[str, str] = {
    PLANT: "plant",
    REFERENCE: "reference",
    **{model: "controller" for model in CONTROLLERS},
    SENSOR: "sensor",
    ACTUATOR: "actuator",
}

# Model name -> the core modules whose docstrings state its equations (a controller's come from its registry entry).
CORE_MODULES: dict[str, tuple[str, ...]] = {
    PLANT: ("plant_models.quadrotor",),
    REFERENCE: ("plant_models.reference",),
    SENSOR: ("plant_models.sensor", "plant_models.noise"),
    ACTUATOR: ("plant_models.actuator",),
}

# Model name -> inputs a scenario may leave unconnected: a controller's applied torque, read only when its
# parameter tau_source is 1 (fmu_src/control/backstepping.py).
OPTIONAL_INPUTS: dict[str, tuple[str, ...]] = {model: APPLIED_TORQUE_INPUTS for model in CONTROLLERS}


def kind_dir(kind: str, root: Path | None = None) -> Path:
    """The folder of the FMUs of implementation `kind` (one of FMU_KINDS) under `root` (default: this repository)."""
    if kind not in FMU_KINDS:
        raise ValueError(f"FMU kind {kind!r}: must be one of {', '.join(FMU_KINDS)}")
    return (root or ROOT) / FMU_KINDS[kind]


def fmu_path(model: str, fmu_dir: Path | None = None) -> Path:
    """The built FMU of `model` in `fmu_dir` (default: build/fmus)."""
    return (fmu_dir or FMU_DIR) / f"{model}.fmu"


def parameter_groups(model: str) -> tuple[type, ...]:
    """The parameter dataclasses of a model, in FMU order (a controller's: ControllerKind.parameter_groups)."""
    if model in CONTROLLERS:
        return CONTROLLERS[model].parameter_groups
    return {PLANT: (PlantParams,), REFERENCE: (ReferenceParams,), SENSOR: (SensorParams,), ACTUATOR: (ActuatorParams,)}.get(
        model, ()
    )
