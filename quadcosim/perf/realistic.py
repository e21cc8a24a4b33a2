"""The realistic loop's row of the speed benchmark: 80 s of the six-FMU realistic loop (the issue counts seven;
scenarios/realistic/paper_adaptive_usde.toml: rotors, IMU, estimator) beside today's three-FMU paper loop, both native
FMI 2 FMUs under the compiled engine, interleaved round by round in one process; the target is at most 2x the paper loop's time
(docs/performance.md)."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from ..cosim import scenario as S
from ..cosim.scenario import Scenario
from .engines import run_compiled

REALISTIC = Path(__file__).resolve().parents[2] / "scenarios" / "realistic" / "paper_adaptive_usde.toml"
TARGET = 2.0  # realistic / paper wall time, at most


def realistic_row(paper: Scenario, native_dir: Path, repeat: int, path: Path = REALISTIC) -> dict | None:
    """The realistic loop's and the paper loop's compiled runs over the native FMUs of `native_dir` (the paper scenario
    `paper` already on them), `repeat` interleaved rounds each: medians and the ratio; None when a realistic FMU is not
    built there."""
    try:
        real = S.load(path, native_dir).with_settings(stop=paper.stop, step=paper.step)
    except Exception:  # noqa: BLE001 - a realistic FMU not built in this folder: no row
        return None
    walls: dict[str, list[float]] = {"paper": [], "realistic": []}
    cpus: dict[str, list[float]] = {"paper": [], "realistic": []}
    for _ in range(repeat):
        for name, sc in (("paper", paper), ("realistic", real)):
            c0, t0 = time.process_time(), time.perf_counter()
            run_compiled(sc)
            walls[name].append(time.perf_counter() - t0)
            cpus[name].append(time.process_time() - c0)
    wall = {k: statistics.median(v) for k, v in walls.items()}
    cpu = {k: statistics.median(v) for k, v in cpus.items()}
    return {
        "scenario": real.name,
        "components": len(real.components),
        "wall_s": wall,
        "walls_s": walls,
        "cpu_s": cpu,
        "realistic_vs_paper": wall["realistic"] / wall["paper"],
        "cpu_realistic_vs_paper": cpu["realistic"] / cpu["paper"],
        "target": TARGET,
    }


def report_line(row: dict) -> str:
    """The row as `quadcosim bench` prints it."""
    return (
        f"  realistic loop ({row['components']} FMUs, {row['scenario']}) vs the paper loop (3 FMUs), compiled engine over "
        f"native FMI 2: {row['wall_s']['realistic']:.3f} s vs {row['wall_s']['paper']:.3f} s, "
        f"{row['realistic_vs_paper']:.2f}x (CPU time: {row['cpu_realistic_vs_paper']:.2f}x; target <= {row['target']:g})"
    )
