"""The continuous tuning (quadcosim/benchmark/tuning.py) on made-up evaluations: the bisection brackets the constraint's
boundary to 0.5 % from either side within the budget, the optimiser stays within the budget and keeps its best
feasible point, the flying controllers' pairs are tuned by it (from defaults whose nominal run fails, after a walk of
the free gain), a gain at its range's edge is flagged, the flight constraint names every part a point misses and
which part binds, and the noise intervals are Student's t intervals that decide ties."""

from __future__ import annotations

import math

import pytest

from quadcosim.benchmark import robustness as R
from quadcosim.benchmark import tuning as T


def fake_search(model: str, feasible, objective) -> T.Search:
    """A Search whose evaluations are feasible(values) and objective(values), without any run."""
    s = T.Search(model, None, T.TUNED_GAINS[model], R.QUICK, T.CONSTRAINTS["delay-samples"], None, None)  # type: ignore[arg-type]

    def at(values: dict[str, float]) -> dict:
        for p in s.points:  # as Search.at: a point rescaled to its last bits is the same point
            if all(math.isclose(p["gains"][k], v, rel_tol=1e-12) for k, v in values.items()):
                return p
        ok = feasible(values)
        p = {"gains": dict(values), "n": len(s.points) + 1, "feasible": ok, "objective_deg": objective(values)}
        p["slack"] = {"part": 0.1 if ok else -0.1}
        s.points.append(p)
        return p

    s.at = at  # type: ignore[method-assign]
    return s


@pytest.mark.parametrize(("boundary", "side"), [(0.0031, "below the default"), (0.037, "above the default")])
def test_bisection_brackets_the_boundary_to_half_a_percent(boundary, side):
    """USDE only's k (smaller is faster and better, feasible down to `boundary`): the bracket's feasible end lies at the
    boundary within 0.5 %, its other end beyond it, the direction is "down", the tuned point is the feasible end, all
    within the budget; from a default that is infeasible (the boundary above it) the same."""
    s = fake_search("USDEController", lambda v: v["k"] >= boundary, lambda v: v["k"])
    how = T.bisection(s)
    ok, bad = how["bracket"]
    assert how["direction"] == "down" and bad < boundary <= ok and ok / bad - 1 <= T.TOLERANCE, side
    assert s.best()["gains"]["k"] == ok and how["monotone"] and len(s.points) <= T.BUDGET


def test_bisection_goes_up_when_the_gain_is_a_bandwidth():
    """The ESO's omega0 (larger is better, feasible up to 333 rad/s): the bracket closes on 333 from below."""
    s = fake_search("ESOController", lambda v: v["omega0"] <= 333.0, lambda v: 1.0 / v["omega0"])
    how = T.bisection(s)
    ok, bad = how["bracket"]
    assert how["direction"] == "up" and ok <= 333.0 < bad and bad / ok - 1 <= T.TOLERANCE


def test_the_optimiser_keeps_within_the_budget_and_returns_its_best_feasible_point():
    """The paper's method's three gains on a made-up problem (objective k Gamma^-1, feasible for k Gamma >= 0.5): at most
    BUDGET evaluations, and the tuned point is the feasible one with the smallest objective."""
    s = fake_search(
        "AdaptiveUSDEController", lambda v: v["k"] * v["Gamma"] >= 0.5, lambda v: v["k"] / v["Gamma"] + 0.01 * v["theta_min"]
    )
    how = T.optimiser(s)
    assert how["evaluations"] <= T.BUDGET == how["budget"]
    best = s.best()
    assert best is not None and best["feasible"]
    assert best["objective_deg"] == min(p["objective_deg"] for p in s.points if p["feasible"])


def margins(delay: float, gm: float | None, pm: float, disk: float) -> dict:
    """A measurement whose every axis and inertia has these margins."""
    axis = {"delay_margin_ms": delay, "gain_margin_db": gm, "phase_margin_deg": pm, "disk_margin": disk}
    return {"inertias": [{"inertia": "J0", "axes": {a: dict(axis) for a in R.AXES}, "multiloop": {}}]}


def test_the_flight_constraint_names_each_part_missed_where_and_the_part_that_binds():
    """A draw with 1.5 ms of delay margin and 40 deg of phase margin: both named with the draw; the binding part of a
    point that meets all is the one with the least slack; no upper gain margin (no crossing) is no violation."""
    p = {
        "margins": {"nominal": margins(3.0, 10.0, 60.0, 0.9), "draws": [margins(1.5, 10.0, 40.0, 0.9)]},
        "monte_carlo": {"draws": 1, "tracked_abs": 1},
    }
    why, slack = T.judge_flight(p, T.CONSTRAINTS["flight"])
    assert len(why) == 2 and "delay margin 1.5 ms < 2 ms at draw 0" in why[0] and "phase margin 40" in why[1]
    assert slack["delay margin"] == pytest.approx(-0.25)
    ok = {"margins": {"nominal": margins(2.2, None, 80.0, 0.9), "draws": []}, "monte_carlo": {"draws": 0, "tracked_abs": 0}}
    why, slack = T.judge_flight(ok, T.CONSTRAINTS["flight"])
    assert why == [] and T.binding({"slack": slack}) == "delay margin"


def test_noise_intervals_are_students_t_and_overlapping_intervals_are_a_tie():
    """Eight values: mean +- t(0.975, 7) s / sqrt(8); two intervals that overlap tie, two apart do not."""
    from scipy import stats

    xs = [1.0, 1.2, 0.9, 1.1, 1.05, 0.95, 1.15, 1.0]
    iv = R.interval(xs)
    lo, hi = stats.t.interval(0.95, 7, loc=sum(xs) / 8, scale=stats.sem(xs))
    assert iv["ci95"] == pytest.approx([lo, hi], rel=1e-3) and iv["n"] == 8
    assert R.overlap(iv, R.interval([x + 0.1 for x in xs])) is True
    assert R.overlap(iv, R.interval([x + 1.0 for x in xs])) is False
    assert R.interval([1.0, None])["mean"] is None and math.isinf(R.interval([2.0])["ci95"][1])


def fake_record(k: float, objective: float, dm: float, disk: float) -> dict:
    """A controller's tuning record with two flight points and its margins at the tuned gains."""
    w = {"delay_margin_ms": {"value": dm, "at": "draw 3"}, "disk_margin": {"value": disk, "at": "nominal"}}
    pts = [
        {"gains": {"k": k}, "n": 1, "feasible": True, "objective_deg": objective, "worst_margins": w},
        {"gains": {"k": k / 2}, "n": 2, "feasible": False, "objective_deg": objective / 2, "worst_margins": w},
    ]
    return {
        "constraint": "flight",
        "gains": {"k": k},
        "how": {"bracket": [k, k / 2], "monotone": True},
        "evaluations": 2,
        "objective_deg": objective,
        "binding": "delay margin",
        "tuned_point": 1,
        "points": pts,
        "margins": {"worst": w, "time_domain": {"actuator": {"samples": 2}, "sensor": {"samples": 2}}},
    }


def test_the_report_sets_three_rankings_side_by_side_and_names_every_ordering_that_changes(tmp_path):
    """The grid ranks USDE only ahead of the ESO, both tunings put the ESO first: the rankings section says so, the
    tuned section lists the bracket and what binds, and the Pareto figure is written."""
    from quadcosim.benchmark import tuning_report as TR

    grid = {"controllers": {"USDEController": {"best": 0.02, "points": {"0.02": {"monte_carlo": {"worst_rmse_deg": 0.01}}}}}}
    grid["controllers"]["ESOController"] = {"best": 100.0, "points": {"100.0": {"monte_carlo": {"worst_rmse_deg": 0.02}}}}
    tuned = {
        name: {"USDEController": fake_record(0.01, 0.008, 2.0, 0.9), "ESOController": fake_record(0.02, 0.005, 2.1, 0.7)}
        for name in ("delay-samples", "flight")
    }
    r = TR.rankings(grid, tuned)
    assert [x["order"] for x in r["rankings"]] == ["USDE only, ESO", "ESO, USDE only", "ESO, USDE only"]
    assert r["changes"][0]["changed"] == ["USDE only was ahead of ESO, now behind it"] and r["changes"][1]["changed"] == []
    text = "\n".join(TR.rankings_section(grid, tuned) + TR.tuned_section(tuned["flight"], T.CONSTRAINTS["flight"]))
    assert "no ordering changes" in text and "bracket [0.01, 0.005]" in text and "delay margin" in text
    previews: dict = {}
    figs = TR.pareto_figure(tmp_path, tuned["flight"], T.CONSTRAINTS["flight"], previews)
    assert (tmp_path / "pareto_tuned.png").is_file() and "pareto_tuned" in figs


def test_a_gain_with_no_boundary_in_its_range_stops_at_the_range_and_says_so():
    """Adaptive only's Gamma feasible everywhere and better ever higher: the search stops at the range's top, the
    bracket has no failing end, and nothing is said to bind."""
    s = fake_search("AdaptiveController", lambda v: True, lambda v: 1.0 / v["Gamma"])
    how = T.bisection(s)
    (gain,) = T.TUNED_GAINS["AdaptiveController"]
    assert how["edge"] and how["bracket"][1] is None and max(p["gains"]["Gamma"] for p in s.points) <= gain.hi


def test_the_command_lines_flight_bounds_default_to_the_constraints():
    """`quadcosim robustness --min-delay-ms ...` defaults to the flight constraint's own bounds."""
    from quadcosim.commands.robustness import FLIGHT_DEFAULT_BOUNDS

    assert {k: getattr(T.CONSTRAINTS["flight"], k) for k in FLIGHT_DEFAULT_BOUNDS} == FLIGHT_DEFAULT_BOUNDS


def test_a_point_whose_nominal_run_fails_has_its_slack_by_part(monkeypatch):
    """A point whose nominal run fails (a gain past the sampling limit) is infeasible with slack {"nominal": -1}, a
    mapping as every other point's: the optimiser's constraint and `binding` read it (a bare number stopped both)."""
    from pathlib import Path

    monkeypatch.setattr(T.R, "loop", lambda *args, **kwargs: "the nominal scenario")
    sub = R.Subject("x", Path("c.fmu"), Path("p.fmu"), Path("r.fmu"), Path("s.fmu"), Path("a.fmu"))
    co = T.evaluate(sub, R.QUICK, T.CONSTRAINTS["flight"], None)
    assert next(co) == ["the nominal scenario"]
    with pytest.raises(StopIteration) as stop:
        co.send([{"status": "error", "error": "diverged"}])
    p = stop.value.value
    assert not p["feasible"] and p["slack"] == {"nominal": -1.0} and T.binding(p) == "nominal"
    assert T.binding({"slack": {}}, beyond=p) == "nominal"


def test_from_an_infeasible_default_the_walk_goes_towards_the_neighbour_nearer_to_feasibility():
    """USDE only past its sampling limit (as at 250 Hz, made up): below k = 0.015 the nominal run diverges, up to 0.03 a
    draw fails (no objective either way), from 0.03 on the constraint is met; from k = 0.01 the walk goes up, towards
    the neighbour whose nominal run completes, and the bracket closes on 0.03 to 0.5 %."""
    s = fake_search("USDEController", lambda v: v["k"] >= 0.03, lambda v: v["k"] if v["k"] >= 0.03 else None)
    at = s.at

    def marked(values: dict[str, float]) -> dict:
        p = at(values)
        p["nominal_rmse_deg"] = 0.001 if values["k"] >= 0.015 else None
        return p

    s.at = marked  # type: ignore[method-assign]
    how = T.bisection(s)
    ok, bad = how["bracket"]
    assert ok is not None and bad is not None and bad < 0.03 <= ok and ok / bad - 1 <= T.TOLERANCE
    assert s.best()["gains"]["k"] == ok


def test_the_flying_controllers_pairs_are_registry_parameters_on_log_ranges_around_their_defaults():
    """The cascade's rate and attitude P scales, INDI's filter cutoff and attitude gain and the geometric law's k_R and
    k_Omega are tuned as pairs: each a parameter of the controller, on a log range holding its default."""
    from fmu_src.control.controllers import CONTROLLERS

    pairs = {
        "CascadePIDController": ("rate_p_scale", "att_p_scale"),
        "INDIController": ("filt_cutoff", "k_att"),
        "GeometricController": ("k_R", "k_W"),
    }
    for model, names in pairs.items():
        gains = T.TUNED_GAINS[model]
        assert tuple(g.name for g in gains) == names, model
        for g in gains:
            d = CONTROLLERS[model].default(g.name)
            assert g.log and g.lo < d < g.hi and g.hi / g.lo >= 64.0, (model, g)


def fake_cascade(budget_used: list[int]) -> T.Search:
    """The cascade on a made-up problem shaped as measured: the nominal run fails below rate_p_scale 6 (slack
    {"nominal": -1}); from 6 to 12 a phase margin far below zero (slack -4.9); above, the gain margin misses unless
    att_p_scale >= 1.5 and rate_p_scale >= 20; the objective falls with both scales."""
    s = fake_search("CascadePIDController", lambda v: False, lambda v: None)

    def at(values: dict[str, float]) -> dict:
        for p in s.points:
            if all(math.isclose(p["gains"][k], v, rel_tol=1e-12) for k, v in values.items()):
                return p
        if len(s.points) >= T.BUDGET:
            return {"gains": dict(values), "n": None, "feasible": False, "slack": {"budget": -1.0}, "objective_deg": None}
        r, a = values["rate_p_scale"], values["att_p_scale"]
        p = {"gains": dict(values), "n": len(s.points) + 1}
        if r < 6.0:
            p |= {"feasible": False, "slack": {"nominal": -1.0}, "objective_deg": None, "nominal_rmse_deg": None}
        else:
            slack = -4.9 if r < 12.0 else min(a / 1.5 - 1.0, r / 20.0 - 1.0, 0.5)
            p |= {"feasible": slack >= 0, "slack": {"gain margin": slack}, "objective_deg": 10.0 / (r * a)}
            p["nominal_rmse_deg"] = p["objective_deg"]
        s.points.append(p)
        budget_used.append(1)
        return p

    s.at = at  # type: ignore[method-assign]
    return s


def test_from_defaults_whose_nominal_run_fails_the_optimiser_starts_from_a_walk_and_finds_a_feasible_pair():
    """PX4's cascade at its defaults (the nominal run fails: the optimiser's constraint is -1 everywhere near it): the
    rate scale is doubled up to the walk's best point, COBYQA starts there, and within the budget it ends on a
    feasible pair, the best feasible point evaluated, with the walk and the start in its record."""
    used: list[int] = []
    s = fake_cascade(used)
    how = T.optimiser(s)
    assert len(s.points) <= T.BUDGET and how["evaluations"] == len(s.points) == len(used)
    walk = how["walk"]
    assert walk["gain"] == "rate_p_scale" and walk["direction"] == "up"
    assert how["start"]["att_p_scale"] == 1.0 and how["start"]["rate_p_scale"] >= 16.0  # not the -4.9 points
    best = s.best()
    assert best is not None and best["feasible"] and best["gains"]["att_p_scale"] >= 1.5
    assert best["objective_deg"] == min(p["objective_deg"] for p in s.points if p["feasible"])
    assert "walk of rate_p_scale" in how["method"]


def test_a_tuned_gain_within_the_tolerance_of_its_ranges_end_is_flagged():
    """The geometric law's k_R at the top of its range and k_W inside it: only k_R is at the edge (the optimum may lie
    beyond, and the record says so)."""
    k_r, k_w = T.TUNED_GAINS["GeometricController"]
    assert T.at_edge((k_r, k_w), {"k_R": k_r.hi * 0.999, "k_W": math.sqrt(k_w.lo * k_w.hi)}) == ["k_R"]
    assert T.at_edge((k_r, k_w), {"k_R": k_r.lo * 1.5, "k_W": k_w.lo * 1.5}) == []


def test_from_feasible_or_informative_defaults_the_optimiser_starts_at_the_defaults_without_a_walk():
    """A default whose nominal run completes (the paper's method's: its constraint's slack says which way to go) starts
    the optimiser at the defaults, and the record says so."""
    s = fake_search(
        "AdaptiveUSDEController", lambda v: v["k"] * v["Gamma"] >= 0.5, lambda v: v["k"] / v["Gamma"] + 0.01 * v["theta_min"]
    )
    how = T.optimiser(s)
    assert how["walk"] is None and "from the defaults" in how["method"]
    assert how["start"] == {g.name: T.default("AdaptiveUSDEController", g) for g in T.TUNED_GAINS["AdaptiveUSDEController"]}
