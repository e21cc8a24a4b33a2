"""The speed targets of the project (docs/performance.md, "Targets") and the measurements `quadcosim bench` makes of the
ones that are whole commands: a fresh and an unchanged `python build_fmu.py`, `quadcosim reproduce` (its folder's
size too) and `quadcosim robustness --no-cache`, each in a subprocess, with the load average before and after.

A target that is a ratio is measured in one run of the benchmark (both sides interleaved, on the same load); one that
is a wall time holds on two idle cores, so each is printed with the load at the time it was measured, for the reader
to measure it again on an idle machine."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from ..fmus.catalog import ROOT


@dataclass(frozen=True)
class Target:
    """One target: what is measured, the result key in the benchmark's result, the bound and its unit, and the phase of
    the benchmark whose load goes with it (a key of the result's "loads")."""

    what: str
    key: str
    bound: float
    unit: str  # "x" (a ratio) or "s" or "MB"
    phase: str = "engines"


TARGETS = (
    Target("compiled engine / native floor (paper scenario, paired runs, CPU time)", "compiled_vs_native_floor", 1.2, "x"),
    Target("a battery run / the compiled engine's run of it (all overheads)", "battery_vs_compiled", 1.3, "x"),
    Target("quadcosim run paper.toml over native FMUs, with figures", "native_run_wall_s", 1.0, "s", "processes"),
    Target("quadcosim run paper.toml over native FMUs, --no-plots", "native_run_no_plots_wall_s", 0.5, "s", "processes"),
    Target("python build_fmu.py --no-cross, fresh (no build, empty cache)", "build_fresh_s", 45.0, "s"),
    Target("python build_fmu.py --no-cross, unchanged", "build_unchanged_s", 3.0, "s"),
    Target("quadcosim reproduce (robustness section from the cache)", "reproduce_s", 30.0, "s"),
    Target("quadcosim reproduce: its folder", "reproduce_mb", 150.0, "MB"),
    Target("quadcosim robustness --no-cache --constraint grid", "robustness_s", 45.0, "s"),
    Target("robustness runs a second / the compiled engine's", "robustness_rate_vs_compiled", 1.3, "x"),
)


def load() -> float:
    """The 1-minute load average (0 where the system does not give one)."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return 0.0


def _timed(cmd: list[str], env: dict[str, str] | None = None, cwd: Path = ROOT) -> dict[str, float]:
    """Wall time of `cmd` in a subprocess (its output discarded; a failure raises with its last lines), loads around."""
    before = load()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env={**os.environ, **(env or {})}, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return {"wall_s": wall, "load_before": before, "load_after": load()}


def measure_build(folder: Path) -> dict[str, dict[str, float]]:
    """`python build_fmu.py --no-cross` into `folder` with an empty build cache of its own (what a fresh clone does),
    then again with nothing changed."""
    cmd = [sys.executable, str(ROOT / "build_fmu.py"), "--no-cross", "-o", str(folder / "fmus")]
    cmd += ["--native-out", str(folder / "native")]
    env = {"QUADCOSIM_CACHE": str(folder / "cache")}
    return {"build_fresh_s": _timed(cmd, env), "build_unchanged_s": _timed(cmd, env)}


def folder_mb(path: Path) -> float:
    """The size of the files under `path`, in MB (10^6 bytes)."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 1e6


def measure_reproduce(folder: Path) -> dict[str, dict[str, float]]:
    """`quadcosim reproduce -o FOLDER/reproduce` (its robustness section from the default cache, as a second run of it
    finds it) and the size of what it wrote."""
    out = folder / "reproduce"
    got = _timed([sys.executable, "-m", "quadcosim.cli", "reproduce", "-o", str(out)])
    size = folder_mb(out)
    return {"reproduce_s": got, "reproduce_mb": {**got, "wall_s": size}}


def measure_robustness(folder: Path, compiled_run_s: float | None) -> dict[str, dict[str, float]]:
    """`quadcosim robustness --no-cache --constraint grid -o FOLDER/robustness` (the battery and the grid's matched
    comparison: the issue's "today's battery"), its runs a second against the compiled engine's for the same runs on
    this machine's cores (perf.battery.rates; `compiled_run_s` unused, kept for the callers), and its robustness.json's
    counts (`counts`: runs, run_s, engine_s, the command's wall_s)."""
    from .battery import cores

    out = folder / "robustness"
    cmd = [sys.executable, "-m", "quadcosim.cli", "robustness", "--no-cache", "--constraint", "grid", "--no-progress"]
    got = _timed([*cmd, "-o", str(out)])
    info = json.loads((out / "robustness.json").read_text())
    counts = {k: info.get(k) for k in ("runs", "run_s", "engine_s")} | {"wall_s": got["wall_s"], "own_wall_s": info.get("wall_s")}
    result = {"robustness_s": {**got, "runs": info.get("runs", 0)}, "counts": counts}
    if info.get("runs") and info.get("engine_s"):
        # the compiled engine's rate for the same runs on these cores over the command's: cores x wall / engine_s
        result["robustness_rate_vs_compiled"] = {**got, "wall_s": cores() * got["wall_s"] / info["engine_s"]}
    return result


def measure_commands(build: bool, reproduce: bool, robustness: bool, compiled_run_s: float | None) -> dict:
    """The whole-command measurements asked for, in a temporary folder: {key: {"wall_s": value, loads}}."""
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="qc_bench_targets_") as tmp:
        if build:
            out.update(measure_build(Path(tmp) / "build"))
        if reproduce:
            out.update(measure_reproduce(Path(tmp)))
        if robustness:
            out.update(measure_robustness(Path(tmp), compiled_run_s))
    return out


def targets_table(result: dict) -> list[str]:
    """The lines of the targets table: each target measured in `result`, its value, the bound, met or not, the load."""
    lines = ["  targets: measured, bound, met or missed, the 1-minute load average then (absolute times hold on 2 idle cores)"]
    loads = result.get("loads", {})
    for t in TARGETS:
        value, load_at = _value(result, t, loads)
        if value is None:
            continue
        unit = "x" if t.unit == "x" else f" {t.unit}"
        verdict = "met" if value <= t.bound else "MISSED"
        lines.append(f"    {t.what:66s} {value:8.2f}{unit:3s}  <= {t.bound:g}{unit:3s}  {verdict:6s}  load {load_at:.1f}")
    return lines


def _value(result: dict, target: Target, loads: dict) -> tuple[float | None, float]:
    """A target's measured value in the benchmark's result and the load when it was measured (a command's own, else
    the larger of its phase's and the start's)."""
    commands = result.get("commands", {})
    if target.key in commands:
        got = commands[target.key]
        return got["wall_s"], max(got["load_before"], got["load_after"])
    value = result.get(target.key)
    at = max(loads.get(target.phase, 0.0), loads.get("start", 0.0))
    return (value if isinstance(value, (int, float)) else None), at
