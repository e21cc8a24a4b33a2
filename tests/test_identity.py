"""Build identity: FMUs from different sources loaded in one process each run their own bundled code, and
the bundle's names and the GUID follow the content, not the build folder (integration tier)."""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.fmus.python import build_one

from .fmi_helpers import Driven
from .test_fmu_quality import H, controller_inputs, core_args

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.integration
MODEL = "AdaptiveUSDEController"
DEFAULT_LINE = 'k_Omega: float = par(10.0, "1/s"'


def copy_sources(dest: Path, k_omega: float | None = None) -> Path:
    """A copy of the FMU sources; with `k_omega`, the backstepping default k_Omega changed to it."""
    for pkg in ("fmu_src", "plant_models"):
        shutil.copytree(ROOT / pkg, dest / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    if k_omega is not None:
        path = dest / "fmu_src" / "control" / "backstepping.py"
        text = path.read_text()
        assert DEFAULT_LINE in text
        path.write_text(text.replace(DEFAULT_LINE, DEFAULT_LINE.replace("10.0", repr(k_omega))))
    return dest


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """The controller built from this repository, from an identical copy, and from a copy with k_Omega = 12."""
    tmp = tmp_path_factory.mktemp("identity")
    same = copy_sources(tmp / "same_src")
    changed = copy_sources(tmp / "changed_src", k_omega=12.0)
    return {
        "repo": build_one(MODEL, tmp / "repo"),
        "same": build_one(MODEL, tmp / "same", source_root=same),
        "changed": build_one(MODEL, tmp / "changed", source_root=changed),
    }


def run_tau(fmu: Path, name: str, n: int = 80) -> tuple[float, list[tuple[float, ...]]]:
    d = Driven(fmu, name)
    try:
        k_omega = d.get("k_Omega")[0]
        taus = []
        for k in range(n):
            for var, value in controller_inputs(k).items():
                d.set(var, value)
            d.slave.doStep(k * H, H)
            taus.append(tuple(d.get("tau_x", "tau_y", "tau_z")))
        return k_omega, taus
    finally:
        d.free()


def core_tau(values: dict[str, float], n: int = 80) -> list[tuple[float, ...]]:
    ctrl = CONTROLLERS[MODEL].build(values)
    return [ctrl.step(k * H, H, *core_args(controller_inputs(k))) for k in range(n)]


def test_two_different_builds_in_one_process_each_run_their_own_code(builds):
    """Instances of the original and of the changed build, loaded in one process in either order, keep their own code."""
    a_gain, a = run_tau(builds["repo"].path, "first")
    b_gain, b = run_tau(builds["changed"].path, "second")
    a2_gain, a2 = run_tau(builds["repo"].path, "third")
    assert (a_gain, b_gain, a2_gain) == (10.0, 12.0, 10.0)
    assert a == a2 == core_tau({})
    assert b == core_tau({"k_Omega": 12.0})
    assert a != b


def test_identity_and_guid_follow_the_content(builds):
    """An identical copy of the sources gives the same bytes, GUID and names; one changed default gives new ones."""
    repo, same, changed = builds["repo"], builds["same"], builds["changed"]
    assert same.path.read_bytes() == repo.path.read_bytes()
    assert (same.guid, same.identity) == (repo.guid, repo.identity)
    assert changed.guid != repo.guid and changed.identity != repo.identity
    names = {}
    for key, b in builds.items():
        with zipfile.ZipFile(b.path) as zf:
            module = zf.read("resources/slavemodule.txt").decode().strip()
            packages = {n.split("/")[1] for n in zf.namelist() if n.startswith("resources/qc_")}
            guid = ET.fromstring(zf.read("modelDescription.xml")).get("guid")
        assert module == f"{MODEL}_{b.identity}"
        assert packages == {f"qc_{b.identity}"}
        assert guid == b.guid
        names[key] = module
    assert names["changed"] != names["repo"]


def test_bundled_code_never_imports_the_installed_packages(builds):
    """Every bundled module imports the core through its own qc_<identity> package, never fmu_src or plant_models."""
    b = builds["repo"]
    with zipfile.ZipFile(b.path) as zf:
        sources = {n: zf.read(n).decode() for n in zf.namelist() if n.endswith(".py")}
    assert len(sources) > 10
    for name, text in sources.items():
        for line in re.findall(r"^\s*(?:from|import) (\S+)", text, flags=re.M):
            top = line.split(".")[0]
            assert top not in ("fmu_src", "plant_models"), (name, line)
    slave = sources[f"resources/{MODEL}_{b.identity}.py"]
    assert f"qc_{b.identity}.fmu_src.controller_slave" in slave
