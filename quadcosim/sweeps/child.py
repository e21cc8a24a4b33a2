"""The child processes of sweep runs (quadcosim.sweeps.isolation starts them):

    python -m quadcosim.sweeps.child DIR              one run: DIR/scenario.pkl in, DIR/result.json out
    python -m quadcosim.sweeps.child --serve IN OUT   runs one after the other: (scenario, timeout, lean) pickled on
                                                      the pipe IN, each result as JSON on the pipe OUT, until IN closes

A lean run (`lean`, the robustness battery's) records only the columns its metrics read and computes only those
(cosim.metrics_lean), bit for bit the full metrics' numbers; a full run gives everything a sweep records.

Kept apart from the Dask code so that a child imports only the bench (about 0.3 s), never dask. A child ends with its
parent (the parent-death signal, and a watch on the parent's pid where that signal does not exist).
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import sys
import threading
import time
from pathlib import Path

from ..lifetime import die_with_parent

CHILD_IN, CHILD_OUT = "scenario.pkl", "result.json"


def _die_with_parent() -> None:
    """End this child when its parent dies (a SIGKILL of the worker leaves no one to stop it otherwise): at once by
    the kernel on Linux (lifetime.die_with_parent), and by a thread watching the parent's pid everywhere."""
    parent = os.getppid()
    die_with_parent()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, daemon=True, name="watch-parent").start()


def run_one(sc, timeout: float | None = None, lean: bool = False) -> dict:
    """One run of a sweep: {status, error, fail_time_s, metrics}; `lean`: the lean metrics (module docstring).
    `timeout`: the master stops the run between two chunks of steps once it is past (cosim.master.deadline); a step
    that never returns is the parent's to end."""
    from ..cosim.master import deadline
    from ..errors import SimulationError

    try:
        with deadline(timeout):
            err, metrics, engine_s = _lean(sc) if lean else _full(sc)
    except SimulationError as exc:  # refused before the first step (e.g. a parameter the FMU rejects at initialization)
        return {"status": "failed", "error": str(exc), "fail_time_s": exc.time, "metrics": None}
    if err is not None and str(err).startswith(TIMEOUT_TEXT):
        return {"status": "error", "error": str(err), "fail_time_s": None, "metrics": None}
    return {
        "status": "ok" if err is None else "failed",
        "error": str(err) if err is not None else None,
        "fail_time_s": err.time if err is not None else None,
        "metrics": metrics,
        "engine_s": engine_s,  # the co-simulation's own wall time (the loop, with its FMUs' instantiation)
    }


def _full(sc) -> tuple:
    """(the error that stopped the run or None, the runner's metrics, the loop's wall time)."""
    from ..cosim.runner import run

    summary = run(sc, None, plots=False, progress=False, keep=False)
    return summary.result.error, summary.metrics, summary.wall


def _lean(sc) -> tuple:
    """(the error that stopped the run or None, the lean metrics, the loop's wall time): the record of their columns
    only, kept in memory; the full run when the scenario lacks one of them."""
    import time

    from ..cosim import metrics_lean as ML

    names = ML.columns(sc)
    if names is None:
        return _full(sc)
    master = sc.master()
    t0 = time.perf_counter()
    result = master.run(sink=None, keep=True, record=names)
    wall = time.perf_counter() - t0
    return result.error, ML.compute(result.time, result.data, ML.signal_map(sc, names), sc), wall


TIMEOUT_TEXT = "the run exceeded the sweep's timeout"  # how cosim.master's deadline message begins


def main(workdir: str) -> int:
    """One run in DIR (the fresh child of a run whose FMUs this project did not build)."""
    _die_with_parent()
    d = Path(workdir)
    with open(d / CHILD_IN, "rb") as f:
        sc, timeout, lean = pickle.load(f)
    tmp = d / (CHILD_OUT + ".tmp")
    tmp.write_text(json.dumps(run_one(sc, timeout, lean), allow_nan=True), encoding="utf-8")
    os.replace(tmp, d / CHILD_OUT)
    return 0


def serve(fd_in: int, fd_out: int) -> int:
    """Runs, one after the other, as the parent sends them (the long-lived run process of a worker)."""
    from multiprocessing.connection import Connection

    _die_with_parent()
    down, up = Connection(fd_in, writable=False), Connection(fd_out, readable=False)
    while True:
        try:
            sc, timeout, lean = pickle.loads(down.recv_bytes())
        except EOFError:
            return 0
        up.send_bytes(json.dumps(run_one(sc, timeout, lean), allow_nan=True).encode("utf-8"))


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when a run stops (it kills this process)
    if sys.argv[1] == "--serve":
        sys.exit(serve(int(sys.argv[2]), int(sys.argv[3])))
    sys.exit(main(sys.argv[1]))
