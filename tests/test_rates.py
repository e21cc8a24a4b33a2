"""The controller's sampling rate as a dimension of the robustness battery (quadcosim/benchmark/rates.py): the rates
are checked by name, a rate's configuration puts the controller (and only it) on its own step, the plant's rate is the
single-rate battery with its cache key, and the rankings are set side by side with every ordering that moves."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.benchmark import rates as RT
from quadcosim.benchmark import robustness as R
from quadcosim.cosim import scenario as S
from quadcosim.errors import UsageError
from quadcosim.sweeps.batch import Batches

KIND = "native-fmi2"
SHORT = R.Config(stop=3.0, draws=1, max_delay=4, octave_steps=1, max_scale=2.0, min_torque=1.0, timeout=120.0)


@pytest.fixture
def _session_fmus(session_build: Path) -> Path:
    """The session's FMUs as build/ of the working folder (a checkout in CI has no build/)."""
    return session_build


def test_rates_are_parsed_fastest_first_and_a_wrong_one_is_named():
    """1000,250,500 gives (1000, 500, 250) Hz; a rate whose period is no whole number of 1 ms steps, a word, zero and
    a repeated rate are one UsageError naming --controller-rates."""
    assert RT.parse_rates("1000, 250,500", R.QUICK) == (1000.0, 500.0, 250.0)
    for text, says in (
        ("1000,300", "not a whole multiple"),
        ("fast", "not a rate in Hz"),
        ("0", "must be > 0"),
        ("500,500", "twice"),
        ("2000", "not a whole multiple"),
    ):
        with pytest.raises(UsageError, match="--controller-rates") as err:
            RT.parse_rates(text, R.QUICK)
        assert says in str(err.value)


def test_the_plant_s_rate_is_the_single_rate_battery_and_the_others_a_controller_step():
    """At 1 kHz the configuration (and so every cache key) is the battery's own; at 250 Hz the controller steps every
    4 ms and the key differs."""
    assert RT.at_rate(R.QUICK, 1000.0) == R.QUICK
    assert RT.at_rate(R.QUICK, 1000.0).key() == R.QUICK.key() and "controller_step" not in R.QUICK.key()
    slow = RT.at_rate(R.QUICK, 250.0)
    assert slow.controller_step == 0.004 and slow.key() != R.QUICK.key() and slow.step == R.QUICK.step


def test_a_rate_s_loop_steps_the_controller_alone_on_its_own_step(_session_fmus):
    """The battery's loop at 250 Hz gives the controller components.controller.step = 4 ms and every other component
    the scenario's 1 ms; its nominal run completes with the torque held over four rows and differs from 1 kHz."""
    sub = R.builtin("AdaptiveController", KIND)
    sc = R.loop(sub, RT.at_rate(SHORT, 250.0), sensor={}, actuator={})
    assert sc.components["controller"].step == 0.004 and S.multirate(sc)
    assert all(c.step is None for n, c in sc.components.items() if n != "controller")
    slow = sc.master().run()
    fast = R.loop(sub, SHORT, sensor={}, actuator={}).master().run()
    i = [c.name for c in slow.columns].index("controller.tau_x")
    changed = np.flatnonzero(np.diff(slow.data[:, i]) != 0.0) + 1
    assert slow.error is None and len(changed) > 300 and np.all(changed % 4 == 0)
    assert not np.array_equal(slow.data[:, i], fast.data[:, i])


def test_a_rate_s_realistic_loop_steps_the_controller_alone_on_its_own_step(_session_fmus):
    """On the realistic loop at 250 Hz the controller steps every 4 ms and the mixer, rotors, IMU and estimator keep
    the scenario's 1 ms; the single-rate realistic loop has no component step of its own."""
    sub = R.builtin("AdaptiveController", KIND)
    real = dataclasses.replace(SHORT, loop="realistic")
    sc = R.loop(sub, RT.at_rate(real, 250.0))
    assert sc.components["controller"].step == 0.004 and S.multirate(sc)
    assert all(c.step is None for n, c in sc.components.items() if n != "controller")
    assert not S.multirate(R.loop(sub, real))


def test_a_rate_s_battery_runs_on_the_rate(_session_fmus):
    """The nominal run of a 250 Hz battery is the 250 Hz loop's (its steady RMSE, not the 1 kHz one's)."""
    sub = R.builtin("AdaptiveController", KIND)
    with Batches(workers=0, timeout=SHORT.timeout) as b:
        fast, slow = b.run([R.loop(sub, SHORT, name="nominal"), R.loop(sub, RT.at_rate(SHORT, 250.0), name="nominal")])
    assert R.steady_rmse(fast) is not None and R.steady_rmse(slow) is not None
    assert R.steady_rmse(fast) != R.steady_rmse(slow)


def test_the_rankings_side_by_side_name_each_place_and_every_ordering_that_moves():
    """Three rates, two rankings: the places, the orders (ties by "=", a missed constraint after "|") and the moves
    from each rate to the next, including a controller that loses its figure."""
    a, b, c = "AdaptiveUSDEController", "ESOController", "RBFNNController"
    by_rate = {
        1000.0: {"defaults": {a: (0, 1.0), b: (0, 2.0), c: (0, 3.0)}, "grid": {a: (0, 1.0), b: (0, 1.005), c: (0, 2.0)}},
        500.0: {"defaults": {a: (0, 2.5), b: (0, 2.0), c: (0, 3.0)}, "grid": {a: (0, 1.0), b: (0, 1.5), c: (0, 2.0)}},
        250.0: {"defaults": {a: (1, 0.5), b: (0, 2.0), c: (0, 3.0)}, "grid": {b: (0, 1.5), c: (0, 2.0)}},
    }
    gains = {r: {"grid": {b: {"omega0": 100.0 / (1000.0 / r)}}} for r in by_rate}
    s = RT.summary(by_rate, gains)
    assert s["rates_hz"] == [1000.0, 500.0, 250.0]
    defaults, grid = s["rankings"]
    assert defaults["by_rate"]["1000"]["places"] == {a: 1, b: 2, c: 3}
    assert defaults["by_rate"]["500"]["places"] == {a: 2, b: 1, c: 3}
    label = {m: CONTROLLERS[m].label for m in (a, b, c)}
    assert defaults["by_rate"]["250"]["order"] == f"{label[b]}, {label[c]} | {label[a]}"
    assert defaults["by_rate"]["250"]["places"][a] == 3 and not defaults["by_rate"]["250"]["figures"][a]["meets"]
    assert " = " in grid["by_rate"]["1000"]["order"]
    first, second = grid["moves"]
    assert first["from_hz"] == 1000.0 and len(first["changed"]) == 1 and "tied with" in first["changed"][0]
    assert any("no figure any more" in m for m in second["changed"])
    text = "\n".join(RT.section(s))
    assert "1000 Hz" in text and "250 Hz" in text and "none eligible" in text and "From 1000 Hz to 500 Hz" in text
    assert grid["by_rate"]["250"]["gains"] == {b: {"omega0": 25.0}} and "defaults" not in gains[250.0]
    assert f"Tuned gains of {label[b]}: 1000 Hz: omega0 = 100; 500 Hz: omega0 = 50; 250 Hz: omega0 = 25." in text


def test_the_study_at_two_rates_reports_both_rankings_side_by_side(_session_fmus, tmp_path):
    """quadcosim robustness --quick --constraint grid --controller-rates 1000,250 (in this process): robustness.json's
    `rates` holds both rates for the defaults' and the grid's rankings, the 1 kHz places are those of the study's own
    ranking, the 250 Hz batteries are cached under their own keys, and the report has the section."""
    import json

    from quadcosim.cli import main as cli_main

    out, cache = tmp_path / "rob", tmp_path / "cache"
    argv = ["robustness", "--quick", "--constraint", "grid", "--controller-rates", "1000,250", "--workers", "0"]
    assert cli_main([*argv, "-o", str(out), "--cache", str(cache), "--no-progress"]) == 0
    data = json.loads((out / "robustness.json").read_text())
    rates = data["rates"]
    assert rates["rates_hz"] == [1000.0, 250.0]
    assert [r["name"] for r in rates["rankings"]] == ["defaults", "grid"]
    defaults = rates["rankings"][0]["by_rate"]
    assert set(defaults) == {"1000", "250"}
    rank = {b["model"]: b["rank"] for b in data["batteries"]}
    place = defaults["1000"]["places"]
    assert all(place[m] <= place[n] for m in rank for n in rank if rank[m] < rank[n])  # the same order, ties shared
    assert len(list(cache.glob("*"))) >= 2 * 5
    grid = rates["rankings"][1]["by_rate"]
    assert grid["1000"]["gains"] == {m: {c["gain"]: c["best"]} for m, c in data["matched"]["controllers"].items()}
    assert set(grid["250"]["gains"]) <= set(grid["250"]["places"])
    assert "## The controller's sampling rate" in (out / "report.md").read_text()
