"""Whole commands over the native FMUs, timed as a user runs them: the targets of the compiled engine (issue 17).

    .venv/bin/python benchmarks/studies.py [--repeat 3] [--only run,sweep,reproduce,reproduce_robustness] [--json]

- `run`: `quadcosim run scenarios/paper.toml --fmus native-fmi2`, with figures and with `--no-plots`, interleaved
  (targets 1.5 s and 1.0 s on an idle machine);
- `sweep`: `quadcosim sweep scenarios/sweeps/monte_carlo.toml` (500 runs of 80 s, native FMUs, 2 local workers;
  target 60 s), once;
- `reproduce`: `quadcosim reproduce --fmus native-fmi2 --robustness off` (18 runs, the report; target 60 s), once;
  the robustness section that `reproduce` runs by default is timed apart (`--robustness full --no-cache`: the
  whole command), as `reproduce_robustness`.

Each command runs in a fresh process into a temporary folder; printed: wall time, CPU time of the process and
everything it started (user + sys), and the load average before and after (the machine is shared: state it).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
QUADCOSIM = [sys.executable, "-m", "quadcosim.cli"]


def timed(args: list[str]) -> dict[str, float]:
    """Wall and CPU seconds of one command (its process and its children), and the load average around it."""
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.Popen([*QUADCOSIM, *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode() if proc.stderr else ""
    code = os.waitstatus_to_exitcode(status)
    if code not in (0, 1):  # 1: a sweep or study with runs that stopped (reported, not a failure of the command)
        raise RuntimeError(f"quadcosim {' '.join(args)} failed ({code}): {err[-2000:]}")
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "load_before": load0, "load_after": os.getloadavg()[0]}


def run_figures(repeat: int) -> dict:
    """`quadcosim run` over the native FMUs with figures and without, interleaved, `repeat` rounds."""
    got: dict[str, list[dict[str, float]]] = {"with_figures": [], "no_plots": []}
    with tempfile.TemporaryDirectory(prefix="qc_studies_run_") as tmp:
        for _ in range(repeat):
            for key, extra in (("with_figures", []), ("no_plots", ["--no-plots"])):
                out = Path(tmp) / key
                got[key].append(timed(["run", "scenarios/paper.toml", "--fmus", "native-fmi2", "--out", str(out), *extra]))
    return {k: {"median_wall_s": statistics.median(r["wall_s"] for r in v), "runs": v} for k, v in got.items()}


def sweep() -> dict:
    with tempfile.TemporaryDirectory(prefix="qc_studies_sweep_") as tmp:
        return timed(["sweep", "scenarios/sweeps/monte_carlo.toml", "--out", str(Path(tmp) / "mc"), "--no-progress"])


def reproduce() -> dict:
    with tempfile.TemporaryDirectory(prefix="qc_studies_repro_") as tmp:
        return timed(["reproduce", "--fmus", "native-fmi2", "--robustness", "off", "--out", str(Path(tmp) / "repro")])


def reproduce_robustness() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "repro")
        return timed(["reproduce", "--fmus", "native-fmi2", "--robustness", "full", "--no-cache", "--out", out])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3, help="rounds of the whole-run pair (default 3)")
    ap.add_argument(
        "--only",
        default="run,sweep,reproduce,reproduce_robustness",
        help="which of run, sweep, reproduce, reproduce_robustness (comma separated)",
    )
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    which = [w.strip() for w in args.only.split(",") if w.strip()]
    unknown = [w for w in which if w not in ("run", "sweep", "reproduce", "reproduce_robustness")]
    if unknown:
        ap.error(f"--only: unknown {', '.join(unknown)}")
    out: dict = {"cores": os.cpu_count()}
    if "run" in which:
        out["run"] = run_figures(args.repeat)
    if "sweep" in which:
        out["sweep"] = sweep()
    if "reproduce" in which:
        out["reproduce"] = reproduce()
    if "reproduce_robustness" in which:
        out["reproduce_robustness"] = reproduce_robustness()
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for key, r in out.get("run", {}).items():
        walls = ", ".join(f"{x['wall_s']:.2f}" for x in r["runs"])
        loads = ", ".join(f"{x['load_before']:.1f}" for x in r["runs"])
        median = r["median_wall_s"]
        print(f"quadcosim run paper.toml --fmus native-fmi2 ({key}): median {median:.2f} s (walls {walls}; load {loads})")
    names = {"sweep": "sweep", "reproduce": "reproduce --robustness off", "reproduce_robustness": "reproduce (robustness)"}
    for key, name in names.items():
        if key in out:
            r = out[key]
            print(
                f"quadcosim {name}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU (load {r['load_before']:.1f} before, "
                f"{r['load_after']:.1f} after)"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
