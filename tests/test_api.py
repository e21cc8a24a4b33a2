"""The public Python API (quadcosim.api, importable from quadcosim): scenarios from files, names and code, checked
overrides, one run and many, results as numpy and pandas, plots, and the API's contract (names, docstrings, hints)."""

from __future__ import annotations

import inspect
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import quadcosim as qc
from fmu_src.control.controllers import CONTROLLERS
from quadcosim import api
from tests.figure_checks import figure_problems

ROOT = Path(__file__).resolve().parent.parent


def test_public_names_are_the_api_and_each_is_documented_and_typed() -> None:
    """quadcosim exposes exactly quadcosim.api.__all__, and each name is there; every public function, class and
    method has a docstring and every function parameter and return value a type hint."""
    assert list(qc.API) == api.__all__ and set(qc.API) <= set(dir(qc))
    for name in api.__all__:
        obj = getattr(qc, name)
        assert obj is getattr(api, name) and inspect.getdoc(obj), name
        members = (
            [obj]
            if inspect.isfunction(obj)
            else [m for k, m in vars(obj).items() if inspect.isfunction(m) and not k.startswith("_")]
        )
        for fn in members:
            assert inspect.getdoc(fn), f"{name}.{fn.__name__}"
            sig = inspect.signature(fn)
            hinted = [p for p in sig.parameters.values() if p.name not in ("self", "cls") and p.kind is not p.VAR_KEYWORD]
            missing = [p.name for p in hinted if p.annotation is inspect.Parameter.empty]
            assert not missing and sig.return_annotation is not inspect.Signature.empty, f"{name}.{fn.__name__}: {missing}"


def test_importing_quadcosim_loads_none_of_the_bench() -> None:
    """`import quadcosim` (as `quadcosim --help` does) imports neither the API nor numpy nor FMPy until a name is used."""
    code = "import sys, quadcosim; print(sorted(m for m in ('numpy', 'fmpy', 'quadcosim.api') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert out.strip() == "[]"


def test_load_by_name_from_any_folder(native_dir: Path, monkeypatch, tmp_path: Path) -> None:
    """load("paper") in a folder without scenarios/ finds the project's file; the native FMUs are the default."""
    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    monkeypatch.chdir(tmp_path)
    sc = qc.load("paper", stop=2.0)
    assert sc.source == ROOT / "scenarios" / "paper.toml" and sc.stop == 2.0 and sc.fmus == "native-fmi2"
    assert {c.fmu.parent for c in sc.components.values()} == {native_dir / "fmi2"}
    with pytest.raises(qc.UsageError, match="no such scenario file.*paper_eso"):
        qc.load("papr")


def test_overrides_are_checked_like_the_file(native_dir: Path, monkeypatch) -> None:
    """with_parameters and with_settings give checked copies: an unknown parameter, a value out of range, a stop
    time off the grid or an unknown setting is a ScenarioError naming it; the original is unchanged."""
    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    sc = qc.load("paper")
    g5 = sc.with_parameters({"controller.Gamma": 5})
    assert g5.components["controller"].parameters == {"Gamma": 5.0} and sc.components["controller"].parameters == {}
    for bad, words in (
        ({"controller.Gama": 5.0}, "no parameter 'Gama'"),
        ({"controller.Gamma": -1.0}, "outside the allowed range"),
        ({"controller.Gamma": "x"}, "expected a number"),
        ({"pilot.Gamma": 1.0}, "instance one of controller, plant, reference"),
    ):
        with pytest.raises(qc.ScenarioError, match=words):
            sc.with_parameters(bad)
    with pytest.raises(qc.ScenarioError, match="whole number of steps"):
        sc.with_settings(stop=1.0005)
    with pytest.raises(qc.ScenarioError, match="not a setting"):
        sc.with_settings(stpo=1.0)
    with pytest.raises(qc.ScenarioError, match="algorithm"):
        sc.with_settings(algorithm="euler")


def test_run_gives_time_series_metrics_provenance_and_pandas(native_dir: Path, monkeypatch) -> None:
    """run() returns the time series (one column per signal, by name), metrics with windows named by their span,
    the provenance of the FMUs, and the same table as a DataFrame."""
    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    res = qc.run(qc.load("paper", stop=3.0))
    assert res.completed and res.error is None and res.time.shape == (3000,) and res.data.shape == (3000, len(res.signals))
    assert np.array_equal(res["plant.roll"], res.data[:, res.signals.index("plant.roll")]) and res["time"] is res.time
    assert res.units["plant.roll"] == "rad" and res.units["controller.tau_x"] == "N.m"
    assert res.windows == {"0-2": (0.0, 2.0), "2-3": (2.0, 3.0), "all": (0.0, 3.0)}
    assert set(res.rmse_deg("2-3")) == {"roll", "pitch", "yaw"} and max(res.rmse_deg("2-3").values()) < 0.01
    assert res.provenance["fmus"]["controller"]["implementation"] == "native (C)"
    with pytest.raises(KeyError, match="2-40"):
        res.rmse_deg("2-40")
    with pytest.raises(KeyError, match="no such signal"):
        res["plant.rol"]
    df = res.to_pandas()
    assert list(df.columns) == res.signals and df.index.name == "time" and df["plant.roll"].iloc[-1] == res["plant.roll"][-1]


def test_code_built_scenario_equals_the_file_and_python_fmus_equal_native(fmu_dir: Path, native_dir: Path, monkeypatch) -> None:
    """scenario("ESOController") is paper_eso.toml's loop: the same doubles; with_fmus("python") runs the Python FMUs
    and gives the same doubles again."""
    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    monkeypatch.setenv("QUADCOSIM_FMU_DIR", str(fmu_dir))
    built = qc.run(qc.scenario("ESOController", stop=1.0))
    filed = qc.load("paper_eso", stop=1.0)
    python = qc.run(filed.with_fmus("python"))
    assert python.provenance["fmus"]["plant"]["implementation"] == "python (pythonfmu)"
    assert np.array_equal(built.data, qc.run(filed).data) and np.array_equal(built.data, python.data)
    with pytest.raises(qc.UsageError, match="controller 'PIDController'"):
        qc.scenario("PIDController")


def test_grid_and_run_many_in_processes_equal_one_by_one(native_dir: Path, monkeypatch) -> None:
    """grid() makes every combination, named by its values; run_many in two worker processes returns the results in
    order, equal bit for bit to the runs one after the other."""
    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    scs = qc.grid(qc.load("paper", stop=1.0), {"controller.Gamma": [5.0, 25.0], "controller.k": [0.005, 0.01]})
    assert [s.name for s in scs] == ["paper_Gamma5_k0.005", "paper_Gamma5_k0.01", "paper_Gamma25_k0.005", "paper_Gamma25_k0.01"]
    assert scs[3].components["controller"].parameters == {"Gamma": 25.0, "k": 0.01}
    parallel = qc.run_many(scs, jobs=2)
    serial = qc.run_many(scs, jobs=1)
    assert [r.scenario.name for r in parallel] == [s.name for s in scs]
    assert all(np.array_equal(a.data, b.data) for a, b in zip(parallel, serial, strict=True))
    assert not np.array_equal(parallel[0].data, parallel[3].data)
    with pytest.raises(qc.UsageError, match="occur twice"):
        qc.run_many([scs[0], scs[0]], out="results/twice")


def test_run_with_out_writes_the_folder_and_read_gives_it_back(native_dir: Path, monkeypatch, tmp_path: Path) -> None:
    """run(..., out=DIR) writes what `quadcosim run --out` writes; Result.read(DIR) gives the same metrics and series."""
    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    res = qc.run(qc.load("paper", stop=2.0), out=tmp_path / "r", plots=False, timeseries="npz-exact")
    back = qc.Result.read(tmp_path / "r")
    assert (tmp_path / "r" / "manifest.json").is_file() and back.metrics["run_id"] == res.metrics["run_id"]
    assert back.signals == res.signals and np.array_equal(back.data, res.data) and np.array_equal(back.time, res.time)


def test_plot_overlays_runs_with_the_legend_outside_the_data(native_dir: Path, monkeypatch) -> None:
    """plot() draws on given axes (two runs overlaid, one line each, labelled), names the signal by its symbol and its
    unit on the y axis (as the run figures do), converts to degrees on request, and puts the legend beside the axes,
    not on the curves; a run through the inertia switch has it marked, once."""
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    base = qc.load("paper", stop=1.0)
    a, b = qc.run(base), qc.run(base.with_parameters({"controller.Gamma": 5.0}))
    ax = a.plot("controller.e_roll", label="Gamma = 25", deg=True)
    assert b.plot("controller.e_roll", ax=ax, label="Gamma = 5", deg=True) is ax
    assert [ln.get_label() for ln in ax.get_lines()] == ["Gamma = 25", "Gamma = 5"]
    assert ax.get_ylabel() == r"$e_\phi$ [deg]" and ax.get_xlabel() == "time t [s]"
    assert np.allclose(ax.get_lines()[0].get_ydata(), np.degrees(a["controller.e_roll"]))
    fig = ax.figure
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent(fig.canvas.get_renderer())
    assert legend.x0 >= ax.get_window_extent().x1
    assert figure_problems(fig) == []
    through = qc.run(qc.load("paper", stop=41.0))
    ax = through.plot()  # the three attitude errors
    switch = [ln for ln in ax.get_lines() if len(set(ln.get_xdata())) == 1 and abs(ln.get_xdata()[0] - 40.0) < 0.01]
    assert len(switch) == 1 and ax.get_ylabel() == r"$e_\phi$, $e_\theta$, $e_\psi$ [rad]", ax.get_ylabel()
    assert figure_problems(ax.figure) == []


def test_compare_checks_the_interface_first(native_dir: Path, tmp_path: Path) -> None:
    """qc.compare of an FMU without the controllers' interface raises the CLI's one message (a UsageError listing
    what is missing) before any run, and writes no folder."""
    with pytest.raises(qc.UsageError, match="tau_x") as info:
        qc.compare(native_dir / "fmi2" / "QuadrotorPlant.fmu", tmp_path / "cmp", quick=True)
    assert "missing" in str(info.value) or "expected" in str(info.value)
    assert not (tmp_path / "cmp").exists()


@pytest.mark.integration
def test_robustness_gives_the_batteries_and_the_matched_comparison_and_writes_its_report(
    native_dir: Path, tmp_path: Path
) -> None:
    """qc.robustness (quick, every FMU from one folder, in this process): the five batteries ranked, each controller's
    free gain tuned on its registry grid, the report and robustness.json in `out`; a folder without the sensor FMU is
    refused naming it."""
    import shutil

    rob = qc.robustness(
        tmp_path / "rob", quick=True, fmu_dir=native_dir / "fmi2", workers=0, cache=tmp_path / "cache", constraint="grid"
    )
    assert [r["rank"] for r in rob.batteries] == list(range(1, len(CONTROLLERS) + 1))
    assert {r["model"] for r in rob.batteries} == set(CONTROLLERS) == set(rob.matched["controllers"])
    for m, c in rob.matched["controllers"].items():
        assert c["gain"] == CONTROLLERS[m].free_gain.name and set(CONTROLLERS[m].free_gain.grid) <= {
            float(v) for v in c["points"]
        }
    assert (rob.out / "report.md").read_text().startswith("# Robustness of the controllers")
    assert (rob.out / "robustness.json").is_file()
    partial = tmp_path / "partial"
    partial.mkdir()
    for f in (native_dir / "fmi2").glob("*.fmu"):
        if f.name != "SensorModel.fmu":
            shutil.copy(f, partial / f.name)
    with pytest.raises(qc.UsageError, match="SensorModel.fmu"):
        qc.robustness(tmp_path / "rob2", quick=True, fmu_dir=partial, workers=0)
