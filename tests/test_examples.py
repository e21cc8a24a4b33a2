"""What the README shows a newcomer: one controller FMU in their own loop (Python and native FMU; examples/own_plant_loop.py
run as a user runs it, from outside the project, for every controller and a user's FMU), `quadcosim --version`."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.fmus.native import build_native

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))
from own_plant_loop import run  # noqa: E402

pytestmark = pytest.mark.integration


def test_own_plant_loop_tracks_with_either_fmu(fmu_dir: Path, tmp_path: Path) -> None:
    """The example's loop tracks to within 0.1 deg per axis, and the native FMU gives the Python FMU's doubles."""
    python_fmu = fmu_dir / "AdaptiveUSDEController.fmu"
    native_fmu = build_native("AdaptiveUSDEController", 2, tmp_path, python_fmu, cross=False)
    err_python = run(str(python_fmu), seconds=10.0)
    err_native = run(str(native_fmu), seconds=10.0)
    assert all(abs(math.degrees(e)) < 0.1 for e in err_python), err_python
    assert err_native == err_python


EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "own_plant_loop.py"


def _example(cwd: Path, native_dir: Path, *args: str) -> subprocess.CompletedProcess:
    """`python examples/own_plant_loop.py ARGS` run in `cwd` (outside the project), the session's native FMUs found as
    an installation finds them (QUADCOSIM_NATIVE_DIR)."""
    env = {**os.environ, "QUADCOSIM_NATIVE_DIR": str(native_dir)}
    return subprocess.run([sys.executable, str(EXAMPLE), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("model", [None, *CONTROLLERS, "user"])
def test_the_example_script_runs_from_outside_the_project(native_dir: Path, tmp_path: Path, model: str | None) -> None:
    """examples/own_plant_loop.py run from an empty folder outside the project, with no argument (its default FMU), with
    each registered controller's native FMU, and with a user's FMU (a copy under another name): exit 0 and an attitude
    error below 0.2 deg per axis after 10 s (PX4's cascade at its defaults: finite, and not tracking, as documented)."""
    args: list[str] = []
    if model == "user":
        shutil.copyfile(native_dir / "fmi2" / "ESOController.fmu", tmp_path / "Mine.fmu")
        args = [str(tmp_path / "Mine.fmu")]
    elif model is not None:
        args = [str(native_dir / "fmi2" / f"{model}.fmu")]
    proc = _example(tmp_path, native_dir, *args)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    errors = [float(x) for x in proc.stdout.split(":", 1)[1].split(",")]
    if model == "CascadePIDController":  # PX4's defaults, scaled, do not fly this vehicle (docs/flying.md): it runs
        assert len(errors) == 3 and all(math.isfinite(e) for e in errors) and max(map(abs, errors)) > 0.2, proc.stdout
        return
    assert len(errors) == 3 and all(abs(e) < 0.2 for e in errors), proc.stdout


def test_the_example_script_names_a_missing_fmu_in_one_line(native_dir: Path, tmp_path: Path) -> None:
    """examples/own_plant_loop.py with an FMU that is not there: a non-zero exit and one line naming it, no traceback."""
    proc = _example(tmp_path, native_dir, str(tmp_path / "Nothing.fmu"))
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode != 0 and len(lines) == 1 and "Nothing.fmu not found" in lines[0], proc.stderr


def test_version_option_prints_the_package_version(capsys) -> None:
    """`quadcosim --version` prints the installed package's version and exits 0."""
    from quadcosim import __version__
    from quadcosim.cli import main

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"quadcosim {__version__}"
