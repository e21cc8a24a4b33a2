"""Fair comparators (quadcosim/study/tuning.py): the selection rule, the derived Monte Carlo sweeps, and the finding's
numbers recomputed from the recorded rows."""

from __future__ import annotations

from pathlib import Path

import pytest

from quadcosim.study import tuning as T
from quadcosim.sweeps import parse as sweep_parse
from quadcosim.sweeps.plan import SweepDef

ROOT = Path(__file__).resolve().parent.parent
SWEEPS = ROOT / "scenarios" / "sweeps"


def _row(spec_id: str, controller: str, rmse: list[float], status: str = "ok", peak: float = 1.0) -> dict[str, str]:
    """A recorded run as runs.csv holds it (strings): the six steady RMSE and the divergence metrics."""
    row = {"id": spec_id, "controller": controller, "status": status}
    row |= {m: repr(v) for m, v in zip(T.STEADY_METRICS, rmse, strict=True)}
    row |= {f"tracking.42-80.{a}.max_abs_deg": repr(peak) for a in ("roll", "pitch", "yaw")}
    return row


@pytest.fixture(scope="module")
def eso_sweep(fmu_dir: Path) -> SweepDef:
    """The ESO tuning sweep file, loaded against the built FMUs."""
    return sweep_parse.load(SWEEPS / "tune_eso.toml", fmu_dir)


def test_every_comparator_with_free_gains_has_a_tuning_sweep(fmu_dir: Path) -> None:
    """RBFNN, ESO and both USDE-based controllers have a tune file on the paper scenario with the six steady metrics."""
    files = T.tune_files(SWEEPS)
    assert set(files) == {"RBFNNController", "ESOController", "USDEController", "AdaptiveUSDEController"}
    for model, path in files.items():
        sweep = sweep_parse.load(path, fmu_dir)
        assert sweep.controllers == [model]
        assert tuple(sweep.metrics) == T.STEADY_METRICS
        assert sweep.stop == 80.0 and sweep.base.step == 1e-3
        assert T.defaults_of(model, list(sweep.grid)) in [c.values for c in T.candidates(sweep, {}, model)]


def test_objective_is_the_worst_axis_of_both_steady_windows() -> None:
    """The objective is the largest of the six RMSE; a stopped run or a missing metric has none."""
    assert T.objective(_row("a", "M", [1.0, 2.0, 3.0, 4.0, 7.0, 5.0])) == 7.0
    assert T.objective(_row("a", "M", [1.0] * 6, status="failed")) is None
    row = _row("a", "M", [1.0] * 6)
    row[T.STEADY_METRICS[3]] = ""
    assert T.objective(row) is None


def test_selection_skips_diverged_points_and_keeps_the_first_of_a_tie(eso_sweep: SweepDef) -> None:
    """The smallest objective wins unless its run diverged or stopped; equal objectives: the first grid point."""
    specs = eso_sweep.plan()
    omegas = [s.values["controller.omega0"] for s in specs]
    assert omegas == [50.0, 75.0, 100.0, 150.0, 200.0, 300.0]
    objs = [0.5, 0.2, 0.3, 0.2, 0.01, 0.02]
    rows = {s.id: _row(s.id, s.controller, [o / 2] * 5 + [o]) for s, o in zip(specs, objs, strict=True)}
    rows[specs[4].id] = _row(specs[4].id, "ESOController", [0.01] * 6, peak=20.0)  # above the 11.46 deg bound
    rows[specs[5].id] = _row(specs[5].id, "ESOController", [0.02] * 6, status="failed")
    best = T.select_best(eso_sweep, rows, "ESOController")
    assert best is not None and best.values == {"controller.omega0": 75.0} and best.objective == 0.2
    del rows[specs[1].id]  # a point not recorded is not eligible
    assert T.select_best(eso_sweep, rows, "ESOController").values == {"controller.omega0": 150.0}
    assert T.select_best(eso_sweep, {}, "ESOController") is None


def test_monte_carlo_sweeps_are_the_first_draws_with_the_tuned_gains(tmp_path: Path, fmu_dir: Path) -> None:
    """The derived sweep keeps the seed and distributions, has MC_DRAWS draws, and sets each tuned gain."""
    full = sweep_parse.load(SWEEPS / "monte_carlo.toml", fmu_dir)
    f = tmp_path / "mc.toml"
    f.write_text(T.mc_sweep_text(SWEEPS / "monte_carlo.toml", 3, "mc", {"RBFNNController": {"controller.Gamma_w": 50.0}}))
    mc = sweep_parse.load(f, fmu_dir)
    assert (mc.name, mc.draws, mc.seed) == ("mc", 3, full.seed)
    assert mc.controller_parameters["RBFNNController"] == {"Gamma_w": 50.0}
    first = {(s.controller, s.draw): s.values for s in full.plan() if s.draw < 3}
    assert {(s.controller, s.draw): s.values for s in mc.plan()} == first  # common random numbers
    rbf = [s for s in mc.plan() if s.controller == "RBFNNController"]
    assert all(s.scenario.controller.parameters["Gamma_w"] == 50.0 for s in rbf)


def test_run_tuning_selects_and_the_finding_recomputes(tmp_path: Path, fmu_dir: Path) -> None:
    """run_tuning with recorded rows (no simulation): the tuned gains, the medians and the finding's ranking."""
    calls: list[str] = []

    def fake(sweep: SweepDef, out_dir: Path) -> dict[str, dict[str, str]]:
        calls.append(sweep.name)
        rows = {}
        for s in sweep.plan():
            if sweep.name.startswith("tune_"):
                v = next(iter(s.values.values()))
                obj = 0.001 * (1.0 + abs(v - 50.0) / 50.0) if s.controller == "RBFNNController" else 0.002 + 0.0001 * v
            else:
                obj = {"AdaptiveUSDEController": 0.004, "AdaptiveController": 0.05, "USDEController": 0.002}.get(
                    s.controller, 0.02
                )
                if sweep.name.endswith("tuned") and s.controller == "RBFNNController":
                    obj = 0.001
                if sweep.name.endswith("tuned") and s.controller == "ESOController" and s.draw == 0:
                    rows[s.id] = _row(s.id, s.controller, [obj] * 6, status="failed")
                    continue
                obj *= 1.0 + 0.01 * (s.draw or 0)
            rows[s.id] = _row(s.id, s.controller, [obj] * 6)
        return rows

    res = T.run_tuning(tmp_path, SWEEPS, fmu_dir, fake, draws=3)
    assert calls[-2:] == ["monte_carlo_defaults", "monte_carlo_tuned"] and len(calls) == 6
    rbf = res["controllers"]["RBFNNController"]
    assert rbf["tuned"]["controller.Gamma_w"] == 50.0 and rbf["defaults"] == {
        "controller.Gamma_w": 10.0,
        "controller.sigma_w": 0.01,
    }
    assert res["monte_carlo"]["defaults"]["USDEController"]["median_deg"] == pytest.approx(0.002 * 1.01)
    assert res["monte_carlo"]["tuned"]["RBFNNController"]["median_deg"] == pytest.approx(0.001 * 1.01)
    assert (tmp_path / "tuning.json").is_file() and (tmp_path / "monte_carlo_tuned.toml").is_file()
    text = T.finding(res)[0]
    assert res["monte_carlo"]["tuned"]["ESOController"]["diverged"] == 1
    assert "ESO diverged in 1 of 3 draws tuned, 0 at its defaults (its tuned median is over the 2 others)" in text
    assert "RBFNN: fourth of 5 at its defaults" in text and "first tuned" in text
    assert "RBFNN sigma_w = 0 (smallest)" in text and "ESO omega0 = 50 (smallest)" in text and "Gamma_w = 50 (" not in text
    assert "USDE only ahead of adaptive + USDE: holds at the defaults and tuned" in text


def test_a_tuned_value_at_an_end_of_its_grid_is_flagged() -> None:
    """A tuned value equal to the largest or smallest of its grid is named as such; an inner one is not."""
    grid = {"controller.Gamma_w": [5.0, 50.0, 200.0], "controller.sigma_w": [0.0, 0.01, 0.1]}
    assert T.at_edge(grid, {"controller.Gamma_w": 200.0, "controller.sigma_w": 0.0}) == {
        "controller.Gamma_w": "largest",
        "controller.sigma_w": "smallest",
    }
    assert T.at_edge(grid, {"controller.Gamma_w": 50.0, "controller.sigma_w": 0.01}) == {}
    one = {"controller.k": [0.0025, 0.005, 0.01]}
    cands = [T.Candidate({"controller.k": v}, o, o is not None) for v, o in ((0.0025, None), (0.005, 1.0), (0.01, 2.0))]
    assert T.at_edge(one, {"controller.k": 0.005}, cands) == {"controller.k": "smallest that ran"}


def test_full_tables_are_read_back_only_when_full_ran(tmp_path: Path) -> None:
    """The report takes the tuning and sensitivity tables from DIR/full/full.json, and nothing without it."""
    from quadcosim.study.full import full_tables

    assert full_tables(tmp_path) == {}
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "full.json").write_text('{"tuning": {"rule": "r"}, "sensitivity": {}, "fmu_dir": null}')
    assert full_tables(tmp_path) == {"tuning": {"rule": "r"}, "sensitivity": {}}
