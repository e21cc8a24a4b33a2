"""The comparison at matched robustness (quadcosim/benchmark/matched.py): every registered controller has a free gain, the
constraint names each reason a grid point misses it, the tuned gain is the eligible point with the smallest worst
draw and is flagged at the grid's edge, and the Pareto front keeps exactly the undominated points."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.benchmark import matched as MT

ROOT = Path(__file__).resolve().parent.parent
KIND = "native-fmi2"  # the session's native FMUs (conftest.session_build), the default of every command


@pytest.fixture(autouse=True)
def _session_fmus(session_build: Path) -> Path:
    """The session's FMUs as build/ of the working folder (a checkout in CI has no build/)."""
    return session_build


def point(delay: int, tracked: int, worst: float, chatter: float, draws: int = 4) -> dict:
    """A grid point's result with these figures."""
    return {
        "nominal": {"steady_rmse_deg": worst / 2},
        "delay_margin_samples": delay,
        "delay_margin_ms": float(delay),
        "monte_carlo": {"draws": draws, "tracked": tracked, "worst_rmse_deg": worst},
        "chatter_mid_Nm": chatter,
    }


def test_every_registered_controller_has_a_free_gain_with_its_default_on_the_grid():
    """The matched comparison tunes the free gain each registry entry names, on its grid, which holds the default."""
    assert set(MT.FREE_GAINS) == set(CONTROLLERS)
    for model, kind in CONTROLLERS.items():
        name, grid = MT.FREE_GAINS[model]
        assert (name, grid) == (kind.free_gain.name, kind.free_gain.grid)
        assert MT._default(model, name) in grid, model
        assert list(grid) == sorted(grid)


@pytest.mark.parametrize(
    ("gain", "needle"),
    [
        (("k", (0.005, 0.02)), "hold its default 0.01"),
        (("k", (0.02, 0.01, 0.005)), "ascending"),
        (("k", (-0.01, 0.01)), "positive"),
        (("no_such_gain", (1.0,)), "has no parameter 'no_such_gain'"),
    ],
)
def test_a_registry_entry_whose_free_gain_is_not_a_grid_around_its_default_is_refused(gain, needle):
    """An entry whose free gain is no parameter of its estimator, or whose grid is not ascending and positive around the
    default, is refused when the registry is built, by name."""
    import dataclasses

    from fmu_src.control.controllers import FreeGain

    kind = CONTROLLERS["USDEController"]
    with pytest.raises((ValueError, KeyError)) as err:
        dataclasses.replace(kind, free_gain=FreeGain(*gain))
    assert "USDEController" in str(err.value) and needle in str(err.value)


def test_the_constraint_names_every_reason_a_point_misses_it():
    """A point with one sample of delay margin, a draw that does not track and chatter over the budget gets all three
    reasons; a point within all three gets none; a point whose nominal run failed gets that one."""
    assert MT.eligible(point(2, 4, 0.01, 0.1), budget=0.2) == []
    why = MT.eligible(point(1, 3, 0.01, 0.3), budget=0.2)
    assert len(why) == 3 and "delay margin 1 < 2" in why[0] and "1 of 4 draws" in why[1] and "budget" in why[2]
    assert MT.eligible({"nominal": {"status": "failed"}}, budget=0.2) == ["the nominal run fails"]


def test_the_tuned_gain_is_the_eligible_point_with_the_smallest_worst_draw_and_an_edge_is_flagged():
    """Of three points the best one is ineligible (delay margin 1): the tuned gain is the best eligible one, inside the
    grid; when the smallest eligible worst draw lies at the grid's end it is flagged at the edge."""
    entry = {"points": {1.0: point(3, 4, 0.02, 0.1), 2.0: point(2, 4, 0.01, 0.1), 4.0: point(1, 4, 0.001, 0.1)}}
    t = MT.tuned(entry, budget=1.0)
    assert t["best"] == 2.0 and not t["at_edge"] and t["reasons"]["4.0"]
    entry["points"][1.0] = point(3, 4, 0.005, 0.1)
    assert MT.tuned(entry, budget=1.0) == {**MT.tuned(entry, budget=1.0), "best": 1.0, "at_edge": True}


def test_the_pareto_front_keeps_the_undominated_points():
    """(delay margin up, error down): a point beaten in both is dropped, ties on one axis keep the better other."""
    pts = [(1.0, 0.5), (2.0, 1.0), (2.0, 2.0), (0.5, 0.6), (3.0, 3.0)]
    assert MT.pareto(pts) == [0, 1, 4]


def test_the_conclusions_say_which_ideal_loop_orderings_hold_at_matched_robustness():
    """USDE only better than the paper's method on the ideal loop and at the tuned gains: holds; the ESO better on the
    ideal loop but worse tuned: does not hold; a controller with no eligible gain: cannot be judged."""
    from quadcosim.study.robustness_study import conclusions

    nominal = {"AdaptiveUSDEController": 0.004, "USDEController": 0.001, "ESOController": 0.002, "RBFNNController": 0.003}
    worst = {"AdaptiveUSDEController": 0.01, "USDEController": 0.005, "ESOController": 0.02, "RBFNNController": None}
    batteries = [{"model": m, "nominal": {"steady_rmse_deg": v}} for m, v in nominal.items()]
    matched = {
        "controllers": {
            m: {"best": None if w is None else 1.0, "points": {"1.0": {"monte_carlo": {"worst_rmse_deg": w}}}}
            for m, w in worst.items()
        }
    }
    *against, ranking = conclusions(batteries, matched)
    lines = {line.split(" tracks ")[0]: line for line in against}
    label = {m: CONTROLLERS[m].label for m in nominal}
    assert "this holds at matched robustness" in lines[label["USDEController"]]
    assert "this does not hold at matched robustness, where it tracks worse than it" in lines[label["ESOController"]]
    assert "cannot be judged" in lines[label["RBFNNController"]]
    assert len(lines) == 3
    # the rankings over the three with both figures: the ESO passed the paper's method and is now behind it
    assert ranking.startswith("Ranking on the ideal loop") and "2 of 3 pairwise orderings hold" in ranking
    assert "ESO tracked better than adaptive + USDE, now worse than it" in ranking
    *on_rotors, ranking = conclusions(batteries, matched, "realistic")
    assert ranking.startswith("Ranking on the realistic loop") and all(" on the realistic loop (" in a for a in on_rotors)


def test_the_reports_lead_names_the_loop_it_ran_on():
    """The report's first sentence says what is in the loop: a sensor and an actuator model on the ideal loop; rotors,
    mixer, IMU and estimator on the realistic one."""
    from quadcosim.study.robustness_study import lead

    info = {"battery": "quick", "config": {"stop": 3.0, "draws": 2}}
    assert "a sensor and an actuator model" in lead(info)
    on_rotors = lead(info | {"loop": "realistic"})
    assert "rotors and motors, mixer, IMU and attitude estimator" in on_rotors and "sensor and an actuator" not in on_rotors


def test_steady_errors_within_one_percent_are_a_tie_and_a_tie_that_breaks_is_a_change():
    """1 % apart is a tie ("as well as", joined by "=" in a ranking); an ordering that becomes a tie, or a tie that
    becomes an ordering, is a change."""
    from quadcosim.study.robustness_study import ranking_change, relation

    assert relation(1.0, 1.0099) == relation(1.0099, 1.0) == "as well as"
    assert relation(1.0, 1.02) == "better than" and relation(1.02, 1.0) == "worse than"
    nominal = {"USDEController": 0.001, "ESOController": 0.002}
    batteries = [{"model": m, "nominal": {"steady_rmse_deg": v}} for m, v in nominal.items()]
    matched = {"controllers": {m: {"best": 1.0, "points": {"1.0": {"monte_carlo": {"worst_rmse_deg": 0.0112}}}} for m in nominal}}
    change = ranking_change(batteries, matched)
    assert change["pairs"] == 1 and change["held"] == 0
    assert change["changed"] == [("USDEController", "ESOController", "better than", "as well as")]
    assert "at matched robustness (worst draw at the tuned gains): USDE only = ESO." in change["sentence"]


def test_a_matched_run_extends_a_grid_whose_best_gain_lies_on_its_edge(monkeypatch, tmp_path):
    """USDE only on a two-point grid of k (2.5 s runs, one draw, delays 0..4): the budget is the chatter of its
    default point, the tuned gain is eligible or none is, every grid point's reasons agree with its numbers, a tuned
    gain on the edge was extended by a factor of 2 that way; the report's section names the tuned gain and the Pareto
    figure is written."""
    from quadcosim.benchmark import matched_report
    from quadcosim.benchmark import robustness as R
    from quadcosim.sweeps.batch import Batches

    monkeypatch.setattr(MT, "FREE_GAINS", {"USDEController": ("k", (0.01, 0.02))})
    monkeypatch.setattr(MT, "BUDGET_REFERENCE", "USDEController")
    monkeypatch.setattr(MT, "MATCHED_BANDWIDTH", (("USDEController", 0.02),))
    monkeypatch.setattr(MT, "MAX_EXTENSIONS", 1)
    config = R.Config(stop=2.5, draws=1, max_delay=4, timeout=120.0)
    with Batches(workers=0, timeout=config.timeout) as b:
        out = MT.run_matched(KIND, config, b)
    c = out["controllers"]["USDEController"]
    assert out["budget_Nm"] == c["points"]["0.01"]["chatter_mid_Nm"]
    for v, reasons in c["reasons"].items():
        p = c["points"][v]
        assert (p["delay_margin_samples"] < MT.MIN_DELAY) == any("delay margin" in r for r in reasons)
    grid = (0.01, 0.02)
    if c["extensions"]:
        (ext,) = c["extensions"]
        assert ext in (0.005, 0.04) and str(ext) in c["points"]
    best_first = MT.tuned({"points": {v: c["points"][str(v)] for v in grid}}, out["budget_Nm"])
    assert bool(c["extensions"]) == best_first["at_edge"]
    assert out["matched_bandwidth"][0]["value"] == 0.02 and "delay_margin_ms" in out["matched_bandwidth"][0]
    text = "\n".join(matched_report.section(out))
    assert ("none eligible" in text) == (c["best"] is None) and "Matched bandwidth" in text
    previews: dict[str, bytes] = {}
    figs = matched_report.pareto_figure(tmp_path, out, previews)
    assert (tmp_path / "pareto.png").stat().st_size > 1000 and previews[figs["pareto"]["file"]].startswith(b"\x89PNG")
