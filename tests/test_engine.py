"""The compiled engine (quadcosim.engine): the master's calls in C, equal to the Python master bit for bit on every
scenario and any wiring; the same errors, rows, deadline and stops; recording options; the cached build (atomic
under concurrent builds, a clear message without a compiler); picked by `auto` for native FMUs only."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from quadcosim.cli import main as cli_main
from quadcosim.cosim import scenario as S
from quadcosim.cosim.master import ComponentSpec, Master, RunResult, deadline
from quadcosim.cosim.sink import Column
from quadcosim.engine import build, compiled
from quadcosim.errors import EngineError, ScenarioError, SimulationError

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "scenarios" / "paper.toml"
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))  # every scenario of the project, with every component it has
pytestmark = pytest.mark.integration


def assert_same_run(a: RunResult, b: RunResult, what: str) -> None:
    """Same columns, steps, rows, times and values bit for bit, the same error (text, time, instance) and FMU log."""
    assert [c.name for c in a.columns] == [c.name for c in b.columns], what
    assert (a.steps, a.rows) == (b.steps, b.rows), what
    assert np.array_equal(a.time, b.time), what
    assert a.data.tobytes() == b.data.tobytes(), f"{what}: the recorded values differ"
    assert str(a.error) == str(b.error), what
    assert getattr(a.error, "time", None) == getattr(b.error, "time", None), what
    assert getattr(a.error, "instance", None) == getattr(b.error, "instance", None), what
    assert a.log == b.log, what


def both(sc: S.Scenario, **run: object) -> tuple[RunResult, RunResult]:
    """The run of `sc` by the compiled engine and by the Python master."""
    c = sc.with_settings(engine="compiled").master().run(**run)
    p = sc.with_settings(engine="python").master().run(**run)
    assert (c.engine, p.engine) == ("compiled", "python")
    return c, p


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_compiled_engine_equals_the_python_master_on_every_scenario(native_dir, path, version):
    """Every scenario file (all five controllers, Gauss-Seidel and Jacobi, the ones that stop early at the Euler
    singularity), over its native FMI 2 and FMI 3 FMUs for 1 s: the compiled run equals the master's exactly, error
    and rows included."""
    sc = S.load(path, native_dir / f"fmi{version}")
    sc = sc.with_settings(stop=min(sc.stop, sc.start + 1.0))
    c, p = both(sc)
    assert_same_run(c, p, f"{path.name}, FMI {version}")
    assert c.steps == (c.rows if c.error else round(1.0 / sc.step))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "jacobi_adaptive_usde", "paper_rbfnn"])
def test_compiled_engine_equals_the_python_master_over_80_s(native_dir, name):
    """The whole 80 s (inertia switch, disturbance), FMI 2: every recorded value equal."""
    c, p = both(S.load(ROOT / "scenarios" / f"{name}.toml", native_dir / "fmi2"))
    assert c.steps == 80_000 and c.error is None
    assert_same_run(c, p, name)


def two_loops(fmu_dir: Path, algorithm: str, stop: float = 0.5) -> Master:
    """Five instances, two of one FMU twice: two plants, each with its own controller (the paper's and the ESO), and
    one reference feeding both, wired by an explicit connection list."""
    comps = [
        ComponentSpec("ref", fmu_dir / "AttitudeReference.fmu", "reference", {"amp_roll": 0.1}),
        ComponentSpec("p1", fmu_dir / "QuadrotorPlant.fmu", "plant", {"roll0": 0.2}),
        ComponentSpec("c1", fmu_dir / "AdaptiveUSDEController.fmu", "controller", {"Gamma": 5.0}),
        ComponentSpec("p2", fmu_dir / "QuadrotorPlant.fmu", "plant", {"dist_amp": 0.4, "substeps": 2}),
        ComponentSpec("c2", fmu_dir / "ESOController.fmu", "controller", {"omega0": 80.0}),
    ]
    conns = []
    for plant, ctrl in (("p1", "c1"), ("p2", "c2")):
        conns += S.standard_connections(ctrl, plant, "ref")
    return Master(comps, conns, step=0.001, stop=stop, algorithm=algorithm)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("version", (2, 3))
def test_any_wiring_two_loops_of_five_instances(native_dir, algorithm, version):
    """N components and a connection list of the scenario's choosing (two instances of one FMU, Real and Integer
    parameters): the compiled engine's record equals the master's."""
    runs = []
    for engine in ("compiled", "python"):
        m = two_loops(native_dir / f"fmi{version}", algorithm)
        m.engine = engine
        runs.append(m.run())
    assert_same_run(*runs, f"two loops, {algorithm}, FMI {version}")
    assert runs[0].error is None and runs[0].data.shape == (500, 9 + 2 * 18 + 2 * 12)  # reference, plants, controllers


class ChunkSink:
    """Keeps the columns and every chunk it is given."""

    def __init__(self) -> None:
        self.columns: list[Column] = []
        self.chunks: list[tuple[np.ndarray, np.ndarray]] = []

    def set_columns(self, columns: list[Column]) -> None:
        self.columns = columns

    def write(self, time: np.ndarray, data: np.ndarray) -> None:
        self.chunks.append((time.copy(), data.copy()))  # the master reuses its buffer


def test_chosen_columns_and_decimation_are_the_same_in_both_engines(native_dir):
    """record= and every= give the chosen columns of every 7th step, chunk by chunk to the sink and in the result,
    the same in both engines and equal to the full record sliced."""
    sc = S.load(PAPER, native_dir / "fmi2").with_settings(stop=1.0)
    names = ["controller.tau_y", "plant.roll", "reference.roll_ref", "plant.G1_true_x"]
    full = sc.with_settings(engine="python").master().run()
    cols = [[c.name for c in full.columns].index(n) for n in names]
    got = []
    for engine in ("compiled", "python"):
        sink = ChunkSink()
        r = sc.with_settings(engine=engine).master().run(sink=sink, chunk=100, record=names, every=7)
        assert [c.name for c in r.columns] == [c.name for c in sink.columns] == names
        assert r.steps == 1000 and r.rows == 143 and r.error is None
        assert np.array_equal(np.concatenate([t for t, _ in sink.chunks]), r.time)
        assert np.concatenate([d for _, d in sink.chunks]).tobytes() == r.data.tobytes()
        assert all(len(t) <= 15 for t, _ in sink.chunks)  # 100 steps a chunk: 14 or 15 rows
        got.append(r)
    assert_same_run(*got, "record + every")
    assert np.array_equal(got[0].time, full.time[::7])
    assert got[0].data.tobytes() == np.ascontiguousarray(full.data[::7][:, cols]).tobytes()


def test_an_unknown_recorded_column_is_named(native_dir):
    """record= with a name that is no output: a ValueError naming it, before any FMU runs."""
    with pytest.raises(ValueError, match=r"record 'plant\.nope'"):
        S.load(PAPER, native_dir / "fmi2").master().run(record=["plant.nope"])


def test_a_run_the_fmus_stop_keeps_the_complete_rows(native_dir):
    """theta_min = -5 (paper_literal): the plant passes pitch_limit; both engines stop at the same step with the
    same message naming the instance, the call, the time and the FMU's log, and keep every row before it."""
    sc = S.load(ROOT / "scenarios" / "paper_literal.toml", native_dir / "fmi2")
    c, p = both(sc)
    assert_same_run(c, p, "paper_literal")
    assert isinstance(c.error, SimulationError) and c.error.instance == "plant"
    assert "fmi2DoStep returned Error" in str(c.error) and "FMU log:" in str(c.error)
    assert c.rows == c.steps and 0 < c.rows < 80_000
    assert c.error.time == pytest.approx(c.rows * 0.001)
    assert np.all(np.isfinite(c.data))


def test_the_deadline_stops_the_compiled_loop_with_the_rows_so_far(native_dir):
    """deadline(): the compiled loop stops between two of its returns with the sweep's timeout message, every row
    before the stop kept, the time that of the first step not run."""
    sc = S.load(PAPER, native_dir / "fmi2").with_settings(engine="compiled", stop=2000.0)
    t0 = time.perf_counter()
    with deadline(0.3):
        r = sc.master().run(keep=False, sink=ChunkSink())
    assert time.perf_counter() - t0 < 5.0
    assert "exceeded the sweep's timeout of 0.3 s" in str(r.error)
    assert 0 < r.steps < 2_000_000 and r.rows == r.steps
    assert r.error.time == pytest.approx(r.steps * 0.001)


def _once_looping(master, act) -> None:
    """`act()` once `master`'s compiled loop runs: a cancel that lands before the run begins is cleared by the run."""
    deadline = time.monotonic() + 120.0
    while getattr(master, "_active", None) is None and time.monotonic() < deadline:
        time.sleep(0.01)
    act()


def test_cancel_from_another_thread_and_sigint_stop_the_compiled_loop(native_dir):
    """Master.cancel() from another thread, and SIGINT, stop a long compiled run long before its end
    (KeyboardInterrupt, as Ctrl-C does in the Python loop); the FMUs are freed and the next run works. SIGINT is
    handled as in an interactive Python meanwhile: a test process started in the background of a shell inherits it
    ignored, and a run leaves an ignored SIGINT ignored (as for a background job), so the run went to its end."""
    sc = S.load(PAPER, native_dir / "fmi2").with_settings(engine="compiled", stop=90000.0)
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        for stop in ("cancel", "sigint"):
            m = sc.master()
            act = m.cancel if stop == "cancel" else lambda: os.kill(os.getpid(), signal.SIGINT)
            threading.Thread(target=_once_looping, args=(m, act), daemon=True).start()
            t0 = time.perf_counter()
            with pytest.raises(KeyboardInterrupt):
                m.run(keep=False)
            assert time.perf_counter() - t0 < 60.0, stop  # uncancelled, the run takes over a minute idle
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert sc.with_settings(stop=0.01).master().run().rows == 10


def test_auto_takes_the_compiled_engine_for_native_fmus_only(fmu_dir, native_dir):
    """engine = "auto" (the default) runs native FMUs compiled and Python FMUs (pythonfmu) in the Python master;
    "compiled" with a Python FMU is refused naming the instance and what to do."""
    assert S.load(PAPER, native_dir / "fmi3").with_settings(stop=0.01).master().run().engine == "compiled"
    py = S.load(PAPER, fmu_dir).with_settings(stop=0.01)
    assert py.engine == "auto" and py.master().run().engine == "python"
    with pytest.raises(EngineError, match=r'plant .* is a Python FMU .* engine = "python"'):
        py.with_settings(engine="compiled").master().run()


def test_engine_key_and_option(tmp_path, native_dir, capsys):
    """[scenario] engine is checked (choices named); --engine overrides it; metrics.json records the engine run."""
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER.read_text(encoding="utf-8").replace("[scenario]\n", '[scenario]\nengine = "turbo"\n', 1))
    with pytest.raises(ScenarioError, match=r"scenario\.engine: 'turbo': must be one of auto, compiled, python"):
        S.load(bad, native_dir / "fmi2")
    short = tmp_path / "short.toml"
    short.write_text(PAPER.read_text(encoding="utf-8").replace("stop = 80.0", "stop = 0.05"), encoding="utf-8")
    for option, expected in (([], "compiled"), (["--engine", "python"], "python")):
        out = tmp_path / f"out_{expected}"
        code = cli_main(["run", str(short), "--fmu-dir", str(native_dir / "fmi2"), "--out", str(out), "--no-plots", *option])
        assert code == 0
        assert f"{expected} engine" in capsys.readouterr().out
        mets = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
        assert mets["engine"] == expected


@pytest.fixture
def no_compiler(monkeypatch, tmp_path):
    """No C compiler on PATH, an empty cache, and the engine not yet loaded in this process."""
    monkeypatch.setattr(build, "compiler", lambda: None)
    monkeypatch.setenv("QUADCOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(build, "_BUILT", {})
    monkeypatch.setattr(compiled, "_LIB", [])
    monkeypatch.setattr(compiled, "_UNAVAILABLE", [])


def test_without_a_compiler_compiled_is_refused_and_auto_runs_the_master(native_dir, tmp_path, capsys, no_compiler):
    """No C compiler: engine = "compiled" is one message (exit 2) saying what is missing and what to do; "auto"
    runs the Python master (the result names it; unavailable_reason() says why)."""
    sc = S.load(PAPER, native_dir / "fmi2").with_settings(stop=0.01)
    with pytest.raises(EngineError, match=r"needs a C compiler .* install gcc .*engine = \"python\""):
        sc.with_settings(engine="compiled").master().run()
    assert sc.master().run().engine == "python"
    assert "needs a C compiler" in compiled.unavailable_reason()
    code = cli_main(
        ["run", str(PAPER), "--fmu-dir", str(native_dir / "fmi2"), "--engine", "compiled", "--out", str(tmp_path / "o")]
    )
    err = capsys.readouterr().err
    assert code == 2 and "needs a C compiler" in err and "Traceback" not in err


TINY = "int qc_answer(void) { return %d; }\n"


def test_the_cache_is_keyed_by_the_source_and_reused(tmp_path, monkeypatch):
    """A library is compiled once per key: the same source gives the same cached file without compiling again, a
    changed source another file; an unwritable cache folder falls back to a private temporary folder."""
    monkeypatch.setenv("QUADCOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(build, "_BUILT", {})
    src = tmp_path / "tiny.c"
    src.write_text(TINY % 41)
    flags = ("-shared", "-fPIC")
    first = build.library("tiny", [src], flags=flags)
    assert first.parent == tmp_path / "cache" / "lib"
    stamp = first.stat().st_mtime_ns
    monkeypatch.setattr(build, "_BUILT", {})
    assert build.library("tiny", [src], flags=flags) == first and first.stat().st_mtime_ns == stamp
    src.write_text(TINY % 42)
    second = build.library("tiny", [src], flags=flags)
    assert second != first
    import ctypes

    assert ctypes.CDLL(str(second)).qc_answer() == 42
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv("QUADCOSIM_CACHE", str(tmp_path / "file"))
    src.write_text(TINY % 43)
    elsewhere = build.library("tiny", [src], flags=flags)
    assert elsewhere.is_file() and not str(elsewhere).startswith(str(tmp_path))


def test_a_compiler_error_is_one_message(tmp_path, monkeypatch):
    """A source the compiler refuses: an EngineError naming the library, the command and the compiler's words."""
    monkeypatch.setenv("QUADCOSIM_CACHE", str(tmp_path / "cache"))
    src = tmp_path / "broken.c"
    src.write_text("int broken(void) { return }\n")
    with pytest.raises(EngineError, match=r"the library broken: gcc failed .*broken\.c.*error"):
        build.library("broken", [src], flags=("-shared", "-fPIC"))
    assert [p.name for p in (tmp_path / "cache" / "lib").iterdir()] == []


def test_two_processes_building_at_once_both_get_a_whole_library(tmp_path):
    """Two fresh processes build the engine into one empty cache at the same moment: both load it, one library is
    left and no temporary file."""
    env = dict(os.environ, QUADCOSIM_CACHE=str(tmp_path / "cache"))
    code = "from quadcosim.engine import compiled; compiled.load(); print('ok')"
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    assert [p.communicate(timeout=120)[0].strip() for p in procs] == ["ok", "ok"]
    files = sorted(p.name for p in (tmp_path / "cache" / "lib").iterdir())
    assert len(files) == 1 and files[0].startswith("qcengine-") and files[0].endswith(".so")


GOLDEN_MC = ROOT / "tests" / "golden" / "monte_carlo_draws_0_1.json"  # by the code before the engine (44885a7)
METRIC_KEYS = ("rows", "completed", "error", "tracking", "effort", "estimation", "samples", "windows")


def _close_to_golden(got, want, path: str = "") -> list[str]:
    """Where `got` differs from the golden `want`: a key of `want` missing, or a number off by more than 1e-9
    relative (the portable math moved every trajectory by about 1e-16 since the golden values were recorded; keys
    added since, such as new metrics, are not compared)."""
    if isinstance(want, dict):
        if not isinstance(got, dict):
            return [path]
        return [d for k, v in want.items() for d in (_close_to_golden(got[k], v, f"{path}.{k}") if k in got else [f"{path}.{k}"])]
    if isinstance(want, float) and isinstance(got, float):
        return [] if abs(got - want) <= 1e-9 * max(1.0, abs(want)) else [f"{path}: {got!r} vs {want!r}"]
    return [] if got == want else [f"{path}: {got!r} vs {want!r}"]


def test_monte_carlo_draws_give_the_results_of_before_the_engine(native_dir):
    """Draws 0 and 1 of scenarios/sweeps/monte_carlo.toml, all five controllers, 80 s each, as a sweep worker runs
    them (in process, the compiled engine): every metric equal bit for bit to the Python master's over the same FMUs,
    the same runs (ids) as before the compiled engine, and every metric recorded then (the Python master and the
    metrics code of 44885a7) within 1e-9 relative (since then the portable math moved the trajectories by ~1e-16)."""
    from quadcosim.sweeps import parse as SW
    from quadcosim.sweeps.run import run_task

    golden = json.loads(GOLDEN_MC.read_text(encoding="utf-8"))
    sweep = SW.load(ROOT / "scenarios" / "sweeps" / "monte_carlo.toml", native_dir / "fmi2")
    runs = [r for r in sweep.plan() if r.draw in (0, 1)]
    assert sorted(r.id for r in runs) == sorted(golden)
    for r in runs:
        res = run_task(r.id, r.scenario, None, 600.0)
        ref = run_task(r.id, r.scenario.with_settings(engine="python"), None, 600.0)
        assert res["status"] == "ok" and ref["status"] == "ok", (res["error"], ref["error"])
        m, mp = res["metrics"], ref["metrics"]
        assert m["engine"] == "compiled" and mp["engine"] == "python"
        got = {k: m[k] for k in METRIC_KEYS}
        assert json.dumps(got, sort_keys=True) == json.dumps({k: mp[k] for k in METRIC_KEYS}, sort_keys=True), r.id
        want = {k: v for k, v in golden[r.id].items() if k not in ("controller", "draw")}
        assert _close_to_golden(got, want) == [], (r.controller, r.draw)


@pytest.mark.parametrize("name", ["paper", "jacobi_rbfnn"])
def test_the_native_floor_computes_the_engines_trajectory(native_dir, name):
    """The benchmark's native floor (the FMUs' shipped C sources through the qc_model.h hooks, no FMI) records the
    compiled engine's trajectory exactly, in either ordering: it runs the master's own calls of a step."""
    from quadcosim.perf import native_floor
    from quadcosim.perf.engines import run_compiled

    sc = S.load(ROOT / "scenarios" / f"{name}.toml", native_dir / "fmi2").with_settings(stop=1.0)
    t, data, names = native_floor.run(native_floor.prepare(sc))
    ct, cdata, cnames = run_compiled(sc)
    assert names == cnames and np.array_equal(t, ct) and data.tobytes() == cdata.tobytes()
