"""The child process of one sweep run: `python -m quadcosim.sweeps.child DIR` runs DIR/scenario.pkl, writes DIR/result.json.

Kept apart from the Dask code so that a child imports only the bench (about 0.3 s), never dask.
"""

from __future__ import annotations

import json
import os
import pickle
import sys
import threading
import time
from pathlib import Path

CHILD_IN, CHILD_OUT = "scenario.pkl", "result.json"


def _watch_parent() -> None:
    """End this child when its worker dies (SIGKILL of the worker leaves no one to stop it otherwise)."""
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, daemon=True, name="watch-parent").start()


def run_one(sc) -> dict:
    """One run of a sweep: {status, error, fail_time_s, metrics} (in this child, or in process in the worker for
    native FMUs: quadcosim.sweeps.run)."""
    from ..cosim.runner import run
    from ..errors import SimulationError

    try:
        summary = run(sc, None, plots=False, progress=False, keep=False)
    except SimulationError as exc:  # refused before the first step (e.g. a parameter the FMU rejects at initialization)
        return {"status": "failed", "error": str(exc), "fail_time_s": exc.time, "metrics": None}
    err = summary.result.error
    return {
        "status": "ok" if err is None else "failed",
        "error": str(err) if err is not None else None,
        "fail_time_s": err.time if err is not None else None,
        "metrics": summary.metrics,
    }


def main(workdir: str) -> int:
    _watch_parent()

    d = Path(workdir)
    with open(d / CHILD_IN, "rb") as f:
        sc = pickle.load(f)
    tmp = d / (CHILD_OUT + ".tmp")
    tmp.write_text(json.dumps(run_one(sc), allow_nan=True), encoding="utf-8")
    os.replace(tmp, d / CHILD_OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
