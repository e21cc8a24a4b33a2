"""`quadcosim reproduce --full`: the tuning of the comparators (tuning.py) and the sensitivity to the sampling
(sensitivity.py) into DIR/full/, and their tables for the report (read back by `full_tables`).

    DIR/full/tuning/            the tuning sweeps and the two Monte Carlo sweeps (each a sweep folder), tuning.json
    DIR/full/sensitivity/       sensitivity.json
    DIR/full/full.json          both tables and the wall time of the full part

A plain `quadcosim reproduce` into a folder that holds DIR/full/full.json includes those tables in the report (the
folder's own earlier --full results); without it the report has no such sections.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from ..cosim.results import atomic_write_json
from . import sensitivity, tuning

FULL = "full"


def run_full(out: Path, scenario_dir: Path, fmu_dir: Path | None, jobs: int | None = None) -> dict[str, Any]:
    """Tuning, Monte Carlo comparison and sensitivity runs into out/full/; returns what full.json holds."""
    if not jobs:
        jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    t0 = time.perf_counter()
    d = out / FULL
    t1 = time.perf_counter()
    tun = tuning.run_tuning(d / "tuning", scenario_dir / "sweeps", fmu_dir, tuning.sweep_runner(jobs))
    t2 = time.perf_counter()
    print(f"full: tuning and Monte Carlo comparison in {t2 - t1:.0f} s", flush=True)
    sens = sensitivity.run_sensitivity(d / "sensitivity", scenario_dir, fmu_dir, sensitivity.child_runner(), jobs=jobs)
    t3 = time.perf_counter()
    print(f"full: sensitivity runs in {t3 - t2:.0f} s", flush=True)
    result = {
        "tuning": tun,
        "sensitivity": sens,
        "full_wall_time_s": {"tuning": t2 - t1, "sensitivity": t3 - t2, "total": t3 - t0},
        "fmu_dir": str(fmu_dir) if fmu_dir else None,
    }
    atomic_write_json(d / "full.json", result)
    return result


def full_tables(out: Path) -> dict[str, Any]:
    """The tables of an earlier --full in `out` ({} when there is none): tuning, sensitivity, full_wall_time_s."""
    f = out / FULL / "full.json"
    if not f.is_file():
        return {}
    data = json.loads(f.read_text(encoding="utf-8"))
    return {k: data[k] for k in ("tuning", "sensitivity", "full_wall_time_s") if k in data}
