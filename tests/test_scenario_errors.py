"""Malformed scenario files: exit status 2 and one clear message naming file, key and what is allowed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from quadcosim.cli import main

GOOD = """
[scenario]
name = "t"
stop = 0.01
step = 0.001

[components.plant]
fmu = "QuadrotorPlant"

[components.reference]
fmu = "AttitudeReference"

[components.controller]
fmu = "AdaptiveUSDEController"
"""

CASES = {
    "unknown top key": (GOOD + "\n[extra]\nx = 1\n", "extra", "unknown key"),
    "unknown scenario key": (GOOD.replace('name = "t"', 'name = "t"\nstpo = 3.0'), "scenario.stpo", "allowed:"),
    "wrong type": (GOOD.replace("stop = 0.01", 'stop = "long"'), "scenario.stop", "expected a number"),
    "negative step": (GOOD.replace("step = 0.001", "step = -0.001"), "scenario.step", "must be > 0"),
    "stop before start": (GOOD.replace("stop = 0.01", "stop = 0.0"), "scenario.stop", "greater than start"),
    "bad algorithm": (
        GOOD.replace('name = "t"', 'name = "t"\nalgorithm = "newton"'),
        "scenario.algorithm",
        "gauss-seidel, jacobi",
    ),
    "unknown model": (GOOD.replace('fmu = "AttitudeReference"', 'fmu = "Attitude"'), "components.reference.fmu", "unknown model"),
    "missing fmu file": (
        GOOD.replace('fmu = "QuadrotorPlant"', 'fmu = "nowhere/Plant.fmu"'),
        "components.plant.fmu",
        "not found",
    ),
    "unknown parameter": (GOOD + "parameters = { Gama = 5.0 }\n", "components.controller.parameters.Gama", "no parameter 'Gama'"),
    "parameter out of range": (
        GOOD + "parameters = { k = -0.01 }\n",
        "components.controller.parameters.k",
        "outside the allowed range",
    ),
    "parameter wrong type": (
        GOOD + 'parameters = { Gamma = "fast" }\n',
        "components.controller.parameters.Gamma",
        "expected a number",
    ),
    "theta bounds crossed": (GOOD + "parameters = { theta_min_x = 11.0 }\n", "theta_min_x", "must be below theta_max_x"),
    "integer parameter": (
        GOOD.replace('fmu = "QuadrotorPlant"', 'fmu = "QuadrotorPlant"\nparameters = { substeps = 1.5 }'),
        "components.plant.parameters.substeps",
        "expected an integer",
    ),
    "bad connection": (
        'connections = [{ from = "plant.rol", to = "controller.roll" }]\n' + GOOD,
        "connections[0].from",
        "has no output",
    ),
    "not toml": ("[scenario\nname = 1", "", "not valid TOML"),
}


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("case", list(CASES))
def test_malformed_scenario_exits_2_with_one_message(case, tmp_path, fmu_dir, capsys):
    """Each kind of mistake gives exit status 2 and one line naming the file and the key, no traceback."""
    text, key, needle = CASES[case]
    path = _write(tmp_path, text)
    code = main(["run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert str(path) in err and key in err and needle in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_missing_scenario_file(tmp_path, capsys):
    """A scenario path that does not exist gives exit status 2 and says so."""
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_installed_command_prints_no_traceback(tmp_path, fmu_dir):
    """The console entry point turns a bad scenario into status 2 and a single message on stderr."""
    path = _write(tmp_path, GOOD.replace("stop = 0.01", "stop = [1]"))
    proc = subprocess.run(
        [sys.executable, "-m", "quadcosim.cli", "run", str(path), "--fmu-dir", str(fmu_dir)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "scenario.stop" in proc.stderr
