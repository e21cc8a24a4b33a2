"""What the README shows a newcomer: one controller FMU in their own loop (Python and native FMU), `quadcosim --version`."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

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


def test_version_option_prints_the_package_version(capsys) -> None:
    """`quadcosim --version` prints the installed package's version and exits 0."""
    from quadcosim import __version__
    from quadcosim.cli import main

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"quadcosim {__version__}"
