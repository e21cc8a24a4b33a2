"""The speed work (issue 5) changed no result: trajectories equal the golden ones recorded before it, the
benchmark's engines compute the same trajectory, and the fast CSV and figure writers write the same bytes.

The golden files in tests/golden/ were recorded with the code of commit a06b2bc (before any
optimisation) through `quadcosim.cosim.master.Master`: every 10th row of the record (time and every output
of every FMU). Regenerate them only on purpose:

    .venv/bin/python tests/test_equivalence.py --record [--fmu-dir DIR]
"""

from __future__ import annotations

import argparse
import gc
import io
import math
import os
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
    # The controllers that fly, recorded when they were added (not before the speed work: they came after it).
    "cascade_pid_gs_10s": ("CascadePIDController", "gauss-seidel", 10.0),
    "indi_gs_10s": ("INDIController", "gauss-seidel", 10.0),
    "geometric_gs_10s": ("GeometricController", "gauss-seidel", 10.0),
}


def case_scenario(name: str, fmu_dir: Path):
    """The paper scenario with the case's controller, algorithm and stop time, FMUs from `fmu_dir`."""
    from quadcosim.cosim import scenario as S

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
    from quadcosim.cosim.master import Instance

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


@pytest.mark.integration
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_floor_and_naive_loop_compute_the_masters_trajectory(algorithm: str, fmu_dir: Path) -> None:
    """The benchmark's in-process floor and naive FMPy loop give the master's trajectory bit for bit."""
    from quadcosim.perf.engines import run_master
    from quadcosim.perf.floor import run_floor
    from quadcosim.perf.naive import run_naive

    sc = case_scenario("adaptive_usde_gs_80s", fmu_dir).with_settings(stop=1.0, algorithm=algorithm)
    master = run_master(sc)
    for other in (run_floor(sc), run_naive(sc)):
        assert other[2] == master[2]
        np.testing.assert_array_equal(other[0], master[0])
        np.testing.assert_array_equal(other[1], master[1])


@pytest.mark.integration
def test_master_leaves_the_garbage_collector_as_it_found_it(fmu_dir: Path) -> None:
    """The master switches cyclic garbage collection off only for its loop."""
    sc = case_scenario("adaptive_gs_10s", fmu_dir).with_settings(stop=0.01)
    assert gc.isenabled()
    sc.master().run()
    assert gc.isenabled()
    gc.disable()
    try:
        sc.master().run()
        assert not gc.isenabled()
    finally:
        gc.enable()


@pytest.mark.integration
def test_nan_among_inputs_set_in_one_call_is_refused(fmu_dir: Path) -> None:
    """A NaN among all inputs set in one fmi2SetReal (the fast path) is refused and named; the step fails."""
    from fmpy.fmi1 import FMICallException

    from .fmi_helpers import Driven

    d = Driven(fmu_dir / "AdaptiveUSDEController.fmu", "ctrl")
    try:
        names = [v.name for v in d.md.modelVariables if v.causality == "input"]
        values = [0.1] * len(names)
        values[4] = math.nan
        d.slave.setReal([d.vr[n] for n in names], values)
        with pytest.raises(FMICallException, match="discard"):
            d.slave.doStep(0.0, 0.001)
        assert any(f"at {names[4]}" in m and "nan" in m for m in d.messages), d.messages
        assert d.get(names[3])[0] == 0.1  # the finite ones were taken
    finally:
        d.free()


def _savetxt(block: np.ndarray) -> bytes:
    buf = io.StringIO()
    np.savetxt(buf, block, fmt="%.17g", delimiter=",")
    return buf.getvalue().encode()


def test_csv_text_is_what_numpy_savetxt_writes() -> None:
    """The CSV formatter writes np.savetxt's bytes for random bit patterns, constant, repeated and special columns."""
    from quadcosim.cosim.sink import _savetxt_bytes

    rng = np.random.default_rng(5)
    bits = rng.integers(0, 2**64 - 1, size=(500, 8), dtype=np.uint64).view(np.float64)
    special = np.array([0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, 1.7976931348623157e308, 1e16, 1e-5, 0.1])
    block = np.column_stack(
        [bits, np.full(500, 0.25), np.full(500, -0.0), bits[:, 3], rng.standard_normal(500), np.resize(special, 500)]
    )
    assert _savetxt_bytes(block, "%.17g") == _savetxt(block)
    assert _savetxt_bytes(block[:1], "%.17g") == _savetxt(block[:1])


_FORK_CHECK = """
import sys
from pathlib import Path
from quadcosim.cosim.sink import can_fork
from quadcosim.cosim.runner import run
from tests.test_equivalence import case_scenario
import os
assert can_fork(), "a fresh interpreter cannot fork its writer"
fmu_dir, out = Path(sys.argv[1]), Path(sys.argv[2])
sc = case_scenario("adaptive_usde_gs_80s", fmu_dir).with_settings(stop=0.5)
run(sc, out / "forked", progress=False, timeseries="csv-exact")
os.environ["QUADCOSIM_NO_WRITER"] = "1"
run(sc, out / "inline", progress=False, timeseries="csv-exact")
"""


@pytest.mark.integration
def test_forked_writer_writes_the_same_files_as_the_in_line_one(fmu_dir: Path, tmp_path: Path) -> None:
    """The CSV and every figure written by the forked helper equal, byte for byte, those written in line. Both runs
    are made by a fresh interpreter: the writer is forked only from a process with one thread, which a test process
    that ran a Dask cluster before is not."""
    import subprocess

    if not hasattr(os, "fork") or sys.platform == "darwin":
        pytest.skip("forking a writer is not possible here")
    env = {k: v for k, v in os.environ.items() if k != "QUADCOSIM_NO_WRITER"}
    root = Path(__file__).resolve().parent.parent
    done = subprocess.run(
        [sys.executable, "-c", _FORK_CHECK, str(fmu_dir), str(tmp_path)], cwd=root, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-3000:]
    own = {"metrics.json", "manifest.json"}  # wall time, run id: each run's own
    files = sorted(p.name for p in (tmp_path / "inline").iterdir() if p.name not in own)
    assert sorted(p.name for p in (tmp_path / "forked").iterdir() if p.name not in own) == files
    assert "timeseries.csv" in files and "tracking.png" in files
    for name in files:
        assert (tmp_path / "forked" / name).read_bytes() == (tmp_path / "inline" / name).read_bytes(), name


def test_estimator_costs_cover_every_controller() -> None:
    """costs.estimator_costs gives a positive finite per-step cost (microseconds) for every controller, and
    estimator_only_costs for every controller with an estimator (a law without one has no estimator alone)."""
    from fmu_src.control.controllers import CONTROLLERS
    from quadcosim.perf.costs import estimator_costs, estimator_only_costs

    with_estimator = [m for m, k in CONTROLLERS.items() if k.make is not None]
    cases = ((estimator_costs(200, rounds=1), list(CONTROLLERS)), (estimator_only_costs(200, rounds=1), with_estimator))
    for costs, expected in cases:
        assert sorted(costs) == sorted(expected)
        assert all(math.isfinite(v) and v > 0 for v in costs.values())


@pytest.mark.integration
def test_bench_json_has_the_issue_keys(fmu_dir: Path, native_dir: Path) -> None:
    """The benchmark's result holds rtf, vs_naive, vs_floor, vs_libcosim, peak_mb and the native engines' keys
    (compiled_rtf, compiled_vs_native_master, the native floor's), and every engine computes the master's
    trajectory exactly."""
    from quadcosim.perf import bench as B

    try:
        import libcosimpy  # noqa: F401

        with_libcosim = True
    except ImportError:
        with_libcosim = False
    sc = case_scenario("adaptive_usde_gs_80s", fmu_dir).with_settings(stop=0.05)
    r = B.benchmark(sc, repeat=1, libcosim=with_libcosim, process=False, costs_steps=100, native_dir=native_dir / "fmi2")
    keys = ("rtf", "vs_naive", "vs_floor", "peak_mb", "native_rtf", "native_vs_python", "compiled_rtf")
    for key in (*keys, "compiled_vs_native_master", "native_floor_rtf", "compiled_vs_native_floor"):
        assert math.isfinite(r[key]) and r[key] > 0, key
    assert (r["vs_libcosim"] is not None) == with_libcosim
    for engine in ("naive", "floor", "native", "compiled", "native_floor"):
        assert r["max_abs_difference_vs_master"][engine] == 0.0, engine
    from quadcosim.perf.report import report

    text = report(r)
    assert "compiled engine over the native FMUs" in text and "native floor" in text
    assert sorted(r["fmu_call_us_per_step"]) == sorted(sc.components)
    assert "compiled engine / native floor" in text and "load average (1 min)" in text
    assert {"start", "engines", "end"} <= set(r["loads"])


def test_the_targets_table_says_each_measured_target_beside_its_bound_and_the_load() -> None:
    """Each target the result holds is one line: the value, the bound, met or MISSED, the load when it was measured (a
    command's own, else the benchmark's at its start); targets not measured are left out."""
    from quadcosim.perf.targets import targets_table

    result = {
        "compiled_vs_native_floor": 1.1,
        "native_run_wall_s": 1.4,
        "loads": {"start": 0.5, "engines": 0.4, "end": 0.7},
        "commands": {"build_unchanged_s": {"wall_s": 1.2, "load_before": 2.0, "load_after": 3.0}},
    }
    lines = targets_table(result)
    assert len(lines) == 4 and lines[0].lstrip().startswith("targets:")
    engine, run, build = lines[1:]
    assert "compiled engine / native floor" in engine and "1.10x" in engine and " met " in engine and "load 0.5" in engine
    assert "with figures" in run and "1.40 s" in run and "MISSED" in run
    assert "unchanged" in build and "1.20 s" in build and "<= 3 s" in build and "load 3.0" in build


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
