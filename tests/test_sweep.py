"""Sweeps on Dask: the file format, the plan, durable recording, resume, worker loss, and agreement with `quadcosim run`."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from quadcosim import cli
from quadcosim.cosim.results import write_folder_manifest
from quadcosim.errors import ScenarioError
from quadcosim.sweeps import parse as SW
from quadcosim.sweeps.plan import run_id
from quadcosim.sweeps.record import RunRecord, columns_for, read_rows

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "scenarios" / "paper.toml"
pytestmark = pytest.mark.integration

psutil = pytest.importorskip("psutil")
pytest.importorskip("distributed")

DEADLINE = 240  # s: no sweep subprocess of this file may take longer
# The console script users run (`python -m quadcosim.cli` would load cli.py twice, as __main__ and as a module).
QUADCOSIM = [str(Path(sys.executable).with_name("quadcosim"))]

# J_a0, J_a1 of the paper's plant (the FMU defaults; paper.toml sets none), which inertia_scale_a multiplies.
PAPER_J = {"x": (0.16, 0.5), "y": (0.16, 0.8), "z": (0.32, 0.6)}

TWO_RUNS = f"""
[sweep]
name = "two"
base = "{PAPER}"
controllers = ["AdaptiveUSDEController", "ESOController"]
stop = 3.0

[parameters]
"plant.dist_amp" = 0.3

[summary]
metrics = ["tracking.0-2.roll.rmse_deg", "tracking.all.pitch.sigma_e_deg", "effort.all.total.tv"]
"""

FORTY_RUNS = f"""
[sweep]
name = "forty"
base = "{PAPER}"
controllers = ["AdaptiveUSDEController", "USDEController"]
stop = 2.0
seed = 11
draws = 5

[grid]
"controller.k" = [0.01, 0.02]
"controller.k_Theta" = [5.0, 6.0]

[random]
inertia_scale_y = {{ dist = "uniform", low = 0.7, high = 1.3 }}
"plant.dist_freq" = {{ dist = "normal", mean = 1.0, std = 0.3, low = 0.2 }}

[summary]
metrics = ["tracking.0-2.pitch.rmse_deg", "tracking.all.yaw.iae"]
"""

FAILING = f"""
[sweep]
name = "failing"
base = "{PAPER}"
controllers = ["AdaptiveUSDEController"]
stop = 2.0

[grid]
"controller.k_Omega" = [10.0, 2000.0]
"plant.pitch0" = [0.5, 1.56]

[summary]
metrics = ["tracking.all.roll.rmse_deg"]
"""


def _runs(n: int, name: str, stop: float = 2.0) -> str:
    """A sweep of n runs of one controller (n random draws of the roll inertia)."""
    return f"""
[sweep]
name = "{name}"
base = "{PAPER}"
controllers = ["AdaptiveUSDEController"]
stop = {stop}
seed = 3
draws = {n}

[random]
inertia_scale_x = {{ dist = "uniform", low = 0.8, high = 1.2 }}

[summary]
metrics = ["tracking.all.roll.rmse_deg"]
"""


def _write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _cli(*args: str, timeout: float = DEADLINE) -> subprocess.CompletedProcess:
    return subprocess.run([*QUADCOSIM, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def _sweep(path: Path, out: Path, fmu_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    return _cli("sweep", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir), "--no-progress", *extra)


def _toml_value(v) -> str:
    return repr(float(v)) if isinstance(v, float) else repr(v)


def _direct_metrics(
    tmp_path: Path, fmu_dir: Path, tag: str, controller: str, stop: float, plant: dict[str, float], ctrl: dict[str, float]
) -> dict:
    """`quadcosim run` of a scenario file written by hand with these parameters; its metrics.json."""

    def table(d: dict[str, float]) -> str:
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in d.items()) + " }"

    text = (
        f'[scenario]\nname = "direct_{tag}"\nstop = {stop}\nstep = 0.001\nalgorithm = "gauss-seidel"\n\n'
        f'[components.plant]\nfmu = "QuadrotorPlant"\nparameters = {table(plant)}\n\n'
        f'[components.reference]\nfmu = "AttitudeReference"\n\n'
        f'[components.controller]\nfmu = "{controller}"\nparameters = {table(ctrl)}\n'
    )
    sc = _write(tmp_path, text, f"direct_{tag}.toml")
    out = tmp_path / f"direct_{tag}"
    res = _cli("run", str(sc), "--fmu-dir", str(fmu_dir), "--out", str(out), "--no-plots", timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads((out / "metrics.json").read_text())


def _same_metrics(recorded: dict, direct: dict) -> None:
    for section in ("tracking", "effort", "estimation", "samples", "windows", "rows", "completed"):
        assert recorded[section] == direct[section], section


def _rows_by_id(out: Path) -> dict[str, dict[str, str]]:
    with open(out / "runs.csv", encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    ids = [r["id"] for r in rows]
    assert len(ids) == len(set(ids)), "a run is recorded twice"
    return {r["id"]: r for r in rows}


# ------------------------------------------------------------------------------------------ plan (no runs)


def test_plan_is_the_product_and_repeats_exactly(fmu_dir, tmp_path):
    """Controllers x grid x draws runs, unique ids, the same numbers on every load, the same draws for every controller."""
    path = _write(tmp_path, FORTY_RUNS)
    a, b = SW.load(path, fmu_dir).plan(), SW.load(path, fmu_dir).plan()
    assert len(a) == 2 * 2 * 2 * 5
    assert [r.id for r in a] == [r.id for r in b] and [r.values for r in a] == [r.values for r in b]
    assert len({r.id for r in a}) == len(a)
    first, second = ([r.values for r in a if r.controller == m] for m in ("AdaptiveUSDEController", "USDEController"))
    assert first == second
    for r in a:
        assert 0.7 <= r.values["inertia_scale_y"] <= 1.3 and r.values["plant.dist_freq"] >= 0.2
        plant = r.scenario.components["plant"].parameters
        assert plant["J_y0"] == r.values["inertia_scale_y"] * 0.16 and plant["J_y1"] == r.values["inertia_scale_y"] * 0.8
        assert plant["dist_freq"] == r.values["plant.dist_freq"]
        assert r.scenario.controller.model == r.controller and r.scenario.stop == 2.0
    other = SW.load(_write(tmp_path, FORTY_RUNS.replace("seed = 11", "seed = 12"), "other.toml"), fmu_dir).plan()
    assert [r.values["inertia_scale_y"] for r in other] != [r.values["inertia_scale_y"] for r in a]


def test_draws_follow_the_documented_formula(fmu_dir, tmp_path):
    """Draw i of a uniform variable is low + (high - low) u with u from sha256("seed/name/i/0"), as docs/sweeps.md says."""
    plan = SW.load(_write(tmp_path, _runs(4, "formula")), fmu_dir).plan()
    for r in plan:
        digest = hashlib.sha256(f"3/inertia_scale_x/{r.draw}/0".encode()).digest()
        u = ((int.from_bytes(digest[:8], "big") >> 11) + 0.5) / 2**53
        assert r.values["inertia_scale_x"] == 0.8 + (1.2 - 0.8) * u


def test_more_draws_or_variables_keep_the_existing_draws(fmu_dir, tmp_path):
    """Raising `draws` keeps the earlier runs' ids; adding a random variable leaves the other variable's draws alone."""
    small = SW.load(_write(tmp_path, _runs(3, "grow"), "a.toml"), fmu_dir).plan()
    big = SW.load(_write(tmp_path, _runs(6, "grow"), "b.toml"), fmu_dir).plan()
    assert [r.id for r in big[:3]] == [r.id for r in small]
    more = _runs(3, "grow").replace("[summary]", '"plant.yaw0" = { dist = "uniform", low = 0.0, high = 0.1 }\n\n[summary]')
    wider = SW.load(_write(tmp_path, more, "c.toml"), fmu_dir).plan()
    assert [r.values["inertia_scale_x"] for r in wider] == [r.values["inertia_scale_x"] for r in small]


def test_run_id_hashes_the_whole_run(fmu_dir, tmp_path):
    """Two runs differing only in one parameter (or only in the stop time) get different ids; equal runs equal ids."""
    plan = SW.load(_write(tmp_path, TWO_RUNS), fmu_dir).plan()
    sc = plan[0].scenario
    assert run_id(sc) == plan[0].id
    assert run_id(sc.with_parameters({"controller.Gamma": 24.0})) != plan[0].id
    assert run_id(sc.with_settings(stop=4.0)) != plan[0].id


# ------------------------------------------------------------------------------------------ malformed files

GOOD = f"""
[sweep]
base = "{PAPER}"
controllers = ["AdaptiveUSDEController"]
stop = 2.0
seed = 1
draws = 2

[grid]
"controller.Gamma" = [5, 25]

[random]
inertia_scale_x = {{ dist = "uniform", low = 0.7, high = 1.3 }}

[summary]
metrics = ["tracking.all.roll.rmse_deg"]
"""

MISTAKES = [
    # (what is wrong, replace this, with that, key the message must name, words it must contain)
    ("unknown key", "stop = 2.0", "stop = 2.0\nstpo = 3.0", "sweep.stpo", "unknown key"),
    ("unknown table", "[summary]", "[sumary]\nx = 1\n\n[summary]", "sumary", "unknown key"),
    ("wrong type", "draws = 2", 'draws = "two"', "sweep.draws", "expected an integer"),
    ("out of range", "[5, 25]", "[5, -25]", 'grid."controller.Gamma"', "outside the allowed range"),
    ("missing base", f'base = "{PAPER}"', "", "sweep.base", "missing"),
    ("base not found", f'base = "{PAPER}"', 'base = "no_such.toml"', "sweep.base", "no such scenario file"),
    ("unknown controller", '["AdaptiveUSDEController"]', '["PIDController"]', "sweep.controllers[0]", "must be one of"),
    (
        "parameter the controller lacks",
        '"controller.Gamma"',
        '"controller.omega0"',
        'grid."controller.omega0"',
        "has no parameter",
    ),
    ("empty range", "low = 0.7, high = 1.3", "low = 1.3, high = 0.7", "random.inertia_scale_x.high", "must be greater"),
    ("unknown distribution", 'dist = "uniform"', 'dist = "lognormal"', "random.inertia_scale_x.dist", "must be one of"),
    ("random without seed", "seed = 1\n", "", "sweep.seed", "missing"),
    ("window outside the run", "tracking.all.roll", "tracking.42-80.roll", "summary.metrics[0]", "window"),
    ("unknown metric quantity", "roll.rmse_deg", "roll.rmse_furlongs", "summary.metrics[0]", "is not one of"),
    ("stop off the step grid", "stop = 2.0", "stop = 2.0005", "sweep.stop", "whole number of steps"),
    ("grid not a list", "[5, 25]", "5", 'grid."controller.Gamma"', "list"),
    (
        "fixed parameter out of range",
        "[grid]",
        '[parameters]\n"plant.substeps" = 0\n\n[grid]',
        'parameters."plant.substeps"',
        "outside the allowed range",
    ),
    (
        "controller parameter unknown",
        "[grid]",
        "[controller_parameters.AdaptiveUSDEController]\nomega0 = 5.0\n\n[grid]",
        "controller_parameters.AdaptiveUSDEController.omega0",
        "has no parameter",
    ),
    ("not TOML", "[grid]", "[grid", "", "not valid TOML"),
]


@pytest.mark.parametrize("what,old,new,key,words", MISTAKES, ids=[m[0] for m in MISTAKES])
def test_malformed_sweep_file_exits_2_naming_file_and_key(fmu_dir, tmp_path, capsys, what, old, new, key, words):
    """Each kind of mistake gives exit status 2 and one message naming the file, the key and the problem, no traceback."""
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new, 1))
    rc = cli.main(["sweep", str(path), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert str(path) in err and words in err and "Traceback" not in err
    if key:
        assert f": {key}: " in err
    with pytest.raises(ScenarioError):
        SW.load(path, fmu_dir)
    assert not (tmp_path / "out").exists()


def test_good_file_of_the_mistakes_is_accepted(fmu_dir, tmp_path):
    """The file the mistakes are made in is itself valid (so each mistake above is what is rejected)."""
    assert len(SW.load(_write(tmp_path, GOOD), fmu_dir).plan()) == 4


def test_existing_record_without_resume_exits_2(fmu_dir, tmp_path, capsys):
    """A results folder that already holds runs.csv is never appended to without --resume."""
    path = _write(tmp_path, GOOD)
    sweep = SW.load(path, fmu_dir)
    out = tmp_path / "out"
    RunRecord(out / "runs.csv", columns_for(sweep.varied, sweep.recorded_metrics), resume=False).close()
    write_folder_manifest(out, "sweep", folders=["runs"], files=["sweep.json", "runs.csv"], summary=[])
    before = (out / "runs.csv").read_bytes()
    rc = cli.main(["sweep", str(path), "--fmu-dir", str(fmu_dir), "--out", str(out), "--no-progress"])
    assert rc == 2 and "--resume" in capsys.readouterr().err
    assert (out / "runs.csv").read_bytes() == before


# ------------------------------------------------------------------------------------------ the record


def test_record_appends_once_and_cuts_a_torn_row(tmp_path):
    """An id is written once; a torn last line is cut on reopening; other columns refuse to resume."""
    cols = columns_for(["controller.Gamma"], ["tracking.all.roll.rmse_deg"])
    path = tmp_path / "runs.csv"
    with RunRecord(path, cols, resume=False) as rec:
        assert rec.append({"id": "a", "controller": "X", "status": "ok", "tracking.all.roll.rmse_deg": 0.1})
        assert not rec.append({"id": "a", "controller": "X", "status": "ok", "tracking.all.roll.rmse_deg": 0.2})
        assert rec.append({"id": "b", "controller": "X", "status": "failed", "error": "line one\nline, two"})
    with open(path, "a", encoding="utf-8") as f:
        f.write("c,X,,5,ok")  # a write cut short: no newline
    rec = RunRecord(path, cols, resume=True)
    rec.close()
    assert rec.torn and sorted(rec.rows) == ["a", "b"]
    assert float(rec.rows["a"]["tracking.all.roll.rmse_deg"]) == 0.1 and "line, two" in rec.rows["b"]["error"]
    assert [r["id"] for r in read_rows(path)] == ["a", "b"]
    with pytest.raises(Exception, match="other columns"):
        RunRecord(path, cols[:-1], resume=True)


# ------------------------------------------------------------------------------------------ sweeps on Dask


@pytest.fixture(scope="module")
def two(fmu_dir, tmp_path_factory):
    """The 2-run sweep on a local cluster of 2 workers reading the FMUs from the shared --fmu-dir."""
    tmp = tmp_path_factory.mktemp("two")
    path, out = _write(tmp, TWO_RUNS), tmp / "out"
    res = _sweep(path, out, fmu_dir, "--workers", "2")
    assert res.returncode == 0, res.stderr
    return path, out, tmp


def test_two_run_sweep_matches_quadcosim_run(fmu_dir, two):
    """Each run of a 2-run sweep records exactly the metrics `quadcosim run` of the same parameters gives."""
    path, out, tmp_path = two
    rows = _rows_by_id(out)
    plan = SW.load(path, fmu_dir).plan()
    assert sorted(rows) == sorted(r.id for r in plan)
    for r in plan:
        row = rows[r.id]
        assert row["status"] == "ok" and row["error"] == ""
        direct = _direct_metrics(tmp_path, fmu_dir, r.id, r.controller, 3.0, {"dist_amp": 0.3}, {})
        recorded = json.loads((out / "runs" / f"{r.id}.json").read_text())["metrics"]
        _same_metrics(recorded, direct)
        assert float(row["tracking.0-2.roll.rmse_deg"]) == direct["tracking"]["0-2"]["roll"]["rmse_deg"]
        assert float(row["tracking.all.pitch.sigma_e_deg"]) == direct["tracking"]["all"]["pitch"]["sigma_e_deg"]
        assert float(row["effort.all.total.tv"]) == direct["effort"]["all"]["total"]["tv"]


def _stop_all(procs: list[subprocess.Popen]) -> None:
    for proc in procs:
        if proc.poll() is None:
            kids = psutil.Process(proc.pid).children(recursive=True)
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=15)
            for k in kids:
                try:
                    k.kill()
                except psutil.NoSuchProcess:
                    pass


def test_sweep_on_an_existing_scheduler_with_uploaded_fmus(fmu_dir, two, tmp_path):
    """`--scheduler` runs on a `dask scheduler` + `dask worker` pair, the FMUs uploaded: same ids, same numbers."""
    path, local_out, _ = two
    sched_file = tmp_path / "scheduler.json"
    dask = [str(Path(sys.executable).with_name("dask"))]
    procs = [
        subprocess.Popen(
            [*dask, "scheduler", "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        _wait_for(lambda: sched_file.is_file() and sched_file.stat().st_size > 0, 60, "the scheduler")
        address = json.loads(sched_file.read_text())["address"]
        procs.append(
            subprocess.Popen(
                [
                    *dask,
                    "worker",
                    address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--local-directory",
                    str(tmp_path / "worker"),
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        out = tmp_path / "out"
        bad = _sweep(path, out, fmu_dir, "--scheduler", address, "--workers", "2")
        assert bad.returncode == 2 and "--workers" in bad.stderr
        res = _sweep(path, out, fmu_dir, "--scheduler", address, "--upload-fmus")
        assert res.returncode == 0, res.stderr
        assert f"Dask scheduler {address}" in res.stderr
        # The worker's copies (its local directory is removed when it shuts down).
        assert list((tmp_path / "worker").rglob("quadcosim-fmus/*/*-AdaptiveUSDEController.fmu"))
    finally:
        _stop_all(procs[::-1])
    remote, local = _rows_by_id(out), _rows_by_id(local_out)
    assert sorted(remote) == sorted(local)
    for rid in local:
        assert (
            json.loads((out / "runs" / f"{rid}.json").read_text())["metrics"]["tracking"]
            == json.loads((local_out / "runs" / f"{rid}.json").read_text())["metrics"]["tracking"]
        )


@pytest.fixture(scope="module")
def forty(fmu_dir, tmp_path_factory):
    """The 40-run sweep (2 controllers x 2 x 2 grid x 5 draws, 2 s each) on a local cluster of 2 workers."""
    tmp = tmp_path_factory.mktemp("forty")
    path, out = _write(tmp, FORTY_RUNS), tmp / "out"
    res = _sweep(path, out, fmu_dir, "--workers", "2")
    assert res.returncode == 0, res.stderr
    return path, out, tmp


def test_forty_run_sweep_matches_quadcosim_run(fmu_dir, forty):
    """Runs picked across the 40-run sweep record exactly what `quadcosim run` of their parameters gives."""
    path, out, tmp = forty
    rows = _rows_by_id(out)
    plan = SW.load(path, fmu_dir).plan()
    assert sorted(rows) == sorted(r.id for r in plan) and all(rows[r.id]["status"] == "ok" for r in plan)
    for r in (plan[0], plan[17], plan[-1]):
        row = rows[r.id]
        s = float(row["inertia_scale_y"])
        plant = {"J_y0": s * PAPER_J["y"][0], "J_y1": s * PAPER_J["y"][1], "dist_freq": float(row["plant.dist_freq"])}
        ctrl = {"k": float(row["controller.k"]), "k_Theta": float(row["controller.k_Theta"])}
        direct = _direct_metrics(tmp, fmu_dir, r.id, row["controller"], 2.0, plant, ctrl)
        _same_metrics(json.loads((out / "runs" / f"{r.id}.json").read_text())["metrics"], direct)
        assert float(row["tracking.0-2.pitch.rmse_deg"]) == direct["tracking"]["0-2"]["pitch"]["rmse_deg"]
        assert float(row["tracking.all.yaw.iae"]) == direct["tracking"]["all"]["yaw"]["iae"]


def test_summary_reports_the_recorded_distribution(fmu_dir, forty):
    """summary.json holds each controller's median, IQR and worst of the recorded values; summary.md links existing PNGs."""
    path, out, _ = forty
    summary = json.loads((out / "summary.json").read_text())
    rows = list(_rows_by_id(out).values())
    for model in ("AdaptiveUSDEController", "USDEController"):
        vals = np.array([float(r["tracking.0-2.pitch.rmse_deg"]) for r in rows if r["controller"] == model])
        s = summary["per_controller"][model]["metrics"]["tracking.0-2.pitch.rmse_deg"]
        assert s["n"] == 20 and s["median"] == float(np.median(vals)) and s["worst"] == float(vals.max())
        assert math.isclose(s["iqr"], float(np.percentile(vals, 75) - np.percentile(vals, 25)))
        assert summary["per_controller"][model]["failure_rate"] == 0.0
    heat = [h for h in summary["heatmaps"] if h["controller"] == "USDEController" and h["metric"] == "tracking.all.yaw.iae"]
    assert len(heat) == 1 and heat[0]["x"] == "controller.k" and heat[0]["y"] == "controller.k_Theta"
    cell = [
        float(r["tracking.all.yaw.iae"])
        for r in rows
        if r["controller"] == "USDEController" and float(r["controller.k"]) == 0.02 and float(r["controller.k_Theta"]) == 5.0
    ]
    assert len(cell) == 5 and heat[0]["median"][0][1] == float(np.median(cell))
    md = (out / "summary.md").read_text()
    links = [line[line.index("](") + 2 : -1] for line in md.splitlines() if line.startswith("![")]
    assert len(links) == len(summary["figures"]) == 2 + 2 * 2
    for link in links:
        assert "/" not in link and (out / link).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_failed_runs_are_recorded_and_the_sweep_goes_on(fmu_dir, tmp_path):
    """A diverging run and one the FMU refuses at initialization are recorded with their errors; the others complete."""
    path, out = _write(tmp_path, FAILING), tmp_path / "out"
    res = _sweep(path, out, fmu_dir, "--workers", "1")
    assert res.returncode == 0, res.stderr
    by = {(float(r["controller.k_Omega"]), float(r["plant.pitch0"])): r for r in _rows_by_id(out).values()}
    assert len(by) == 4
    assert by[10.0, 0.5]["status"] == "ok" and float(by[10.0, 0.5]["tracking.all.roll.rmse_deg"]) > 0
    diverged = by[2000.0, 0.5]
    assert diverged["status"] == "failed" and "pitch_limit" in diverged["error"] and diverged["tracking.all.roll.rmse_deg"] == ""
    assert 0.0 < float(diverged["fail_time_s"]) < 2.0
    for k_omega in (10.0, 2000.0):
        assert by[k_omega, 1.56]["status"] == "failed" and "pitch0" in by[k_omega, 1.56]["error"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["per_controller"]["AdaptiveUSDEController"]["failure_rate"] == 0.75
    assert "stopped" in (out / "summary.md").read_text()


def _sweep_process(path: Path, out: Path, fmu_dir: Path, *extra: str) -> subprocess.Popen:
    # SIGINT back to its default in the child: a test run started in the background (SIGINT ignored, as a
    # shell does for `cmd &`) would otherwise pass the ignored disposition on and Ctrl-C could not be tested.
    # A session of its own, as a terminal's foreground job has: Ctrl-C there reaches every process of the group.
    return subprocess.Popen(
        [*QUADCOSIM, "sweep", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir), "--no-progress", *extra],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait_for(cond, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _recorded(out: Path) -> int:
    try:
        return max(0, len((out / "runs.csv").read_text().splitlines()) - 1)
    except FileNotFoundError:
        return 0


def _stop(proc: subprocess.Popen) -> None:
    """Make sure a sweep process and everything it started are gone (a failed test must not leave a cluster behind)."""
    if proc.poll() is None:
        kids = psutil.Process(proc.pid).children(recursive=True)
        proc.kill()
        for k in kids:
            try:
                k.kill()
            except psutil.NoSuchProcess:
                pass
    proc.communicate(timeout=30)


def test_killed_worker_runs_are_retried_and_recorded_once(fmu_dir, tmp_path):
    """SIGKILL of a worker running a simulation: that run is redone elsewhere, the sweep completes, every run once."""
    path, out = _write(tmp_path, _runs(16, "kill")), tmp_path / "out"
    proc = _sweep_process(path, out, fmu_dir, "--workers", "2")
    try:

        def busy_worker():
            for w in psutil.Process(proc.pid).children():
                for c in w.children():
                    cmd = " ".join(c.cmdline())
                    if "quadcosim.sweeps.child" in cmd:
                        return w, c, cmd.split("-run-")[1].split("-")[0]
            return None

        _wait_for(lambda: _recorded(out) >= 2, 120, "the first runs")
        worker, child, in_flight = _wait_for(busy_worker, 60, "a worker with a run in flight")
        os.kill(worker.pid, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=DEADLINE)
    finally:
        _stop(proc)
    assert proc.returncode == 0, stderr
    assert not psutil.pid_exists(worker.pid)
    _wait_for(
        lambda: not psutil.pid_exists(child.pid) or child.status() == psutil.STATUS_ZOMBIE,
        10,
        "the killed worker's simulation process to end",
    )
    rows = _rows_by_id(out)
    plan = SW.load(path, fmu_dir).plan()
    assert sorted(rows) == sorted(r.id for r in plan)
    assert in_flight in rows and all(r["status"] == "ok" for r in rows.values())
    assert "recorded 16 of 16: 16 completed" in stdout


def test_interrupt_then_resume_loses_and_repeats_nothing(fmu_dir, tmp_path):
    """Ctrl-C at the terminal (SIGINT to the whole process group, workers included) after some runs: one line saying
    how many runs are recorded and how to resume, no traceback from the client or a worker, exit 130; they stay
    recorded, nothing is left running; --resume does only the rest, each run once."""
    path, out = _write(tmp_path, _runs(10, "resume")), tmp_path / "out"
    proc = _sweep_process(path, out, fmu_dir, "--workers", "1")
    try:
        _wait_for(lambda: _recorded(out) >= 3, 120, "three recorded runs")
        kids = psutil.Process(proc.pid).children(recursive=True)
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        _stop(proc)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("quadcosim sweep: interrupted: ") and " of 10 runs recorded in " in last, stderr
    assert f"quadcosim sweep {path} --out {out} --resume" in last, last
    _wait_for(
        lambda: not any(k.is_running() and k.status() != psutil.STATUS_ZOMBIE for k in kids), 20, "the cluster's processes to end"
    )
    first = (out / "runs.csv").read_text()
    k = len(first.splitlines()) - 1
    assert 3 <= k < 10 and first.endswith("\n")
    res = _sweep(path, out, fmu_dir, "--workers", "1", "--resume")
    assert res.returncode == 0, res.stderr
    assert f"10 runs; {k} already recorded, {10 - k} to run" in res.stderr
    assert f"ran {10 - k} run(s)" in res.stdout
    final = (out / "runs.csv").read_text()
    assert final.startswith(first)
    rows = _rows_by_id(out)
    assert sorted(rows) == sorted(r.id for r in SW.load(path, fmu_dir).plan())
    assert sorted(p.stem for p in (out / "runs").glob("*.json")) == sorted(rows)


def test_run_past_its_timeout_is_stopped_and_recorded_as_error(fmu_dir, tmp_path):
    """A run still going at the sweep's timeout is killed and reported as an error naming the timeout."""
    from quadcosim.sweeps.run import run_task

    spec = SW.load(_write(tmp_path, _runs(1, "slow", stop=20.0)), fmu_dir).plan()[0]
    t0 = time.perf_counter()
    res = run_task(spec.id, spec.scenario, None, 0.5)
    assert time.perf_counter() - t0 < 10
    assert res["status"] == "error" and "timeout of 0.5 s" in res["error"] and res["metrics"] is None


def test_run_with_an_unreadable_fmu_names_it(fmu_dir, tmp_path):
    """A worker that cannot read an FMU reports which one and how to fix it, without starting a simulation."""
    from quadcosim.sweeps.run import run_task

    spec = SW.load(_write(tmp_path, _runs(1, "nofmu")), fmu_dir).plan()[0]
    sc = spec.scenario.with_settings()
    sc.components["plant"].fmu = tmp_path / "missing" / "QuadrotorPlant.fmu"
    res = run_task(spec.id, sc, None, None)
    assert res["status"] == "error" and str(tmp_path / "missing" / "QuadrotorPlant.fmu") in res["error"]
    assert "--upload-fmus" in res["error"]


LEAN_RUNS = f"""
[sweep]
name = "lean"
base = "{PAPER}"
controllers = ["AdaptiveUSDEController", "ESOController"]
stop = 3.0
seed = 5
draws = 6

[random]
inertia_scale_y = {{ dist = "uniform", low = 0.7, high = 1.3 }}
"plant.dist_amp" = {{ dist = "uniform", low = 0.1, high = 0.4 }}

[summary]
metrics = ["tracking.all.roll.rmse_deg", "tracking.0-2.pitch.max_abs_deg", "effort.all.total.peak"]
divergence = {{ "tracking.all.yaw.max_abs_deg" = 11.46 }}
"""


def _same_at_every_key(lean, full, path: str = "metrics") -> None:
    """Every value of `lean` is at the same path of `full` and equal (floats bit for bit: JSON keeps repr)."""
    if isinstance(lean, dict):
        for k, v in lean.items():
            assert k in full, f"{path}.{k}"
            _same_at_every_key(v, full[k], f"{path}.{k}")
    else:
        assert lean == full, (path, lean, full)


def test_a_sweep_of_native_runs_batched_with_the_lean_metrics_records_what_one_task_per_run_with_the_full_does(
    native_dir, tmp_path
):
    """A sweep of the project's native FMUs whose recorded metrics are all lean ones runs them a few per task with the
    lean metrics (sweep.json says so) and records exactly the rows, cell for cell, of the same sweep run one task per
    run with the full metrics; each run's JSON holds the full metrics' numbers at every key it has; and --resume after
    a run's JSON is lost runs that one again, recording the same row."""
    from quadcosim.cosim.scenario import native_only
    from quadcosim.sweeps.run import run_sweep

    sweep = SW.load(_write(tmp_path, LEAN_RUNS), native_dir / "fmi2")
    assert all(native_only(r.scenario) for r in sweep.plan())
    outs = {"lean": tmp_path / "lean", "full": tmp_path / "full"}
    res = run_sweep(sweep, outs["lean"], workers=2, progress=False, echo=lambda s: None)
    assert res.complete and res.counts["ok"] == len(sweep.plan()) == 12
    run_sweep(sweep, outs["full"], workers=2, progress=False, echo=lambda s: None, full_metrics=True, per_task=1)
    kinds = {k: json.loads((d / "sweep.json").read_text())["run_metrics"] for k, d in outs.items()}
    assert kinds == {"lean": "lean", "full": "full"}
    rows = {k: _rows_by_id(d) for k, d in outs.items()}
    cells = ["status", "error", "fail_time_s", *sweep.recorded_metrics]
    assert {i: [r[c] for c in cells] for i, r in rows["lean"].items()} == {
        i: [r[c] for c in cells] for i, r in rows["full"].items()
    }
    for rid in rows["lean"]:
        lean, full = (json.loads((d / "runs" / f"{rid}.json").read_text())["metrics"] for d in outs.values())
        assert "iae" not in lean["tracking"]["all"]["roll"] and "iae" in full["tracking"]["all"]["roll"]
        _same_at_every_key(lean, full)
    lost = next(iter(rows["lean"]))
    (outs["lean"] / "runs" / f"{lost}.json").unlink()
    again = run_sweep(sweep, outs["lean"], workers=2, resume=True, progress=False, echo=lambda s: None)
    assert again.ran == 1 and again.complete
    assert _rows_by_id(outs["lean"])[lost]["tracking.all.roll.rmse_deg"] == rows["lean"][lost]["tracking.all.roll.rmse_deg"]


def test_native_runs_go_a_few_per_task_in_order_and_every_other_run_alone(monkeypatch):
    """Dispatch.tasks groups the runs of native FMUs consecutively, at most PER_TASK a task and about TASKS_PER_THREAD
    tasks per worker thread (`per_task` when given), every run exactly once, and gives every other run a task alone."""
    from quadcosim.sweeps import run as RUN

    monkeypatch.setattr(RUN, "native_only", lambda sc: sc == "native")
    runs = [(n, "native" if n % 10 else "python") for n in range(100)]
    tasks = RUN.Dispatch(lean=True).tasks(runs, threads=2)
    batched = [t for t in tasks if t[0][1] == "native"]
    assert [len(t) for t in batched] == [RUN.PER_TASK] * 11 + [2]
    assert [r for t in batched for r in t] == [r for r in runs if r[1] == "native"]
    assert [t for t in tasks if t[0][1] == "python"] == [[r] for r in runs if r[1] == "python"]
    few = RUN.Dispatch(lean=True).tasks(runs[:20], threads=2)
    assert len(few) == 2 + 6 and max(len(t) for t in few) == 3
    assert all(len(t) == 1 for t in RUN.Dispatch(lean=False, per_task=1).tasks(runs, threads=2))


def test_a_sweep_uses_the_lean_metrics_only_when_they_give_every_recorded_metric():
    """metrics_lean.gives: the tracking errors per axis (RMSE, largest, band entry) and the torque totals the lean
    metrics compute are theirs; sigma_e, IAE, the estimation's and per-axis effort are not."""
    from quadcosim.cosim.metrics_lean import gives

    for path in (
        "tracking.all.roll.rmse_deg",
        "tracking.42-80.yaw.max_abs_deg",
        "tracking.0-2.pitch.band_entry_s",
        "effort.all.total.peak",
        "effort.2-40.total.dtau_rms",
    ):
        assert gives(path), path
    for path in (
        "tracking.all.roll.iae",
        "tracking.all.pitch.sigma_e_deg",
        "effort.all.total.tv",
        "effort.all.roll.effort",
        "estimation.42-80.theta_rmse.y",
        "tracking.all.roll",
        "tracking.all.total.rmse_deg",
    ):
        assert not gives(path), path
