"""Where a sweep run executes, and the watchdog that ends it: never in the process that waits for it.

Every run goes into a child process, so that a step that never returns, a crash or an `exit` inside an FMU ends that
process only, and the run is reported as what happened (the timeout, the signal, the exit status); the process that
waits (a Dask worker, or the command itself with `--workers 0`) lives on:

- `fresh_child`: a new interpreter for this one run (`python -m quadcosim.sweeps.child DIR`); for any FMU this project
  did not build, and for Python FMUs (pythonfmu keeps interpreter state between runs);
- `RunProcess`: one long-lived child per waiting thread that runs the runs of native FMUs this project built
  (cosim.scenario.native_only, decided by the files' sha256, fmus/built.py) one after the other, so that they pay
  Python's start-up once; after a crash or a timeout the next run starts a new one.

The watchdog is the waiting side's clock: at `timeout` seconds (plus GRACE for the master's own stop between two
chunks of steps, which keeps the process) the child is killed with SIGKILL. Each child gets a temporary folder of its
own as TMPDIR (the FMUs it unpacks), removed when it ends, and named after the waiting process
(cosim.master.EXTRACT_PREFIX), so that what a killed worker leaves is removed by the next process that unpacks an FMU.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from ..cosim.master import EXTRACT_PREFIX
from ..cosim.scenario import Scenario
from .child import CHILD_IN, CHILD_OUT

GRACE = 1.0  # s past the timeout for the master's own stop (which keeps the process) before the kill
_TAIL = 600  # characters of a dead child's stderr kept in the message


def tail(text: str, n: int = _TAIL) -> str:
    """The last `n` characters of `text` on one line (its lines joined by " | ")."""
    text = " | ".join(line.strip() for line in text.strip().splitlines() if line.strip())
    return text if len(text) <= n else "..." + text[-n:]


def timeout_result(timeout: float) -> dict[str, Any]:
    """The result of a run stopped by the watchdog: status "error" (the infrastructure stopped it, not the model)."""
    return {
        "status": "error",
        "error": f"the run exceeded the sweep's timeout of {timeout:g} s inside an FMU call that did not return; its "
        "process was killed",
        "fail_time_s": None,
        "metrics": None,
    }


def ended_result(returncode: int | None, stderr: str) -> dict[str, Any]:
    """The result of a run whose process ended before it answered: its signal or exit status and its last words."""
    if returncode is not None and returncode < 0:
        try:
            how = f"signal {signal.Signals(-returncode).name}"
        except ValueError:
            how = f"signal {-returncode}"
    else:
        how = f"exit status {returncode}"
    return {
        "status": "error",
        "error": f"the simulation process ended with {how}: {tail(stderr) or 'no message'}",
        "fail_time_s": None,
        "metrics": None,
    }


def _child_tmp(label: str = "") -> str:
    """A fresh TMPDIR for a child, named after this process (removed as a stale extraction once this process is gone)
    and the run (`label`: its id, for a reader of `ps`)."""
    return tempfile.mkdtemp(
        prefix=f"{EXTRACT_PREFIX}{os.getpid()}-run-{label}-" if label else f"{EXTRACT_PREFIX}{os.getpid()}-run-"
    )


ONE_THREAD = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")  # as distributed's nanny gives its workers


def child_env(tmp: str) -> dict[str, str]:
    """A run's child's environment: this one with TMPDIR `tmp` and, unless set, one BLAS thread (a run's spectra are
    one small matrix product per chunk, which a second thread slows on cores the other runs occupy; its result is the
    same bits with one thread or several, as a Dask worker's runs always had it)."""
    return {**{k: "1" for k in ONE_THREAD}, **os.environ, "TMPDIR": tmp}


def fresh_child(sc: Scenario, timeout: float | None, label: str = "", lean: bool = False) -> dict[str, Any]:
    """One run in a new interpreter, killed at the timeout; its result (never raises for what the child does)."""
    d = _child_tmp(label)
    try:
        with open(Path(d) / CHILD_IN, "wb") as f:
            pickle.dump((sc, timeout, lean), f)
        try:
            proc = subprocess.run(
                [sys.executable, "-m", "quadcosim.sweeps.child", d],
                env=child_env(d),
                capture_output=True,
                text=True,
                timeout=None if timeout is None else timeout + GRACE,
                stdin=subprocess.DEVNULL,
                start_new_session=True,  # Ctrl-C at a terminal reaches the waiting process alone, which kills this one
            )
        except subprocess.TimeoutExpired:
            return timeout_result(float(timeout or 0.0))
        result = Path(d) / CHILD_OUT
        if proc.returncode != 0 or not result.is_file():
            return ended_result(proc.returncode, proc.stderr)
        return json.loads(result.read_text(encoding="utf-8"))
    finally:
        shutil.rmtree(d, ignore_errors=True)


class RunProcess:
    """A long-lived child that runs scenarios one after the other (`python -m quadcosim.sweeps.child --serve`),
    started on the first run and again after one that killed it."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.tmp = ""
        self.err: Any = None
        self.down: Connection | None = None
        self.up: Connection | None = None

    def _start(self) -> None:
        self.tmp = _child_tmp()
        self.err = open(Path(self.tmp) / "stderr.txt", "w+b")  # noqa: SIM115 - kept open for the child's life
        down_r, down_w = os.pipe()
        up_r, up_w = os.pipe()
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "quadcosim.sweeps.child", "--serve", str(down_r), str(up_w)],
                pass_fds=(down_r, up_w),
                env=child_env(self.tmp),
                stdin=subprocess.DEVNULL,
                stdout=self.err,
                stderr=self.err,
                start_new_session=True,
            )
        finally:
            os.close(down_r)
            os.close(up_w)
        self.down, self.up = Connection(down_w, readable=False), Connection(up_r, writable=False)

    def run(self, sc: Scenario, timeout: float | None, lean: bool = False) -> dict[str, Any]:
        """The run's result (`lean`: its lean metrics, sweeps.child): the child's answer, or what ended it (the
        timeout, its signal or exit status)."""
        if self.proc is None or self.proc.poll() is not None:
            self.close()
            self._start()
        assert self.down is not None and self.up is not None and self.proc is not None
        start = os.fstat(self.err.fileno()).st_size
        try:
            self.down.send_bytes(pickle.dumps((sc, timeout, lean)))
            if self.up.poll(None if timeout is None else timeout + GRACE):
                return json.loads(self.up.recv_bytes())
        except (EOFError, OSError):  # the child died (before or while it ran this scenario)
            return self._ended(start)
        except BaseException:  # Ctrl-C while waiting: the run is abandoned, its process with it
            self.close(kill=True)
            raise
        self.close(kill=True)
        return timeout_result(float(timeout or 0.0))

    def _ended(self, start: int) -> dict[str, Any]:
        assert self.proc is not None
        try:
            code = self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # pragma: no cover - closed its pipe but lives on
            self.proc.kill()
            code = self.proc.wait()
        self.err.seek(start)
        text = self.err.read().decode("utf-8", "replace")
        self.close()
        return ended_result(code, text)

    def close(self, kill: bool = False) -> None:
        """End the child (its input closed: it leaves after the run in hand; `kill`: at once) and remove its folder."""
        for conn in (self.down, self.up):
            if conn is not None:
                conn.close()
        self.down = self.up = None
        if self.proc is not None:
            if kill:
                self.proc.kill()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.proc = None
        if self.err is not None:
            self.err.close()
            self.err = None
        if self.tmp:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = ""


_LOCAL = threading.local()
_ALL: list[RunProcess] = []
_ALL_LOCK = threading.Lock()


def run_process() -> RunProcess:
    """This thread's long-lived run process (a worker's threads run one run each at a time)."""
    rp = getattr(_LOCAL, "rp", None)
    if rp is None:
        rp = _LOCAL.rp = RunProcess()
        with _ALL_LOCK:
            _ALL.append(rp)
    return rp


def close_run_processes() -> None:
    """End every long-lived run process of this process (at exit, and when a command's batches end)."""
    with _ALL_LOCK:
        procs = list(_ALL)
    for rp in procs:
        rp.close()


atexit.register(close_run_processes)


def isolated(sc: Scenario, timeout: float | None, shared: bool, label: str = "", lean: bool = False) -> dict[str, Any]:
    """Run `sc` in this thread's long-lived run process (`shared`: native FMUs this project built) or in a fresh
    child; {status, error, fail_time_s, metrics} (`lean`: the lean metrics, sweeps.child), never raising for what the
    FMUs do."""
    return run_process().run(sc, timeout, lean) if shared else fresh_child(sc, timeout, label, lean)


IN_CHILD_ENV = "QUADCOSIM_IN_CHILD"  # in a command's own child process: the file its exit status goes to
_EXIT_STATUS = "exit-status"


def in_child() -> bool:
    """Whether this process is the child a command started to run its FMUs in (command_in_child)."""
    return bool(os.environ.get(IN_CHILD_ENV))


def note_exit_status(code: int) -> None:
    """In a command's child: write the exit status the command chose, so that the parent can tell it from an `exit`
    inside an FMU (which ends the process with a status of the FMU's, maybe 0, and without its results)."""
    where = os.environ.get(IN_CHILD_ENV)
    if where:
        with contextlib.suppress(OSError):
            Path(where).write_text(str(code), encoding="ascii")


def command_in_child(argv: list[str], timeout: float | None) -> tuple[int, str | None]:
    """Run `quadcosim ARGV` in a child process (in the terminal's process group, so that Ctrl-C reaches it and its
    output is the command's) with the watchdog of `timeout` seconds (plus GRACE). (its exit status, None) when the
    command ended by itself, else (1, what ended it: the timeout, its signal, or an exit inside an FMU). Ctrl-C or
    SIGTERM here are passed on: the child's own exit status when it then stops (it reports the interrupt itself),
    else it is killed after GRACE + 2 s and the interrupt raised again."""
    tmp = _child_tmp("command")
    status = Path(tmp) / _EXIT_STATUS
    env = dict(os.environ, TMPDIR=tmp, **{IN_CHILD_ENV: str(status)})
    try:
        proc = subprocess.Popen([sys.executable, "-m", "quadcosim.cli", *argv], env=env, stdin=subprocess.DEVNULL)
        try:
            code = proc.wait(None if timeout is None else timeout + GRACE)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return 1, f"the run exceeded --timeout {timeout:g} s inside an FMU call that did not return; its process was killed"
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM here: the child stops as cleanly (and says so itself)
            proc.send_signal(signal.SIGTERM)
            try:
                return proc.wait(GRACE + 2.0), None
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            raise
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        chosen = status.read_text(encoding="ascii").strip() if status.is_file() else None
        if chosen == str(code):
            return code, None
        return 1, ended_result(code, "")["error"].removesuffix(": no message")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
