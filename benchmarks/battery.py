"""Wall time of the robustness battery (quadcosim/benchmark/robustness.py) for one built-in controller, and where it goes.

    .venv/bin/python benchmarks/battery.py USDEController            # the full battery (80 s runs, 20 draws)
    .venv/bin/python benchmarks/battery.py USDEController --quick    # the quick one
    .venv/bin/python benchmarks/battery.py USDEController --fmus python --workers 2

Prints the load average before and after, the battery's wall time, its runs and rounds, the runs' wall times summed
(in the workers), their co-simulation loops' own (the compiled engine's time for them) and the rounds' wall time
against the latter (workers x rounds / engine). benchmarks/battery_split.py splits a run's cost phase by phase.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from quadcosim.benchmark import robustness as R  # noqa: E402
from quadcosim.sweeps.batch import Batches  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("controller", help="a registered controller model, e.g. USDEController")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--fmus", default="native-fmi2")
    ap.add_argument("--workers", type=int, default=None, help="Dask workers (default: one per core; 0: in this process)")
    args = ap.parse_args()
    config = R.QUICK if args.quick else R.Config()
    before = os.getloadavg()
    t0 = time.perf_counter()
    rounds = 0

    with Batches(workers=args.workers, timeout=config.timeout) as batches:
        t_ready = time.perf_counter()
        co = R.battery(R.builtin(args.controller, args.fmus), config)
        try:
            batch = next(co)
            while True:
                rounds += 1
                batch = co.send(batches.run(batch))
        except StopIteration as stop:
            out = stop.value
    wall = time.perf_counter() - t0
    size = "quick" if args.quick else "full"
    workers = args.workers if args.workers is not None else os.cpu_count() or 1
    print(f"{args.controller}, {size} battery, FMUs {args.fmus}, workers {workers}")
    print(f"  load average before {before[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    print(f"  wall {wall:.1f} s ({t_ready - t0:.1f} s to start the cluster); {batches.runs} runs in {rounds} rounds")
    print(
        f"  the runs' wall times summed {batches.run_s:.1f} s, their loops' own {batches.engine_s:.1f} s; the rounds "
        f"{batches.round_s:.1f} s: {max(1, workers) * batches.round_s / max(batches.engine_s, 1e-9):.2f}x the engine's time"
    )
    dm, gm, tl = out.get("delay_margin", {}), out.get("gain_margin", {}), out.get("torque_limit", {})
    print(
        f"  delay margin {dm.get('samples')} samples, inertia scale {gm.get('scale_min')} to {gm.get('scale_max')}, "
        f"torque limit {tl.get('tau_max_Nm')} N.m, nominal steady RMSE {out['nominal']['steady_rmse_deg']} deg"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
