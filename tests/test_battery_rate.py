"""Batteries at the machine's rate (docs/performance.md): the lean metrics of a battery run are the full metrics' numbers
bit for bit, a round's runs go to Dask in a few batched tasks with the same results as one task per run, and
robustness.json counts the runs, their summed run time, their loops' own time and the wall time."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from quadcosim.benchmark import robustness as R
from quadcosim.benchmark import speed
from quadcosim.cosim import metrics as M
from quadcosim.cosim import metrics_lean as ML
from quadcosim.engine.sums import piece_sums
from quadcosim.sweeps.batch import Batches
from quadcosim.sweeps.child import run_one

KIND = "native-fmi2"
SHORT = R.Config(stop=3.0, draws=1, max_delay=8, octave_steps=1, max_scale=4.0, min_torque=0.5, timeout=120.0)
TWENTY = R.Config(stop=20.0, draws=1, max_delay=8, octave_steps=1, max_scale=4.0, min_torque=0.5, timeout=120.0)


@pytest.fixture(autouse=True)
def _session_fmus(session_build: Path) -> Path:
    """The session's FMUs as build/ of the working folder (a checkout in CI has no build/)."""
    return session_build


def same(lean, full, path: str = "metrics") -> None:
    """Every value of `lean` is at the same path of `full`, equal bit for bit (a float's sign and NaN included)."""
    if isinstance(lean, dict):
        assert isinstance(full, dict), path
        for k, v in lean.items():
            assert k in full, f"{path}.{k}"
            same(v, full[k], f"{path}.{k}")
    elif isinstance(lean, list):
        assert isinstance(full, list) and len(lean) == len(full), path
        for i, (a, b) in enumerate(zip(lean, full, strict=True)):
            same(a, b, f"{path}[{i}]")
    elif isinstance(lean, float):
        assert isinstance(full, float), path
        assert np.float64(lean).tobytes() == np.float64(full).tobytes() or (math.isnan(lean) and math.isnan(full)), (
            path,
            lean,
            full,
        )
    else:
        assert lean == full, (path, lean, full)


def probes(subject: R.Subject, config: R.Config) -> list:
    """Loops of every kind a battery runs (benchmark/speed.py's sample: nominal, delays on both sides, heavier and
    lighter plants, a torque limit, noise, a Monte Carlo draw, an excited run), and a delay the loop does not survive."""
    return [*speed.probes(subject, config), R.loop(subject, config, actuator={"delay": 40}, name="delay")]


@pytest.mark.parametrize("model", ["AdaptiveUSDEController", "CascadePIDController", "GeometricController"])
def test_a_lean_run_gives_the_full_metrics_numbers_bit_for_bit(model):
    """Every number of a lean run (the record of the columns the battery reads, one vectorised pass) equals the full
    run's at the same key, bit for bit, with the same status, error and failure time, on every kind of probe of a 20 s
    loop (three chunks of the master's record: the sums cross its chunk boundaries)."""
    subject = R.builtin(model, KIND)
    kinds = set()
    for sc in probes(subject, TWENTY):
        full, lean = run_one(sc, 120.0), run_one(sc, 120.0, lean=True)
        assert (lean["status"], lean["error"], lean["fail_time_s"]) == (full["status"], full["error"], full["fail_time_s"])
        kinds.add(lean["status"])
        if full["metrics"]:
            same(lean["metrics"], full["metrics"])
            assert set(lean["metrics"]["tracking"]) == set(full["metrics"]["tracking"])
        assert ("spectra" in (lean["metrics"] or {})) == ("spectra" in (full["metrics"] or {}))
    assert "ok" in kinds


@pytest.mark.parametrize("chunk", [7, 1000, 4096])
def test_the_lean_sums_follow_the_chunks_of_the_record_they_replace(chunk):
    """Fed the same record in chunks of `chunk` rows, cosim.metrics' accumulator and the lean pass with that chunk agree
    bit for bit on every number the lean pass gives (the sums are per chunk, then added)."""
    subject = R.builtin("AdaptiveUSDEController", KIND)
    sc = R.loop(subject, R.Config(stop=10.0), actuator={"delay": 0}, name="nominal")
    res = sc.master().run(sink=None, keep=True)
    names = [c.name for c in res.columns]
    from quadcosim.cosim.runner import controller_model, signal_map

    acc = M.MetricsAccumulator(signal_map(sc, res.columns), sc.step, sc.start, sc.stop, controller_model(sc))
    for k0 in range(0, res.rows, chunk):
        acc.update(res.time[k0 : k0 + chunk], res.data[k0 : k0 + chunk])
    lean = ML.columns(sc)
    data = res.data[:, [names.index(n) for n in lean]]
    got = ML.compute(res.time, np.ascontiguousarray(data), ML.signal_map(sc, lean), sc, chunk)
    same(got, acc.result())


def test_the_compiled_piece_sums_add_in_row_order_as_numpy_accumulate():
    """engine.sums adds each piece's columns down the rows, as numpy's accumulate does (its last row), bit for bit, on
    a row-major block and on the transpose of one."""
    x = np.random.default_rng(7).standard_normal((5000, 6)) * np.logspace(-12, 12, 6)
    edges = [0, 1, 9, 4096, 4999, 5000]
    for block in (x, np.ascontiguousarray(x.T).T):
        assert piece_sums(block, edges).tobytes() == piece_sums(block, edges, compiled=False).tobytes()
    expected = np.array([np.add.accumulate(x[a:b], axis=0)[-1] for a, b in zip(edges, edges[1:], strict=False)])
    assert piece_sums(x, edges).tobytes() == expected.tobytes()


def test_a_round_is_dealt_to_tasks_of_decreasing_size_each_run_once():
    """With two worker threads a round of 100 runs goes to tasks of decreasing size (the first a quarter of the runs,
    each the GUIDE x threads-th part of those left, the last ones of one run), every run in exactly one and the first
    runs dealt in turn; `per_task` 1 gives one task per run; a round of fewer runs than threads, one task per run."""
    from quadcosim.sweeps.batch import GUIDE, guided

    b = Batches(workers=2)
    b.client = SimpleNamespace(nthreads=lambda: {"a": 1, "b": 1})
    groups = b.groups(100)
    sizes = [len(g) for g in groups]
    assert sizes[0] == -(-100 // (GUIDE * 2)) and sizes == sorted(sizes, reverse=True) and sizes[-3:] == [1, 1, 1]
    assert 8 <= len(groups) <= 20
    assert sorted(n for g in groups for n in g) == list(range(100))
    assert [g[0] for g in groups] == list(range(len(groups)))
    assert guided(100, 2) == groups and guided(1, 2) == [[0]] and guided(0, 2) == []
    assert len(b.groups(1)) == 1
    assert len(Batches(workers=2, per_task=1).groups(100)) == 100


def test_batched_tasks_on_dask_give_the_batteries_of_one_run_per_task_and_of_the_full_metrics():
    """The batteries of two controllers on a local Dask cluster of two workers, the runs batched per task, equal bit for
    bit those with one task per run, and those of full (not lean) runs in this process."""
    subjects = [R.builtin(m, KIND) for m in ("USDEController", "INDIController")]
    got = {}
    for name, kw in (("batched", {"workers": 2}), ("one per task", {"workers": 2, "per_task": 1})):
        with Batches(timeout=SHORT.timeout, **kw) as b:
            got[name] = R.run_batteries(subjects, SHORT, b)
            assert b.runs > 20 and b.engine_s > 0
    with Batches(workers=0, timeout=SHORT.timeout, lean=False) as b:
        got["full"] = R.run_batteries(subjects, SHORT, b)
    assert all(r["complete"] for r in got["full"])
    as_json = {k: json.dumps(v, sort_keys=True) for k, v in got.items()}
    assert as_json["batched"] == as_json["one per task"] == as_json["full"]


def test_robustness_json_counts_the_runs_their_run_time_and_the_wall_time(tmp_path, monkeypatch):
    """`quadcosim robustness --quick --constraint grid --workers 0` (on a smaller quick battery) writes into
    robustness.json the number of runs it made, their summed wall time, their loops' own time (as the runs report
    them) and the wall time, each consistent with the others."""
    from quadcosim.cli import main as cli_main
    from quadcosim.sweeps import batch as B

    monkeypatch.setattr(R, "QUICK", R.Config(stop=2.5, draws=1, max_delay=2, octave_steps=1, max_scale=2.0, min_torque=4.0))
    seen = []
    real = B.run_task

    def counted(*args, **kw):
        seen.append(real(*args, **kw))
        return seen[-1]

    monkeypatch.setattr(B, "run_task", counted)
    out = tmp_path / "rob"
    assert cli_main(["robustness", "--quick", "--constraint", "grid", "--workers", "0", "--no-cache", "-o", str(out)]) == 0
    info = json.loads((out / "robustness.json").read_text())
    assert info["runs"] == len(seen) > 8
    assert info["run_s"] == pytest.approx(sum(r["wall_s"] for r in seen), rel=1e-9)
    assert info["engine_s"] == pytest.approx(sum(r.get("engine_s") or 0.0 for r in seen), rel=1e-9)
    assert 0.0 < info["engine_s"] < info["run_s"] < info["wall_s"]


@pytest.mark.parametrize(("period", "lines", "top"), [(2000, 48, 1000), (1000, 32, 500), (500, 16, 250), (997, 12, 100)])
def test_the_spectra_s_table_of_phases_is_the_basis_it_replaces_bit_for_bit(period, lines, top):
    """The spectra's basis taken from its table of exp(-2 pi i r / P) equals, element by element and bit for bit, the
    complex exponentials the basis was computed as before, at every chunk position of an 80 s run."""
    from plant_models.actuator import excitation_lines
    from quadcosim.cosim.spectra import SpectrumAccumulator

    m = np.asarray(excitation_lines(lines, top), dtype=np.int64)
    acc = SpectrumAccumulator(period, list(m), [0, 1, 2], [3, 4, 5], 0.001, 0.0, {"2-40": (2.0, 40.0)})
    for j0 in range(0, 80000, 8192):
        j = np.arange(j0, min(j0 + 8192, 80000), dtype=np.int64)[j0 % 7 :]
        residues = np.outer(m, j) % period
        direct = np.exp(-2j * math.pi * residues / period)
        assert acc.phases[residues].tobytes() == direct.tobytes()


def _direct_sums(acc, t: np.ndarray, data: np.ndarray, chunk: int) -> dict:
    """The spectra's window sums as SpectrumAccumulator.update computed them before the memoised basis: the basis built
    afresh (SpectrumAccumulator.basis, the expression update had) for every chunk of every window."""
    sums = {name: np.zeros((len(acc.m), 6), dtype=complex) for name in acc.windows}
    for k0 in range(0, len(t), chunk):
        tc, dc = t[k0 : k0 + chunk], data[k0 : k0 + chunk]
        k = np.rint((tc - acc.start) / acc.step).astype(np.int64)
        for name, (w0, n) in acc.windows.items():
            sel = (k >= w0) & (k < w0 + n)
            if not sel.any():
                continue
            sums[name] += acc.basis(k[sel] - w0, n) @ dc[np.ix_(sel, acc.cols)]
    return sums


@pytest.mark.parametrize(("period", "lines", "top", "chunk"), [(2000, 48, 1000, 8192), (1000, 32, 500, 3000), (50, 3, 25, 777)])
def test_the_memoised_spectra_basis_gives_the_sums_of_the_basis_built_per_chunk_bit_for_bit(period, lines, top, chunk):
    """The spectra's window sums equal bit for bit those of the basis built afresh for every chunk, on a run whose
    bases are built and stored (the first), on runs that take them from the process's store (the next), with a store
    too small to keep one (every basis built) and on a record with a gap (offsets not consecutive: built directly)."""
    from plant_models.actuator import excitation_lines
    from quadcosim.cosim import spectra as SP

    m = list(excitation_lines(lines, top))
    windows = {"0-2": (0.0, 2.0), "2-40": (2.0, 40.0), "40-42": (40.0, 42.0), "42-80": (42.0, 80.0)}
    t = np.arange(80001) * 0.001
    data = np.random.default_rng(period).standard_normal((len(t), 9)) * np.logspace(-3, 3, 9)
    gap = np.r_[0:30000, 30007:80001]
    cases = (("first", None, None, False), ("stored", None, None, True), ("small", 1, None, False), ("gap", None, gap, None))
    try:
        for label, limit, rows, hit in cases:
            if label in ("first", "small"):
                SP.BASES.clear()
            old, SP.BASES.limit = SP.BASES.limit, limit or SP.BASES.limit
            tt, dd = (t, data) if rows is None else (t[rows], data[rows])
            acc = SP.SpectrumAccumulator(period, m, [0, 1, 2], [3, 4, 5], 0.001, 0.0, windows)
            hits = SP.BASES.hits
            for k0 in range(0, len(tt), chunk):
                acc.update(tt[k0 : k0 + chunk], dd[k0 : k0 + chunk])
            SP.BASES.limit = old
            direct = _direct_sums(acc, tt, dd, chunk)
            assert set(acc.sums) == set(direct) and acc.windows, label
            for name, s in acc.sums.items():
                assert s.tobytes() == direct[name].tobytes(), (label, name)
            assert hit is None or (SP.BASES.hits > hits) == hit, label
    finally:
        SP.BASES.clear()


def test_a_measurements_margins_computed_by_a_worker_are_those_computed_here_bit_for_bit():
    """The margins of a measurement's runs computed by a worker of a local Dask cluster (the Call margins.measure
    hands over) equal bit for bit those computed in this process from the same runs, with and without the multi-loop
    disk margin, and a whole measurement driven on the cluster gives the margins of one driven without a cluster."""
    from quadcosim.benchmark import margins as MG
    from quadcosim.sweeps.batch import Call

    subject, config = R.builtin("AdaptiveUSDEController", KIND), R.Config(stop=10.0, timeout=120.0)
    with Batches(workers=0, timeout=config.timeout) as b:
        results = b.run(MG.excited_runs(subject, config))
        here = [MG.margins_of(results, multiloop) for multiloop in (True, False)]
        local = R.drive(MG.measure(subject, config), b)
    with Batches(workers=2, timeout=config.timeout) as b:
        there = b.run([Call(MG.margins_of, (results, multiloop)) for multiloop in (True, False)])
        driven = R.drive(MG.measure(subject, config), b)
        assert b.runs == 4
    axes = here[0]["inertias"][0]["axes"]
    assert isinstance(axes["roll"]["disk_margin"], float) and isinstance(
        here[0]["inertias"][0]["multiloop"]["disk_margin"], float
    )
    as_json = [json.dumps(m, sort_keys=True) for m in (*here, *there, local, driven)]
    assert as_json[0] == as_json[2] == as_json[4] == as_json[5] and as_json[1] == as_json[3]
