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
from quadcosim.fmus.catalog import MODELS, ROOT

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


@pytest.mark.parametrize("where", ["lock", "staging folder"])
@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT, errno.EACCES])
def test_an_error_while_preparing_the_folder_names_it(tmp_path, monkeypatch, where, code):
    """A full disk or quota while taking the lock or creating the staging folder is a ResultWriteError naming the
    folder, left as it was; another OSError there is a UsageError naming the option; the lock is not kept."""
    from quadcosim.errors import ResultWriteError, UsageError

    out = tmp_path / "out"

    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code), str(out))

    if where == "lock":
        monkeypatch.setattr(R.FolderLock, "acquire", fail)
    else:
        monkeypatch.setattr(R, "stage_folder", fail)
    full = code in (errno.ENOSPC, errno.EDQUOT)
    with pytest.raises(ResultWriteError if full else UsageError) as exc:
        R.ResultFolder(out).__enter__()
    msg = str(exc.value)
    assert os.strerror(code) in msg
    assert (
        (f"cannot write the results into {out}" in msg and "left as it was" in msg) if full else msg.startswith(f"--out {out}:")
    )
    monkeypatch.undo()
    with R.ResultFolder(out) as rf:  # not locked by the failed attempt
        rf.commit()


def test_stale_lock_and_leftovers_of_dead_processes_are_taken_over(tmp_path):
    """A lock file of a dead pid does not block; staging folders of dead pids go; an .old- folder comes back; a user's
    folder that only looks like a temporary by its name stays."""
    out = tmp_path / "out"
    with R.ResultFolder(out) as rf:
        (rf.path / "metrics.json").write_text("{}")
        rf.commit()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / "out.lock").write_text(f"{dead.pid}\n")
    (tmp_path / f"out.tmp-{dead.pid}-abc").mkdir()
    R.write_folder_manifest(tmp_path / f"out.tmp-{dead.pid}-abc", "stage", pid=dead.pid)
    (tmp_path / f"out.tmp-{dead.pid}-mine").mkdir()
    (tmp_path / f"out.tmp-{dead.pid}-mine" / "notes.md").write_text("keep")
    os.replace(out, tmp_path / f"out.old-{dead.pid}-abc")  # a kill between the two renames of a commit
    with R.ResultFolder(out) as rf:
        assert not (tmp_path / f"out.tmp-{dead.pid}-abc").exists()
        assert R.read_manifest(out) is not None  # the previous run moved back
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", f"out.tmp-{dead.pid}-mine"]
    assert (tmp_path / f"out.tmp-{dead.pid}-mine" / "notes.md").read_text() == "keep"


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


@pytest.mark.parametrize(
    "layout,listed",
    [
        ({"metrics.json": "{}", "notes.md": "mine", "data.csv": "1,2"}, ["data.csv", "metrics.json", "notes.md"]),
        ({"manifest.json": '{"files": {}}', "thesis.tex": "x"}, ["manifest.json", "thesis.tex"]),
        ({"manifest.json": '{"quadcosim": "run", "format": 99, "files": {}}'}, ["manifest.json"]),
        ({"manifest.json": '{"quadcosim": "sweep", "format": 1, "files": []}', "a.txt": "x"}, ["a.txt", "manifest.json"]),
    ],
)
def test_a_folder_is_ours_only_by_its_marked_manifest(tmp_path, layout, listed):
    """Result files by name, a manifest without the quadcosim marker, of an unknown format or of another kind: the
    folder is not a run's result folder; check_out_dir refuses it naming every entry, and nothing is touched."""
    from quadcosim.errors import UsageError

    out = tmp_path / "out"
    out.mkdir()
    for name, text in layout.items():
        (out / name).write_text(text)
    with pytest.raises(UsageError) as exc:
        R.check_out_dir(out, "--out", "run")
    for name in listed:
        assert repr(name) in str(exc.value), (name, str(exc.value))
    assert {p.name: p.read_text() for p in out.iterdir()} == layout


def test_a_result_folder_with_a_users_file_added_is_refused(tmp_path):
    """A complete run folder into which the user put notes.md (and a symlink to their data) is refused, naming only
    those; the run's own files are ours. Removed again, the folder is replaced as before."""
    from quadcosim.errors import UsageError

    out = tmp_path / "out"
    with R.ResultFolder(out) as rf:
        (rf.path / "metrics.json").write_text("{}")
        (rf.path / "figures").mkdir()
        (rf.path / "figures" / "a.png").write_bytes(b"png")
        rf.commit()
    (out / "notes.md").write_text("mine")
    (tmp_path / "data").mkdir()
    (out / "figures" / "link").symlink_to(tmp_path / "data")
    with pytest.raises(UsageError) as exc:
        R.ResultFolder(out).__enter__()
    msg = str(exc.value)
    assert "'notes.md'" in msg and "'figures/link'" in msg and "metrics.json" not in msg and "a.png" not in msg
    (out / "notes.md").unlink()
    (out / "figures" / "link").unlink()
    with R.ResultFolder(out) as rf:
        rf.commit()
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json"] and (tmp_path / "data").is_dir()


def test_a_lock_file_that_is_not_ours_is_left_alone(tmp_path):
    """`out.lock` holding someone's text is not taken for a lock: UsageError naming it, and its content kept."""
    from quadcosim.errors import UsageError

    (tmp_path / "out.lock").write_text("my shopping list\n")
    with pytest.raises(UsageError, match="not a lock file of quadcosim"):
        R.ResultFolder(tmp_path / "out").__enter__()
    assert (tmp_path / "out.lock").read_text() == "my shopping list\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.lock"]


def test_a_forked_child_does_not_hold_the_lock(tmp_path):
    """The lock belongs to the process that took it: when that process dies without releasing it (SIGKILL) while a
    forked child of it (the writer helper) lives on, the folder can be locked again at once."""
    script = (
        "import os, sys, time\n"
        "from pathlib import Path\n"
        "from quadcosim.cosim.results import FolderLock\n"
        f"FolderLock(Path({str(tmp_path / 'out')!r})).acquire()\n"
        "if os.fork() == 0:\n"
        "    print(os.getpid(), flush=True)\n"  # the child runs (past fork's hooks)
        "    time.sleep(30)\n"
        "    os._exit(0)\n"
        "os._exit(0)\n"  # the parent dies holding the lock, as after a SIGKILL
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    child = int(proc.stdout.readline())  # (the child keeps the pipe open: read the line, do not wait for the end)
    assert proc.wait(60) == 0
    try:
        assert R.pid_alive(child)
        lock = R.FolderLock(tmp_path / "out")
        lock.acquire()  # not FolderBusy: the child does not hold it
        lock.release()
    finally:
        os.kill(child, signal.SIGKILL)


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
def test_after_a_sigkill_the_next_run_is_not_refused(fmu_dir, tmp_path):
    """SIGKILL of `quadcosim run` while its forked writer helper runs: a run started at once on the same folder is not
    refused and completes. (The helper may be gone before the second run takes the lock; the test above pins down
    that a surviving child never holds it.)"""
    path = scenario(tmp_path, stop=500.0)
    short_run = scenario(tmp_path, "short.toml", stop=0.2)
    out = tmp_path / "out"
    proc = _start_run(path, fmu_dir, out)
    deadline = time.time() + 60
    helpers: list[str] = []
    while time.time() < deadline and not helpers:
        helpers = subprocess.run(["ps", "-o", "pid=", "--ppid", str(proc.pid)], capture_output=True, text=True).stdout.split()
        time.sleep(0.05)
    assert helpers, "the run forked no writer helper"
    time.sleep(0.5)
    proc.kill()
    proc.wait(30)
    second = _start_run(short_run, fmu_dir, out)
    _, err = second.communicate(timeout=120)
    assert second.returncode == 0, err
    assert R.read_manifest(out) is not None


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


def _leftovers(out: Path, tmp: Path) -> list[str]:
    """What an interrupted command left that is no result: a staging or swapped-out folder under `out`, a lock, an
    unpacked FMU or a child's folder in its TMPDIR."""
    left = [str(p) for p in out.rglob("*") if ".tmp-" in p.name or ".old-" in p.name or p.name.endswith(".lock")]
    return left + [str(p) for p in tmp.iterdir()]


def _stop_signals_default() -> None:
    """The stop signals at their default in the command's process: the suite may run under nohup (SIGHUP ignored),
    which the command keeps, as it should for a user's `nohup quadcosim ...`."""
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


@pytest.mark.integration
@pytest.mark.parametrize(
    ("signum", "after"),
    [(signal.SIGHUP, 0.0), (signal.SIGTERM, 0.05), (signal.SIGINT, 0.2), (signal.SIGHUP, 1.0), (signal.SIGTERM, 2.5)],
)
def test_reproduce_leaves_nothing_behind_at_any_stop_signal_and_moment(fmu_dir, tmp_path, signum, after):
    """SIGHUP, SIGTERM or SIGINT to reproduce's main process at several moments after its first run folder appears
    (its workers starting runs, writing them, drawing their figures): it stops (exit 130, or 0 when it had finished),
    and leaves no staging folder, no lock and nothing in its TMPDIR (no unpacked FMU, no child's folder)."""
    out, tmp = tmp_path / "rep", tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-m", "quadcosim.cli", "reproduce", "--out", str(out), "--jobs", "2", "--fmu-dir", str(fmu_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "TMPDIR": str(tmp)},
        preexec_fn=_stop_signals_default,
    )
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / "runs").glob("*.tmp-*")):
        time.sleep(0.02)
    time.sleep(after)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (130, 0) and "Traceback" not in err, err
    time.sleep(0.5)  # a killed worker's helpers are gone with it (parent-death signal); give the kernel its moment
    assert _leftovers(out, tmp) == []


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
def test_resumed_run_is_read_back_exactly_as_it_ran(fmu_dir, tmp_path):
    """load_one (reproduce --resume) gives the metrics, stop time, events, log and figure traces run_one gave for the
    same folder, every number bit for bit (the analysis is kept in full precision, not recomputed from float32)."""
    import numpy as np

    from quadcosim.study.reproduce import load_one, run_one

    path = scenario(tmp_path, stop=0.5)
    out = tmp_path / "runs" / "paper"
    fresh = run_one(str(path), str(fmu_dir), str(out))
    again = load_one(str(path), str(fmu_dir), str(out))
    assert "crash" not in fresh and again.get("resumed") is True
    assert again["metrics"] == json.loads(json.dumps(fresh["metrics"]))
    assert again["events"] == json.loads(json.dumps(fresh["events"])) and again["events"]["tau_peak"]
    assert again["log"] == fresh["log"] and again["stop_time"] == fresh["stop_time"]
    assert sorted(again["traces"]) == sorted(fresh["traces"])
    for key, value in fresh["traces"].items():
        assert np.array_equal(again["traces"][key], np.asarray(value)), key


def _stable(tables: dict) -> dict:
    """tables.json without what differs between two runs of the same study: wall times, provenance, compute costs."""
    out = json.loads(json.dumps(tables))
    for key in ("provenance", "costs", "wall_time_s"):
        out.pop(key)
    for run in out["runs"].values():
        run.pop("wall_time_s")
    return out


@pytest.mark.integration
def test_an_interrupted_and_resumed_study_equals_the_uninterrupted_one(fmu_dir, tmp_path):
    """A reduced study (the paper's method and USDE only, 0.5 s) run through; then one run's folder and the report
    removed (as a kill leaves it) and `--resume`: the kept run is read back, the other run again, and tables.json
    equals the uninterrupted study's in every number but the wall times and the measured compute costs."""
    from quadcosim.study.reproduce import run_study
    from quadcosim.study.runs import STUDY

    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    study = tuple(e for e in STUDY if e.scenario in ("paper", "paper_usde"))
    for e in study:
        text = (ROOT / "scenarios" / f"{e.scenario}.toml").read_text()
        (scenarios / f"{e.scenario}.toml").write_text(text.replace("stop = 80.0", "stop = 0.5"))
    out = tmp_path / "study"
    run_study(out, jobs=2, fmu_dir=fmu_dir, scenario_dir=scenarios, study=study, progress=False)
    whole = json.loads((out / "tables.json").read_text())
    kept = R.read_manifest(out / "runs" / "paper")["run_id"]
    R.remove_tree(out / "runs" / "paper_usde")
    (out / "tables.json").unlink()
    resumed = run_study(out, jobs=2, fmu_dir=fmu_dir, scenario_dir=scenarios, study=study, progress=False, resume=True)
    again = json.loads((out / "tables.json").read_text())
    assert resumed.crashed == [] and again["runs"]["paper"]["events"]["tau_peak"]
    assert R.read_manifest(out / "runs" / "paper")["run_id"] == kept  # read back, not run again
    assert _stable(again) == _stable(whole)


# -- Python FMU states (issue 16): sealed, checked, refused with a message, never a crash or a NaN --------------


def _sealed_variant(blob: bytes, change) -> bytes:
    """The serialized state `blob` with its JSON content changed by `change(payload)` and sealed again (a valid
    checksum: what a host that knows the format could hand over)."""
    from fmu_src import fmu_state
    from fmu_src.fmi_runtime import FMU_VERSION

    payload = json.loads(blob[blob.index(b"{") : -32])
    change(payload)
    return fmu_state.seal(payload["model"], FMU_VERSION, payload)


@pytest.mark.integration
@pytest.mark.parametrize(
    "model,change,reason",
    [
        ("QuadrotorPlant", lambda p: p.update(time=float("nan")), "time = nan s is not a finite number"),
        ("AdaptiveUSDEController", lambda p: p["vars"].update(tau_x=float("nan")), "variable tau_x = nan is not a finite"),
        ("RBFNNController", lambda p: p["core"]["estimator"]["w"][1].pop(), "core.estimator.w[1] has 8 entries"),
        ("RBFNNController", lambda p: p["vars"].update(Gamma_w=-1.0), "parameter Gamma_w = -1.0"),
        ("ESOController", lambda p: p["core"]["estimator"].update(dw_hat=[0.0, 10**400, 0.0]), "a double can hold"),
        ("USDEController", lambda p: p.pop("dirty"), "lacks ['dirty']"),
        ("AttitudeReference", lambda p: p["vars"].update(mode=True), "variable mode = True is not a finite Integer"),
    ],
)
def test_a_state_with_bad_content_is_refused_at_set(fmu_dir, model, change, reason):
    """A sealed state whose content this model cannot restore (NaN time, NaN output, a list of another length, a
    parameter out of range, a 400-digit number, a missing entry, a wrong type): fmi2SetFMUstate is fmi2Fatal with an
    error log naming the entry, and the instance runs on exactly as before."""
    from fmpy.fmi1 import FMICallException

    from .fmi_helpers import Driven

    d, twin = Driven(fmu_dir / f"{model}.fmu", "inst"), Driven(fmu_dir / f"{model}.fmu", "twin")
    try:
        for x in (d, twin):
            x.step(1e-3)
        bad = _sealed_variant(bytes(d.slave.serializeFMUstate(d.slave.getFMUstate())), change)
        state = d.slave.deSerializeFMUstate(bad)
        with pytest.raises(FMICallException) as exc:
            d.slave.setFMUstate(state)
        assert exc.value.status == 4
        errors = [m for m in d.messages if m.startswith("3:")]
        assert len(errors) == 1 and errors[0].startswith("3:inst: fmi2SetFMUstate: ") and reason in errors[0], errors
        names = [v.name for v in d.md.modelVariables if v.causality == "output"]
        for x in (d, twin):
            x.step(1e-3)
        assert d.get(*names) == twin.get(*names)
    finally:
        d.free()
        twin.free()


@pytest.mark.integration
def test_a_damaged_or_foreign_serialized_state_is_refused_at_deserialize(fmu_dir):
    """A flipped bit, a truncated or extended blob, another format version, another FMU version: fmi2DeSerializeFMUstate
    is fmi2Fatal and the log says which (checksum, length, version)."""
    from fmpy.fmi1 import FMICallException

    from fmu_src import fmu_state

    from .fmi_helpers import Driven
    from .state_fuzz import sealed_raw

    d = Driven(fmu_dir / "QuadrotorPlant.fmu", "inst")
    try:
        good = bytes(d.slave.serializeFMUstate(d.slave.getFMUstate()))
        body = good[good.index(b"{") : -32]
        flipped = bytearray(good)
        flipped[len(good) // 2] ^= 4
        cases = [
            (bytes(flipped), "its checksum does not match"),
            (good[:-1], f"{len(good) - 1} bytes, its header announces {len(good)}"),
            (good + b"\0", "bytes appended or a length altered"),
            (sealed_raw(fmu_state.FORMAT_VERSION + 1, "QuadrotorPlant", "1.0.0", body), "format version 2"),
            (sealed_raw(fmu_state.FORMAT_VERSION, "QuadrotorPlant", "0.9.0", body), "version 0.9.0 of QuadrotorPlant"),
            (sealed_raw(fmu_state.FORMAT_VERSION, "ESOController", "1.0.0", body), "saved by a ESOController instance"),
        ]
        for blob, reason in cases:
            with pytest.raises(FMICallException) as exc:
                d.slave.deSerializeFMUstate(blob)
            assert exc.value.status == 4 and reason in d.messages[-1], (reason, d.messages[-1])
        d.slave.setFMUstate(d.slave.deSerializeFMUstate(good))  # the instance still takes its own state
        d.step(1e-3)
    finally:
        d.free()


@pytest.mark.integration
def test_state_fuzzer_never_crashes_hangs_or_yields_nan(fmu_dir):
    """Seeded fuzzing of serialized states (bit flips, truncation, appended bytes, other models, other versions, content
    re-sealed with NaN, Inf, huge numbers, wrong types and lengths) on every Python FMU, bounded in time: the
    host process never dies or hangs, a refused state leaves the instance as it was, no output is ever non-finite,
    and every damaged envelope is refused."""
    proc = subprocess.run(
        [sys.executable, "-m", "tests.state_fuzz", str(fmu_dir), "16", "60", "40"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-3000:])
    report = json.loads(proc.stdout.splitlines()[-1])["models"]
    assert sorted(report) == sorted(MODELS)
    for model, r in report.items():
        assert r["violations"] == [], (model, r["violations"])
        assert r["cases"] >= 20, (model, r)
        accepted = [k for k in r["counts"] if k.endswith("accepted")]
        assert all(k.startswith("content") for k in accepted), (model, r["counts"])
    kinds = {k.split()[0] for r in report.values() for k in r["counts"]}
    assert kinds == {"flip", "truncate", "append", "other_model", "other_version", "content"}


# -- FMU files that cannot run here (issue 16): named before anything is loaded -----------------------------------


def _rezip(src: Path, dst: Path, drop: tuple[str, ...] = (), put: dict[str, bytes] | None = None) -> Path:
    """A copy of the FMU `src` without the members starting with `drop`, with the members `put` replaced or added."""
    put = put or {}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if info.filename.startswith(drop) or info.filename in put:
                continue
            zout.writestr(info, zin.read(info))
        for name, data in put.items():
            zout.writestr(name, data)
    return dst


def _hostile_fmus(fmu_dir: Path, native_dir: Path, tmp: Path) -> dict[str, tuple[Path, str]]:
    """name -> (a broken QuadrotorPlant FMU, the words its refusal must contain)."""
    import _ctypes

    nat = native_dir / "fmi2"
    so = "binaries/linux64/QuadrotorPlant.so"
    eso = zipfile.ZipFile(nat / "ESOController.fmu").read("binaries/linux64/ESOController.so")
    script = zipfile.ZipFile(fmu_dir / "ESOController.fmu").read("resources/slavemodule.txt")
    return {
        "no_binary": (
            _rezip(nat / "QuadrotorPlant.fmu", tmp / "nobin.fmu", drop=("binaries/linux64/",)),
            "no binary for linux64",
        ),
        "foreign_binary": (
            _rezip(nat / "QuadrotorPlant.fmu", tmp / "foreign.fmu", put={so: eso}),
            "binary of model ESOController in an FMU of model QuadrotorPlant",
        ),
        "foreign_script": (
            _rezip(fmu_dir / "QuadrotorPlant.fmu", tmp / "script.fmu", put={"resources/slavemodule.txt": script}),
            "slave script of model ESOController in an FMU of model QuadrotorPlant",
        ),
        "no_symbols": (
            _rezip(nat / "QuadrotorPlant.fmu", tmp / "nosym.fmu", put={so: Path(_ctypes.__file__).read_bytes()}),
            "lacks 34 of the 34 FMI 2 functions",
        ),
        "not_elf": (
            _rezip(nat / "QuadrotorPlant.fmu", tmp / "notelf.fmu", put={so: b"MZ" + b"\0" * 200}),
            "not a shared library",
        ),
    }


@pytest.mark.integration
def test_fmus_that_cannot_run_here_are_named_before_loading(fmu_dir, native_dir, tmp_path, capsys):
    """An FMU without a binary for this platform, with another model's binary or slave script, with a binary lacking
    the FMI functions or one that is no shared library: `quadcosim run` exits 2 with one message naming the file and
    what is wrong; the master refuses the same FMU (FmuError) when it is handed one directly."""
    from quadcosim.cosim.master import ComponentSpec, Instance
    from quadcosim.errors import FmuError

    for name, (fmu, words) in _hostile_fmus(fmu_dir, native_dir, tmp_path).items():
        path = scenario(tmp_path, f"{name}.toml", **{'fmu = "QuadrotorPlant"': f'fmu = "{fmu}"\nrole = "plant"'})
        code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / f"out_{name}"))
        assert code == 2, (name, err)
        one_message(err, fmu.name, words)
        with pytest.raises(FmuError, match=words):
            Instance(ComponentSpec("plant", fmu, "plant"), [])


@pytest.mark.integration
def test_every_writing_command_refuses_a_folder_of_someone_elses(fmu_dir, tmp_path, capsys):
    """run, reproduce and sweep at a folder holding metrics.json, summary.md or report.md beside a user's notes, and
    export-ssp at a file that is not an SSP of ours: exit 2 naming what is there; nothing is changed. An SSP archive
    export-ssp wrote is replaced."""
    user = tmp_path / "mine"
    user.mkdir()
    files = {"metrics.json": "{}", "summary.md": "# mine", "report.md": "# mine", "notes.md": "keep", "data.csv": "1"}
    for name, text in files.items():
        (user / name).write_text(text)
    path = scenario(tmp_path)
    sweep = _sweep(tmp_path, 'stop = 0.2\n[grid]\n"controller.Gamma" = [5, 25]\n')
    for argv in (
        ["run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(user)],
        ["reproduce", "--fmu-dir", str(fmu_dir), "--out", str(user)],
        ["sweep", str(sweep), "--fmu-dir", str(fmu_dir), "--out", str(user)],
    ):
        code, err = cli(capsys, *argv)
        assert code == 2, (argv[0], err)
        one_message(err, "--out", "'notes.md'", "'data.csv'", "'metrics.json'")
    assert {p.name: p.read_text() for p in user.iterdir()} == files
    ssp = tmp_path / "thesis.ssp"
    ssp.write_bytes(b"my own archive")
    code, err = cli(capsys, "export-ssp", str(path), "--fmu-dir", str(fmu_dir), "-o", str(ssp))
    assert code == 2
    one_message(err, "-o", "not an SSP archive written by quadcosim")
    assert ssp.read_bytes() == b"my own archive"
    ours = tmp_path / "ours.ssp"
    for _ in range(2):  # written, then replaced
        assert cli(capsys, "export-ssp", str(path), "--fmu-dir", str(fmu_dir), "-o", str(ours))[0] == 0


@pytest.mark.integration
@pytest.mark.parametrize(
    "kind,text,needles",
    [
        ("deep", "x = " + "[" * 2000 + "]" * 2000 + "\n", ["nested too deeply"]),
        ("deep_table", "x = " + "{ a = " * 2000 + "1" + " }" * 2000 + "\n", ["nested too deeply"]),
        ("big_int", "", ["scenario.stop", "an integer of 400 digits", "64-bit"]),
        ("huge_int", "", ["more than 4300 digits"]),
        ("long_name", "", ["scenario.name", "10,000,002 characters"]),
    ],
)
def test_hostile_values_in_a_scenario_or_sweep_file(fmu_dir, tmp_path, capsys, kind, text, needles):
    """A scenario and a sweep file nested 2000 levels deep, a 400-digit integer where a float is expected, more digits
    than Python converts, a 10 MB name: exit 2, one message under 1000 characters naming what is wrong, no traceback."""
    replace = {
        "big_int": {"stop = 80.0": "stop = " + "9" * 400},
        "huge_int": {"stop = 80.0": "stop = " + "9" * 5000},
        "long_name": {'name = "paper"': 'name = "' + "x" * 10_000_000 + '"'},
    }.get(kind, {})
    path = tmp_path / "s.toml"
    body = PAPER
    for a, b in replace.items():
        body = body.replace(a, b)
    path.write_text(text + body)
    code, err = cli(capsys, "run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "out"))
    assert code == 2
    one_message(err, *needles)
    assert len(err) < 1000, len(err)
    grid = "9" * 400 if kind == "big_int" else "5"
    sweep = tmp_path / "sw.toml"
    sweep.write_text(
        text + f'[sweep]\nbase = "{path if kind != "deep" else ROOT / "scenarios" / "paper.toml"}"\n'
        f'controllers = ["AdaptiveUSDEController"]\nstop = 0.2\n[grid]\n"controller.Gamma" = [{grid}, 25]\n'
    )
    code, err = cli(capsys, "sweep", str(sweep), "--fmu-dir", str(fmu_dir), "--dry-run")
    assert code == 2, err
    assert "Traceback" not in err and len(err) < 1000 and len(err.strip().splitlines()) == 1, err[:2000]
