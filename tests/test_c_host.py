"""A plain C host (tests/c_host/host.c) runs the closed loop through the FMI C API, with the documented
recipe for Python FMUs, and reproduces our master's Gauss-Seidel run bit for bit (integration tier)."""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
import pythonfmu

from quadcosim.cosim import scenario as S

ROOT = Path(__file__).resolve().parent.parent
HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "host.c"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"  # fmi2FunctionTypes.h, fmi2TypesPlatform.h
MODELS = ("QuadrotorPlant", "AttitudeReference", "AdaptiveUSDEController")  # plant, reference, controller
pytestmark = pytest.mark.integration


def libpython() -> Path:
    """The shared libpython of the interpreter the FMUs run in (sysconfig LIBDIR / LDLIBRARY)."""
    return Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")


def host_environment() -> dict[str, str]:
    """The recipe: PYTHONHOME = the interpreter's prefix, PYTHONPATH = the site-packages holding pythonfmu."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONHOME"] = sys.base_prefix
    env["PYTHONPATH"] = str(Path(pythonfmu.__file__).resolve().parent.parent)
    return env


@pytest.fixture(scope="module")
def host(fmu_dir, tmp_path_factory):
    """The C host compiled with gcc against FMPy's FMI 2.0 headers, and the three FMUs extracted for it."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found")
    if not libpython().is_file() or not str(libpython()).endswith(".so"):
        pytest.skip(f"{libpython()}: this Python has no shared libpython, which a non-Python host needs")
    tmp = tmp_path_factory.mktemp("c_host")
    exe = tmp / "host"
    subprocess.run(
        [gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{FMI_HEADERS}", str(HOST_SOURCE), "-o", str(exe), "-ldl"],
        check=True,
        capture_output=True,
        text=True,
    )
    dirs = []
    for model in MODELS:
        d = tmp / model
        with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as zf:
            zf.extractall(d)
        (d / "binaries" / "linux64" / f"{model}.so").chmod(0o755)
        dirs.append(str(d))
    return exe, dirs, tmp


def run_host(host, stop: float, out: Path, lib: Path | None = None, env: dict | None = None):
    exe, dirs, _ = host
    return subprocess.run(
        [str(exe), "--libpython", str(lib or libpython()), *dirs, repr(stop), "0.001", str(out)],
        env=env or host_environment(),
        capture_output=True,
        text=True,
        timeout=600,
    )


def read_host_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = next(rows)
        data = np.array([[float(x) for x in row] for row in rows])
    return header, data


@pytest.mark.parametrize("stop", [0.5, pytest.param(42.0, marks=pytest.mark.slow)])
def test_c_host_reproduces_the_gauss_seidel_master_bit_for_bit(host, fmu_dir, stop):
    """The C host's closed loop (to 0.5 s, and to 42 s past the inertia switch) equals our Gauss-Seidel master exactly."""
    out = host[2] / f"host_{stop:g}.csv"
    proc = run_host(host, stop, out)
    assert proc.returncode == 0, proc.stderr
    header, data = read_host_csv(out)
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir).with_settings(stop=stop, algorithm="gauss-seidel")
    r = sc.master().run()
    assert r.error is None and data.shape == (r.rows, 1 + len(r.columns))
    assert np.array_equal(data[:, 0], r.time)
    assert set(header[1:]) == {c.name for c in r.columns}
    for j, c in enumerate(r.columns):
        assert np.array_equal(data[:, header.index(c.name)], r.data[:, j]), c.name


def test_without_libpython_preloaded_the_fmu_binary_does_not_load(host, tmp_path):
    """Preloading another library instead of libpython leaves the FMU binary's Python symbols unresolved."""
    proc = run_host(host, 0.01, tmp_path / "x.csv", lib=Path("libm.so.6"))
    assert proc.returncode == 1
    assert re.search(r"undefined symbol: _?Py", proc.stderr), proc.stderr
    assert not (tmp_path / "x.csv").exists()


def test_without_pythonfmu_on_the_path_instantiation_fails(host, tmp_path):
    """Without PYTHONPATH to the site-packages holding pythonfmu, fmi2Instantiate fails and says why."""
    env = host_environment()
    del env["PYTHONPATH"]
    # The embedded interpreter locates itself by looking up `python3` on PATH, so an activated virtual
    # environment would lend it its site-packages: take PATH and VIRTUAL_ENV out of the picture.
    env.pop("VIRTUAL_ENV", None)
    env["PATH"] = os.defpath
    proc = run_host(host, 0.01, tmp_path / "x.csv", env=env)
    assert proc.returncode == 1
    assert "No module named 'pythonfmu'" in proc.stderr and "fmi2Instantiate failed" in proc.stderr


def test_ld_preload_is_an_alternative_to_the_dlopen(host, tmp_path):
    """For a tool that cannot be changed, LD_PRELOAD=libpython gives the same run as the host's own RTLD_GLOBAL dlopen."""
    env = host_environment() | {"LD_PRELOAD": str(libpython())}
    proc = run_host(host, 0.05, tmp_path / "preloaded.csv", lib=Path("libm.so.6"), env=env)
    assert proc.returncode == 0, proc.stderr
    reference = run_host(host, 0.05, tmp_path / "dlopened.csv")
    assert reference.returncode == 0, reference.stderr
    assert (tmp_path / "preloaded.csv").read_bytes() == (tmp_path / "dlopened.csv").read_bytes()
