"""Whole `quadcosim run` of a scenario with two source trees, interleaved: before and after the speed work.

    git archive a06b2bc | tar -x -C /tmp/before          # the tree before the speed work
    PYTHONPATH=/tmp/before .venv/bin/python /tmp/before/build_fmu.py --out /tmp/before/build/fmus
    .venv/bin/python build_fmu.py --out /tmp/after_fmus
    .venv/bin/python benchmarks/before_after.py --before /tmp/before --after-fmus /tmp/after_fmus [--repeat 3]

Each round runs the before tree (its own FMUs, through PYTHONPATH) and then this tree, each in a fresh
process; it prints every wall time, CPU time (user + sys of the process and its helpers) and the medians.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def one(tree: Path, fmus: Path, scenario: Path) -> tuple[float, float]:
    with tempfile.TemporaryDirectory(prefix="qc_before_after_") as out:
        env = dict(os.environ, PYTHONPATH=str(tree))
        cmd = [sys.executable, "-m", "quadcosim.cli", "run", str(scenario), "--fmu-dir", str(fmus), "--out", out]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"{tree}: {proc.stderr.read().decode()[-2000:] if proc.stderr else ''}")
        return wall, usage.ru_utime + usage.ru_stime


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", type=Path, required=True, help="source tree before the speed work (with build/fmus)")
    ap.add_argument("--before-fmus", type=Path, help="its FMUs (default: BEFORE/build/fmus)")
    ap.add_argument("--after-fmus", type=Path, default=ROOT / "build" / "fmus", help="this tree's FMUs")
    ap.add_argument("--scenario", default="scenarios/paper.toml", help="relative to each tree")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    trees = {
        "before": (args.before.resolve(), (args.before_fmus or args.before / "build" / "fmus").resolve()),
        "after": (ROOT, args.after_fmus.resolve()),
    }
    walls: dict[str, list[float]] = {k: [] for k in trees}
    cpus: dict[str, list[float]] = {k: [] for k in trees}
    for r in range(args.repeat):
        for name, (tree, fmus) in trees.items():
            w, c = one(tree, fmus, tree / args.scenario)
            walls[name].append(w)
            cpus[name].append(c)
            print(f"round {r + 1}: {name:6s} wall {w:6.2f} s  CPU {c:6.2f} s", flush=True)
    for name in trees:
        print(f"median {name:6s} wall {statistics.median(walls[name]):6.2f} s  CPU {statistics.median(cpus[name]):6.2f} s")
    print(f"speed-up (wall): {statistics.median(walls['before']) / statistics.median(walls['after']):.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
