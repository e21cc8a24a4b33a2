"""The robustness battery's rate against the machine's (docs/performance.md, "Batteries at the machine's rate"): the
figures' arithmetic and their lines in `quadcosim bench`'s report.

Two figures, each a ratio measured in one run:

- `battery_vs_compiled` (every `quadcosim bench`; measured by benchmark/speed.py, which builds the battery's loops): a
  sample of the battery's own runs (PROBES of the full battery on
  the paper's method: nominal, delays on both sides, heavier and lighter plants, a torque limit, noise, a Monte Carlo
  draw, an excited run), each timed as the battery runs it (sweeps.run.run_task: the worker's long-lived run process,
  the lean metrics, the result back) and as the compiled engine alone runs it in this process (the master's run, no
  sink), interleaved round by round; the ratio of the summed times: what one run costs the battery, task dispatch
  aside, over the engine's time for it.
- `robustness_rate_vs_compiled` (`quadcosim bench --robustness`): the whole `quadcosim robustness --no-cache
  --constraint grid` (the battery and the grid's matched comparison), its runs a second against the compiled engine's
  rate for the same runs on the same cores (cores x runs / the runs' own loop time, robustness.json's `engine_s`):
  everything included (start-up, Dask, scenario building, metrics, the report). Beside it the floor's rate for those
  runs, the engine's scaled by the paper run's floor/engine ratio of the same benchmark.
"""

from __future__ import annotations

import os
from typing import Any

RATIO_TARGET = 1.3  # docs/performance.md: a battery run within 1.3x of the compiled engine's


def cores() -> int:
    """The cores this process may run on."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def rates(robustness: dict[str, Any], compiled_vs_floor: float | None, paper: dict[str, float]) -> dict[str, Any]:
    """The runs a second of the robustness command (`robustness`: its runs, wall_s of the command, the runs' engine_s),
    the compiled engine's for the same runs on this machine's cores and the floor's (scaled by `compiled_vs_floor`);
    and, for the issue's comparison, the paper run's (80 s) rates of the compiled engine and the floor (`paper`:
    their wall times)."""
    n, wall, engine_s = robustness["runs"], robustness["wall_s"], robustness["engine_s"]
    k = cores()
    out: dict[str, Any] = {"cores": k, "runs": n, "battery_runs_per_s": n / wall}
    if engine_s:
        out["compiled_runs_per_s"] = k * n / engine_s
        out["ratio"] = out["compiled_runs_per_s"] / out["battery_runs_per_s"]
        if compiled_vs_floor:
            out["floor_runs_per_s"] = out["compiled_runs_per_s"] * compiled_vs_floor
    out["paper_runs_per_s"] = {name: k / w for name, w in paper.items() if w}
    return out


def report_lines(r: dict[str, Any]) -> list[str]:
    """The lines `quadcosim bench` prints for these figures (each as present in the benchmark's result `r`)."""
    lines = []
    row = r.get("battery")
    if row:
        lines.append(
            f"  a battery run (run process, lean metrics) / the compiled engine's run of it: {row['ratio']:.2f}x "
            f"({row['battery_s']:.3f} s against {row['engine_s']:.3f} s for {row['runs']} runs; target <= {RATIO_TARGET:g})"
        )
    got = r.get("robustness_rates")
    if got:
        paper = ", ".join(f"{k} {v:.1f}" for k, v in got["paper_runs_per_s"].items())
        lines.append(
            f"  quadcosim robustness --no-cache --constraint grid: {got['runs']} runs at {got['battery_runs_per_s']:.1f} a "
            f"second on {got['cores']} cores; the compiled engine runs them at {got.get('compiled_runs_per_s', 0):.1f}, the "
            f"floor at {got.get('floor_runs_per_s', 0):.1f}: {got.get('ratio', 0):.2f}x (target <= {RATIO_TARGET:g}); "
            f"80 s paper runs a second: {paper}"
        )
    return lines
