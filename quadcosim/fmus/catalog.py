"""The FMUs of this project by name: the slave script each is built from and the role it plays in a scenario.

Plain data with no build dependencies (no pythonfmu), so that loading a scenario needs nothing more.
The controllers come from the registry, fmu_src/control/controllers.py.
"""

from __future__ import annotations

from pathlib import Path

from fmu_src.control.controllers import CONTROLLERS

ROOT = Path(__file__).resolve().parent.parent.parent  # the repository (source checkout)
FMU_DIR = ROOT / "build" / "fmus"  # where `python build_fmu.py` puts them

PLANT, REFERENCE = "QuadrotorPlant", "AttitudeReference"

# Model name -> slave script (relative to the repository root).
MODELS: dict[str, str] = {
    PLANT: "plant_models/QuadrotorPlant.py",
    REFERENCE: "plant_models/AttitudeReference.py",
    **{model: f"fmu_src/{model}.py" for model in CONTROLLERS},
}

# Model name -> its role in a scenario (plant, controller or reference).
ROLES: dict[str, str] = {PLANT: "plant", REFERENCE: "reference", **{model: "controller" for model in CONTROLLERS}}


def fmu_path(model: str, fmu_dir: Path | None = None) -> Path:
    """The built FMU of `model` in `fmu_dir` (default: build/fmus)."""
    return (fmu_dir or FMU_DIR) / f"{model}.fmu"
