"""Hostile input and faults on the bench side (issue 10): result folders never mix two runs, wiring checked before
anything runs, one message and an exit status instead of a traceback, limits on names and sizes, interrupts."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from quadcosim.cli import main
from quadcosim.cosim import results as R
from quadcosim.fmus.catalog import ROOT

PAPER = (ROOT / "scenarios" / "paper.toml").read_text()


def scenario(tmp_path: Path, name: str = "s.toml", stop: float = 0.5, extra: str = "", head: str = "", **replace: str) -> Path:
    """A short copy of the paper scenario with text replacements, top-level keys `head` before it, `extra` after it."""
    text = PAPER.replace("stop = 80.0", f"stop = {stop}")
    for a, b in replace.items():
        text = text.replace(a.replace("__", " "), b)
    path = tmp_path / name
    path.write_text(head + text + extra)
    return path


def cli(capsys, *argv: str) -> tuple[int, str]:
    """(exit status, stderr) of `quadcosim ARGV` in process."""
    code = main(list(argv))
    return code, capsys.readouterr().err


def one_message(err: str, *needles: str) -> None:
    """stderr is one `quadcosim ...: error:` line naming every needle, and no traceback."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err
    assert len(lines) == 1 and ": error: " in lines[0], err
    for n in needles:
        assert n in lines[0], (n, err)


# -- the folder guarantee, without FMUs -----------------------------------------------------------------------


def test_commit_replaces_the_folder_as_a_whole(tmp_path):
    """A second commit replaces every file of the first run; no temporary or lock is left beside it."""
    out = tmp_path / "out"
    with R.ResultFolder(out) as rf:
        (rf.path / "a.csv").write_text("old")
        (rf.path / "metrics.json").write_text("{}")
        rf.commit()
    with R.ResultFolder(out) as rf:
        (rf.path / "metrics.json").write_text('{"new": 1}')
        rf.commit()
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "metrics.json"]
    assert R.read_manifest(out)["run_id"] == rf.run_id
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_failure_before_commit_keeps_the_previous_run(tmp_path):
    """An exception (a full disk) while writing leaves the previous complete run untouched and no temporary."""
    out = tmp_path / "out"
    with R.ResultFolder(out) as rf:
        (rf.path / "metrics.json").write_text("{}")
        rf.commit()
    first = R.read_manifest(out)
    with pytest.raises(OSError):
        with R.ResultFolder(out) as rf:
            (rf.path / "metrics.json").write_text("partial")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert R.read_manifest(out) == first
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_second_writer_is_refused_naming_folder_and_process(tmp_path):
    """While one ResultFolder holds the lock, a second is refused with FolderBusy naming the folder and the pid."""
    from quadcosim.errors import FolderBusy

    out = tmp_path / "out"
    with R.ResultFolder(out):
        with pytest.raises(FolderBusy) as exc:
            R.ResultFolder(out).__enter__()
    assert str(out) in str(exc.value) and str(os.getpid()) in str(exc.value)


def test_stale_lock_and_leftovers_of_dead_processes_are_taken_over(tmp_path):
    """A lock file of a dead pid does not block; temporaries of dead pids go; an .old- folder comes back."""
    out = tmp_path / "out"
    with R.ResultFolder(out) as rf:
        (rf.path / "metrics.json").write_text("{}")
        rf.commit()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / "out.lock").write_text(f"{dead.pid}\n")
    (tmp_path / f"out.tmp-{dead.pid}-abc").mkdir()
    os.replace(out, tmp_path / f"out.old-{dead.pid}-abc")  # a kill between the two renames of a commit
    with R.ResultFolder(out) as rf:
        assert not (tmp_path / f"out.tmp-{dead.pid}-abc").exists()
        assert R.read_manifest(out) is not None  # the previous run moved back
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("kind", ["file", "under_file", "foreign"])
def test_bad_out_folders_are_refused(tmp_path, kind):
    """--out that is a file, lies under a file or holds foreign files is refused before anything is written."""
    from quadcosim.errors import UsageError

    (tmp_path / "f").write_text("x")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    target = {"file": tmp_path / "f", "under_file": tmp_path / "f" / "x", "foreign": tmp_path / "mine"}[kind]
    with pytest.raises(UsageError, match="--out"):
        R.check_out_dir(target)
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "precious"


# -- command line: one message, exit 2 -------------------------------------------------------------------------


@pytest.mark.integration
@pytest.mark.parametrize(
    "replace,extra,needles",
    [
        ({'name = "paper"': 'name = "../../x"'}, "", ["scenario.name", "../../x"]),
        ({'name = "paper"': 'name = "/abs"'}, "", ["scenario.name"]),
        ({'name = "paper"': 'name = ".hidden"'}, "", ["scenario.name"]),
        ({'name = "paper"': 'name = "a\\u0000b"'}, "", ["scenario.name"]),
        ({"step = 0.001": "step = 1e-9"}, "", ["scenario.step", "100,000,000"]),
        ({"step = 0.001": "step = 1e-300"}, "", ["scenario.step"]),
        ({"[components.controller]": '[components."ctrl x"]'}, "", ["components", "instance name"]),
        ({"[components.plant]": "[components.plant]\nparameters = { pitch_limit = 0.0 }"}, "", ["pitch_limit", "plant"]),
        ({}, "\n[scenario.x]\n", ["scenario"]),
    ],
)
def test_bad_scenarios_exit_2_with_one_message(fmu_dir, tmp_path, capsys, replace, extra, needles):
    """Names used as paths, too many steps, bad instance names, a parameter the FMU refuses at initialization."""
    path = scenario(tmp_path, extra=extra, **{k.replace(" ", "__"): v for k, v in replace.items()})
    code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "out"))
    assert code == 2, err
    one_message(err, *needles)
    assert not (tmp_path / "out").exists()


@pytest.mark.integration
@pytest.mark.parametrize("content,needle", [(b"not a zip", "not a zip archive"), (None, "no modelDescription.xml")])
def test_corrupt_fmu_is_named(fmu_dir, tmp_path, capsys, content, needle):
    """A corrupt .fmu or one without modelDescription.xml: exit 2, the file and what is wrong."""
    bad = tmp_path / "Bad.fmu"
    if content is None:
        with zipfile.ZipFile(bad, "w") as z:
            z.writestr("binaries/readme.txt", "x")
    else:
        bad.write_bytes(content)
    path = scenario(tmp_path, **{'fmu = "QuadrotorPlant"': f'fmu = "{bad}"\nrole = "plant"'})
    code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "out"))
    assert code == 2
    one_message(err, "Bad.fmu", needle)


@pytest.mark.integration
def test_out_that_is_a_file_or_under_one(fmu_dir, tmp_path, capsys):
    """--out naming a file, or a folder under a file: exit 2 naming --out."""
    path = scenario(tmp_path)
    (tmp_path / "file").write_text("x")
    for out in (tmp_path / "file", tmp_path / "file" / "sub"):
        code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(out))
        assert code == 2
        one_message(err, "--out", str(tmp_path / "file"))
    assert (tmp_path / "file").read_text() == "x"


@pytest.mark.integration
def test_unconnected_input_is_refused_or_declared(fmu_dir, tmp_path, capsys):
    """An input left unconnected is exit 2 naming it; listed in scenario.unconnected, the run goes ahead."""
    conns = "\nconnections = [\n" + "".join(
        f'  {{ from = "plant.{v}", to = "controller.{v}" }},\n' for v in ("roll", "pitch", "yaw", "p", "q", "r")
    )
    conns += "".join(
        f'  {{ from = "reference.{a}_ref{s}", to = "controller.{a}_ref{s}" }},\n'
        for s in ("", "_dot", "_ddot")
        for a in ("roll", "pitch", "yaw")
        if (a, s) != ("yaw", "_ddot")
    )
    conns += "".join(f'  {{ from = "controller.tau_{a}", to = "plant.tau_{a}" }},\n' for a in "xyz") + "]\n"
    path = scenario(tmp_path, head=conns)
    code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--no-plots", "--out", str(tmp_path / "o1"))
    assert code == 2
    one_message(err, "controller.yaw_ref_ddot", "unconnected")
    ok = scenario(tmp_path, "ok.toml", head=conns, **{"[scenario]": '[scenario]\nunconnected = ["controller.yaw_ref_ddot"]'})
    code, err = cli(capsys, "run", str(ok), "--fmu-dir", str(fmu_dir), "--no-plots", "--out", str(tmp_path / "o2"))
    assert code == 0, err


@pytest.mark.integration
def test_algebraic_loop_through_direct_feedthrough(fmu_dir, tmp_path, capsys):
    """plant.G1_true_z -> plant.tau_z (G1_true depends directly on tau): exit 2 naming the loop."""
    conns = "\nconnections = [\n" + "".join(
        f'  {{ from = "plant.{v}", to = "controller.{v}" }},\n' for v in ("roll", "pitch", "yaw", "p", "q", "r")
    )
    conns += "".join(
        f'  {{ from = "reference.{a}_ref{s}", to = "controller.{a}_ref{s}" }},\n'
        for s in ("", "_dot", "_ddot")
        for a in ("roll", "pitch", "yaw")
    )
    conns += '  { from = "controller.tau_x", to = "plant.tau_x" },\n  { from = "controller.tau_y", to = "plant.tau_y" },\n'
    conns += '  { from = "plant.G1_true_z", to = "plant.tau_z" },\n]\n'
    path = scenario(tmp_path, head=conns)
    code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "o"))
    assert code == 2
    one_message(err, "algebraic loop", "plant.G1_true_z", "plant.tau_z")


def test_scheduler_and_workers_limits(tmp_path, capsys):
    """--scheduler "not a url" and --workers beyond 4 x cores: exit 2 and one message, before the sweep file is read."""
    code, err = cli(capsys, "sweep", str(tmp_path / "none.toml"), "--scheduler", "not a url")
    assert code == 2
    one_message(err, "--scheduler", "not a url")
    code, err = cli(capsys, "sweep", str(tmp_path / "none.toml"), "--workers", "100000")
    assert code == 2
    one_message(err, "--workers 100000", "cores")


# -- runs: a full disk, a kill at any moment, SIGTERM ------------------------------------------------------------


@pytest.mark.integration
def test_full_disk_exit_1_and_previous_run_kept(fmu_dir, tmp_path, capsys, monkeypatch):
    """ENOSPC while writing metrics.json: exit 1, one message, the previous complete run left as it was."""
    path = scenario(tmp_path)
    out = tmp_path / "out"
    assert cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--no-plots", "--out", str(out))[0] == 0
    before = R.read_manifest(out)

    def full(path, obj):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    import quadcosim.cosim.runner as runner

    monkeypatch.setattr(runner, "atomic_write_json", full)
    code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--no-plots", "--out", str(out))
    assert code == 1
    one_message(err, "No space left on device", str(out))
    assert R.read_manifest(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "s.toml"]


def _start_run(path: Path, fmu_dir: Path, out: Path, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "quadcosim.cli", "run", str(path), "--fmu-dir", str(fmu_dir), "--no-plots", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **(env or {})},
    )


def _one_complete_run(out: Path, ids: set[str]) -> str | None:
    """The folder holds nothing, or exactly one complete run whose metrics.json carries the manifest's run id."""
    if not out.exists():
        return None
    man = R.read_manifest(out)
    assert man is not None, sorted(p.name for p in out.iterdir())
    assert sorted(man["files"]) == sorted(p.name for p in out.iterdir() if p.name != "manifest.json")
    assert json.loads((out / "metrics.json").read_text())["run_id"] == man["run_id"]
    return man["run_id"]


@pytest.mark.integration
def test_sigkill_at_any_moment_leaves_old_run_new_run_or_nothing(fmu_dir, tmp_path):
    """SIGKILL of `quadcosim run` at several moments (one during a slowed commit): after each, one complete run
    (the old or the new) or nothing; the next run removes the leftovers and leaves no unpacked FMU of a dead pid."""
    from quadcosim.cosim.master import EXTRACT_PREFIX

    path = scenario(tmp_path, stop=0.3)
    out = tmp_path / "out"
    first = _start_run(path, fmu_dir, out)
    assert first.wait(120) == 0, first.stderr.read()
    ids = {_one_complete_run(out, set())}
    pids = []
    for delay, env in ((0.3, None), (0.9, None), (1.6, None), (1.2, {"QUADCOSIM_COMMIT_DELAY": "30"})):
        proc = _start_run(path, fmu_dir, out, env)
        pids.append(proc.pid)
        if env:  # kill while the old folder is renamed aside and the new one not yet in
            deadline = time.time() + 60
            while time.time() < deadline and not list(tmp_path.glob("out.old-*")):
                time.sleep(0.02)
        else:
            time.sleep(delay)
        proc.kill()
        proc.wait(30)
        got = _one_complete_run(out, ids)
        if got is not None:
            ids.add(got)
    last = _start_run(path, fmu_dir, out)
    assert last.wait(120) == 0, last.stderr.read()
    _one_complete_run(out, ids)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "s.toml"]
    tmp = Path(os.environ.get("TMPDIR", "/tmp"))
    assert not [n for n in os.listdir(tmp) for pid in pids if n.startswith(f"{EXTRACT_PREFIX}{pid}-")]


@pytest.mark.integration
def test_sigterm_is_a_clean_stop(fmu_dir, tmp_path):
    """SIGTERM during a run: exit 130, one line, no temporary beside the folder, no unpacked FMU left."""
    from quadcosim.cosim.master import EXTRACT_PREFIX

    path = scenario(tmp_path, stop=500.0)
    out = tmp_path / "out"
    proc = _start_run(path, fmu_dir, out)
    deadline = time.time() + 60
    while time.time() < deadline and not list(tmp_path.glob("out.tmp-*")):
        time.sleep(0.05)
    time.sleep(1.0)  # the loop is running
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
    tmp = Path(os.environ.get("TMPDIR", "/tmp"))
    assert not [n for n in os.listdir(tmp) if n.startswith(f"{EXTRACT_PREFIX}{proc.pid}-")]


@pytest.mark.integration
def test_second_run_on_the_same_folder_is_refused(fmu_dir, tmp_path):
    """While one `quadcosim run` writes a folder, a second on it exits 2 naming the folder and the first pid."""
    path = scenario(tmp_path, stop=500.0)
    out = tmp_path / "out"
    proc = _start_run(path, fmu_dir, out)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (tmp_path / "out.lock").exists():
            time.sleep(0.05)
        second = _start_run(path, fmu_dir, out)
        _, err = second.communicate(timeout=60)
        assert second.returncode == 2, err
        assert str(out) in err and str(proc.pid) in err and "Traceback" not in err
    finally:
        proc.kill()
        proc.wait(30)


# -- sweeps: limits before anything is built -------------------------------------------------------------------


def _sweep(tmp_path: Path, body: str, name: str = "sw.toml") -> Path:
    path = tmp_path / name
    path.write_text(f'[sweep]\nbase = "{ROOT / "scenarios" / "paper.toml"}"\ncontrollers = ["AdaptiveUSDEController"]\n' + body)
    return path


@pytest.mark.integration
def test_sweep_size_limit_is_checked_from_the_sizes(fmu_dir, tmp_path, capsys):
    """draws = 1000000 or a 1000 x 1000 grid: exit 2 at once naming the count and the limit."""
    grid = ", ".join(str(1 + i * 0.01) for i in range(1000))
    for body in (
        'stop = 2.0\nseed = 1\ndraws = 1000000\n[random]\n"controller.Gamma" = { dist = "uniform", low = 5, high = 25 }\n',
        f'stop = 2.0\n[grid]\n"controller.Gamma" = [{grid}]\n"controller.k" = [{grid}]\n',
    ):
        t0 = time.perf_counter()
        code, err = cli(capsys, "sweep", str(_sweep(tmp_path, body)), "--fmu-dir", str(fmu_dir), "--dry-run")
        assert code == 2 and time.perf_counter() - t0 < 20
        one_message(err, "100,000 runs")


@pytest.mark.integration
def test_large_dry_run_lists_the_first_runs_lazily(fmu_dir, tmp_path, capsys):
    """A 20 000-run grid: the dry run prints the count and the first 1000 runs, quickly."""
    grid = ", ".join(str(5 + i * 0.01) for i in range(200))
    ks = ", ".join(str(1 + i * 0.1) for i in range(100))
    path = _sweep(tmp_path, f'stop = 2.0\n[grid]\n"controller.Gamma" = [{grid}]\n"controller.k" = [{ks}]\n')
    t0 = time.perf_counter()
    assert main(["sweep", str(path), "--fmu-dir", str(fmu_dir), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert time.perf_counter() - t0 < 30
    assert "20000 runs" in lines[0] and "first 1000" in lines[0] and len(lines) == 1001


@pytest.mark.integration
def test_metric_window_beyond_the_stop_is_refused(fmu_dir, tmp_path, capsys):
    """tracking.2-40 on a 5 s sweep: exit 2 naming the window and the windows that fit; the defaults fit."""
    path = _sweep(
        tmp_path, 'stop = 5.0\n[grid]\n"controller.Gamma" = [5, 25]\n[summary]\nmetrics = ["tracking.2-40.roll.rmse_deg"]\n'
    )
    code, err = cli(capsys, "sweep", str(path), "--fmu-dir", str(fmu_dir), "--dry-run")
    assert code == 2
    one_message(err, "summary.metrics[0]", "2-40", "beyond", "all")
    from quadcosim.sweeps import parse as SW

    sweep = SW.load(_sweep(tmp_path, 'stop = 5.0\n[grid]\n"controller.Gamma" = [5, 25]\n', "ok.toml"), fmu_dir)
    assert sweep.metrics == [f"tracking.all.{a}.rmse_deg" for a in ("roll", "pitch", "yaw")]


@pytest.mark.integration
def test_resume_with_another_sweep_definition_is_refused(fmu_dir, tmp_path):
    """--resume of a folder recorded by another definition (same columns, other values): RecordError naming both."""
    from quadcosim.errors import RecordError
    from quadcosim.sweeps import parse as SW
    from quadcosim.sweeps.run import _check_same_sweep, definition_hash

    a = SW.load(_sweep(tmp_path, 'stop = 1.0\n[grid]\n"controller.Gamma" = [5, 25]\n', "a.toml"), fmu_dir)
    b = SW.load(_sweep(tmp_path, 'stop = 1.0\n[grid]\n"controller.Gamma" = [6, 25]\n', "b.toml"), fmu_dir)
    meta = tmp_path / "out" / "sweep.json"
    meta.parent.mkdir()
    meta.write_text(json.dumps({"source": str(a.source), "definition": definition_hash(a.plan(), a.recorded_metrics)}))
    _check_same_sweep(meta, a, definition_hash(a.plan(), a.recorded_metrics), True)  # the same sweep: fine
    with pytest.raises(RecordError) as exc:
        _check_same_sweep(meta, b, definition_hash(b.plan(), b.recorded_metrics), True)
    assert "a.toml" in str(exc.value) and "b.toml" in str(exc.value)


# -- reproduce: interrupts and --resume --------------------------------------------------------------------------


@pytest.mark.integration
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_reproduce_stops_within_a_second_on_a_signal_to_the_main_process(fmu_dir, tmp_path, signum):
    """SIGINT or SIGTERM to the main process only: every worker stops, exit 130 within a few seconds, one line
    saying what is complete, no temporary folder under runs/, no worker left."""
    out = tmp_path / "rep"
    proc = subprocess.Popen(
        [sys.executable, "-m", "quadcosim.cli", "reproduce", "--out", str(out), "--jobs", "2", "--fmu-dir", str(fmu_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 90
    while time.time() < deadline and not list((out / "runs").glob("*.tmp-*")):
        time.sleep(0.1)  # until the workers are running
    time.sleep(0.5)
    t0 = time.time()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    took = time.time() - t0
    assert proc.returncode == 130, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(("[", " "))]  # not the progress lines
    assert len(lines) == 1 and "runs complete" in lines[0] and "--resume" in lines[0] and "Traceback" not in err, err
    assert took < 5
    assert not list((out / "runs").glob("*.tmp-*")) and not (out / "report.md").exists()
    ps = subprocess.run(["ps", "-o", "pid=", "--ppid", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert ps == []


@pytest.mark.integration
def test_resume_recognises_complete_matching_runs(fmu_dir, tmp_path):
    """completed_runs: a complete folder of the same scenario counts; another parameter or a torn folder does not."""
    from quadcosim.cosim import scenario as S
    from quadcosim.cosim.runner import run
    from quadcosim.study.reproduce import completed_runs

    sc = S.load(scenario(tmp_path, stop=0.2), fmu_dir)
    out = tmp_path / "study"
    run(sc, out / "runs" / sc.name, plots=False, progress=False)
    paths = {"s": (sc.source, sc)}
    assert completed_runs(out, paths) == {"s"}
    other = sc.with_parameters({"controller.Gamma": 7.0})
    assert completed_runs(out, {"s": (sc.source, other)}) == set()
    metrics = out / "runs" / sc.name / "metrics.json"
    metrics.write_text(metrics.read_text()[:-10])  # torn
    assert completed_runs(out, paths) == set()


def _tmpfs(where: Path, options: str) -> Path:
    """A small tmpfs mounted at `where` (root only); the test is skipped where mounting is not allowed."""
    where.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)]).returncode:
        pytest.skip("cannot mount a tmpfs here (not root or no permission)")
    return where


@pytest.mark.integration
def test_read_only_file_system_and_a_real_full_disk(fmu_dir, tmp_path, capsys):
    """--out on a read-only file system: exit 2 naming --out; a full tmpfs: exit 1, one line, the previous run kept."""
    path = scenario(tmp_path, stop=0.3)
    ro = _tmpfs(tmp_path / "ro", "ro,size=1m")
    full = _tmpfs(tmp_path / "full", "size=1m")
    try:
        code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--no-plots", "--out", str(ro / "x"))
        assert code == 2
        one_message(err, "--out", "read-only")
        out = full / "x"
        assert cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--no-plots", "--out", str(out))[0] == 0
        before = R.read_manifest(out)
        with open(full / "filler", "wb") as f:  # fill the disk
            try:
                while True:
                    f.write(b"\0" * 65536)
            except OSError:
                pass
        code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--no-plots", "--out", str(out))
        assert code == 1
        one_message(err, "No space left on device", str(out))
        assert R.read_manifest(out) == before
        assert sorted(p.name for p in full.iterdir()) == ["filler", "x"]
    finally:
        subprocess.run(["umount", "-l", str(ro)])
        subprocess.run(["umount", "-l", str(full)])


@pytest.mark.integration
def test_resumed_run_is_read_back_like_a_fresh_one(fmu_dir, tmp_path):
    """load_one (reproduce --resume) gives the metrics, stop time and events run_one gave for the same folder."""
    from quadcosim.study.reproduce import load_one, run_one

    path = scenario(tmp_path, stop=0.5)
    out = tmp_path / "runs" / "paper"
    fresh = run_one(str(path), str(fmu_dir), str(out))
    again = load_one(str(path), str(fmu_dir), str(out))
    assert "crash" not in fresh and again.get("resumed") is True
    assert again["metrics"] == json.loads((out / "metrics.json").read_text())
    assert again["metrics"]["tracking"] == fresh["metrics"]["tracking"] and again["stop_time"] == fresh["stop_time"]
    assert set(again["events"]) == set(fresh["events"])
    for key, value in fresh["events"].get("tau_peak", {}).items():
        assert again["events"]["tau_peak"][key] == pytest.approx(value, rel=1e-6)
