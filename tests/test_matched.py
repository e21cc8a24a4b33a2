"""The comparison at matched robustness (quadcosim/study/matched.py): every registered controller has a free gain, the
constraint names each reason a grid point misses it, the tuned gain is the eligible point with the smallest worst
draw and is flagged at the grid's edge, and the Pareto front keeps exactly the undominated points."""

from __future__ import annotations

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.study import matched as MT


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
    """FREE_GAINS covers the registry, and each grid holds the controller's default, so the defaults are one of its points."""
    assert set(MT.FREE_GAINS) == set(CONTROLLERS)
    for model, (name, grid) in MT.FREE_GAINS.items():
        assert MT._default(model, name) in grid, model
        assert list(grid) == sorted(grid)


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
    lines = {line.split(" tracks ")[0]: line for line in conclusions(batteries, matched)}
    label = {m: CONTROLLERS[m].label for m in nominal}
    assert "this holds at matched robustness" in lines[label["USDEController"]]
    assert "this does not hold at matched robustness" in lines[label["ESOController"]]
    assert "cannot be judged" in lines[label["RBFNNController"]]
    assert len(lines) == 3
