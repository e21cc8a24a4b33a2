"""Trajectories of the current code equal the golden trajectories recorded before the speed work (issue 5).

The golden files in tests/golden/ were recorded with the code of commit a06b2bc (before any
optimisation) through `quadcosim.master.Master`: every 10th row of the record (time and every output
of every FMU). Regenerate them only on purpose:

    .venv/bin/python tests/test_equivalence.py --record [--fmu-dir DIR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "golden"
EVERY = 10  # rows kept in the golden files
TOL = 1e-12  # absolute and relative

# name -> (controller model, algorithm, stop time in s)
CASES: dict[str, tuple[str, str, float]] = {
    "adaptive_usde_gs_80s": ("AdaptiveUSDEController", "gauss-seidel", 80.0),
    "adaptive_gs_10s": ("AdaptiveController", "gauss-seidel", 10.0),
    "usde_gs_10s": ("USDEController", "gauss-seidel", 10.0),
    "eso_gs_10s": ("ESOController", "gauss-seidel", 10.0),
    "rbfnn_gs_10s": ("RBFNNController", "gauss-seidel", 10.0),
    "adaptive_usde_jacobi_10s": ("AdaptiveUSDEController", "jacobi", 10.0),
}


def case_scenario(name: str, fmu_dir: Path):
    """The paper scenario with the case's controller, algorithm and stop time, FMUs from `fmu_dir`."""
    from quadcosim import scenario as S

    model, algorithm, stop = CASES[name]
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir)
    sc = sc.with_settings(stop=stop, algorithm=algorithm)
    ctrl = sc.controller
    ctrl.model = model
    ctrl.fmu = fmu_dir / f"{model}.fmu"
    return sc


def simulate(name: str, fmu_dir: Path) -> dict[str, np.ndarray]:
    """Run one case through the master; every EVERY-th row of the record, with the column names."""
    result = case_scenario(name, fmu_dir).master().run(keep=True)
    assert result.error is None, result.error
    return {
        "columns": np.array([c.name for c in result.columns]),
        "time": result.time[::EVERY].copy(),
        "data": result.data[::EVERY].copy(),
        "rows": np.array(result.rows),
    }


@pytest.mark.integration
@pytest.mark.parametrize("name", list(CASES))
def test_trajectory_matches_golden(name: str, fmu_dir: Path) -> None:
    """Every recorded signal of the case equals the pre-optimisation trajectory to 1e-12 (in practice bit for bit)."""
    golden = np.load(GOLDEN / f"{name}.npz")
    got = simulate(name, fmu_dir)
    assert list(got["columns"]) == list(golden["columns"])
    assert int(got["rows"]) == int(golden["rows"])
    np.testing.assert_array_equal(got["time"], golden["time"])
    np.testing.assert_allclose(got["data"], golden["data"], rtol=TOL, atol=TOL)


@pytest.mark.integration
def test_controller_fmu_instantiates_repeatedly_in_one_process(fmu_dir: Path) -> None:
    """A controller FMU can be instantiated, freed and instantiated again many times in one process."""
    from quadcosim.master import Instance

    sc = case_scenario("adaptive_gs_10s", fmu_dir)
    spec = next(c for c in sc.master().components if c.role == "controller")
    for _ in range(5):
        log: list[str] = []
        inst = Instance(spec, log)
        try:
            inst.instantiate(0.0, 1.0)
            assert inst.call("fmi2DoStep", inst.comp, 0.0, 0.001, 1) == 0, log
        finally:
            inst.free()


def record(fmu_dir: Path, names: list[str]) -> None:
    GOLDEN.mkdir(exist_ok=True)
    for name in names:
        arrays = simulate(name, fmu_dir)
        np.savez_compressed(GOLDEN / f"{name}.npz", **arrays)
        print(f"recorded {name}: {int(arrays['rows'])} rows, kept {len(arrays['time'])}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="record the golden trajectories (on purpose only)")
    ap.add_argument("--record", action="store_true", required=True)
    ap.add_argument("--fmu-dir", type=Path, default=ROOT / "build" / "fmus")
    ap.add_argument("cases", nargs="*", help=f"cases to record (default: all of {', '.join(CASES)})")
    args = ap.parse_args()
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}")
    sys.path.insert(0, str(ROOT))
    record(args.fmu_dir.resolve(), args.cases or list(CASES))
