"""The recipe for a model of a new role (docs/architecture.md, native/README.md) works as written: in a copy of the
project, a Python core, its C core and one registry entry make a first-order torque filter between the controller and
the plant, whose Python and native FMUs build, validate, join the standard wiring and close the loop with the same bits;
a C core that lacks a function of the model contract, or is missing, is refused by name."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from .recipe import copy_project, native_build_error, python

pytestmark = pytest.mark.integration

RECIPE = Path(__file__).resolve().parent / "new_role"
IMPORT = "from . import actuator, attitude_estimator, imu, mixer, multirotor, quadrotor, reference, sensor\n"


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    """A copy of the project with the recipe: the Python core in plant_models/, the C core in native/src/core/, the entry
    (and its core's import) in the registry of every FMU."""
    files = {RECIPE / "torque_filter.py": "plant_models/torque_filter.py", RECIPE / "check.py": "check.py"}
    files |= {RECIPE / n: f"native/src/core/{n}" for n in ("qc_torque_filter.h", "qc_torque_filter.c")}
    imports = (IMPORT, IMPORT.replace("sensor\n", "sensor, torque_filter\n"))
    dest = tmp_path_factory.mktemp("recipe") / "project"
    return copy_project(dest, files, "plant_models/registry.py", RECIPE / "registry_entry.txt", imports)


def test_a_model_of_a_new_role_is_two_cores_and_a_registry_entry(project: Path) -> None:
    """TorqueFilter, added by the recipe alone, builds as a Python FMU and as native FMI 2 and FMI 3 FMUs (each validated
    by the build); the standard wiring puts it between the controller and the plant (its role's place in the
    Gauss-Seidel order and its variables' signals); it changes the loop, and 2 s of the paper scenario give every
    signal bit for bit the same in all three forms."""
    run = python(project, "check.py", "2.0")
    assert run.returncode == 0, run.stderr[-3000:]
    result = json.loads(run.stdout.strip().splitlines()[-1])
    wired = [f"controller.tau_{a} -> filter.u_{a}" for a in "xyz"] + [f"filter.y_{a} -> plant.tau_{a}" for a in "xyz"]
    assert result == {
        "rows": 2000,
        "finite": True,
        "wired": wired,
        "filter_changes_the_loop": True,
        "fmi2_equal": True,
        "fmi3_equal": True,
    }


def test_a_core_without_a_contract_function_is_refused_by_name(project: Path) -> None:
    """Removing qc_torque_filter_check from the C core: the build stops, naming the function, the model contract and the
    file it belongs in, instead of an FMU that fails later."""
    core = project / "native" / "src" / "core" / "qc_torque_filter.c"
    text = core.read_text()
    core.write_text(text[: text.index("int qc_torque_filter_check")])
    try:
        out = native_build_error(project, "TorqueFilter")
    finally:
        core.write_text(text)
    assert "lacks qc_torque_filter_check (the model contract's check)" in out, out
    assert "native/src/core/qc_torque_filter.c" in out and "native/README.md" in out, out


def test_a_model_without_a_c_core_has_no_native_form_and_says_which_file(project: Path) -> None:
    """No qc_torque_filter.h (the C core not written yet): the Python FMU still builds; the native build names the
    Python core, the header it needs and the contract."""
    header = project / "native" / "src" / "core" / "qc_torque_filter.h"
    text = header.read_text()
    header.unlink()
    try:
        out = native_build_error(project, "TorqueFilter")
    finally:
        header.write_text(text)
    assert "no C core for its Python core plant_models.torque_filter" in out, out
    assert "native/src/core/qc_torque_filter.h is missing" in out and "the model contract" in out, out
