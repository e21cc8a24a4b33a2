"""The CPU of a run's five figures, drawn in this process as the writer's helper draws them (issue 28 item 3).

    .venv/bin/python benchmarks/run_figures.py [--repeat 3]
    PYTHONPATH=/tmp/before .venv/bin/python benchmarks/run_figures.py    # another tree's plots (git archive REV)

Runs `scenarios/paper.toml` over the native FMUs (build/fmus-native, or $QUADCOSIM_NATIVE_DIR) in process, then
times `plots.warm()` and each figure of the run (`plots.figures(..., only={name})`: drawn, encoded, written), round
after round: the first round's first figure reuses what warm() left, as the helper's does. Printed: CPU seconds
(process time) of each, and the load average before and after (the machine is shared: state it).
"""

from __future__ import annotations

import argparse
import inspect
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3, help="rounds of the five figures")
    args = ap.parse_args(argv)
    os.environ.setdefault("QUADCOSIM_NATIVE_DIR", str(ROOT / "build" / "fmus-native"))
    import quadcosim as qc
    from quadcosim.cosim import metrics as M

    load0 = os.getloadavg()[0]
    res = qc.run(qc.load("paper"))
    sm = M.SignalMap.from_columns(res.signals, "plant", "reference", "controller")
    c0 = time.process_time()
    from quadcosim.cosim import plots

    c1 = time.process_time()
    if inspect.signature(plots.warm).parameters:  # a tree before issue 28's third round: warm() of no argument
        plots.warm("AdaptiveUSDEController")
    else:
        plots.warm()
    print(f"import of cosim.plots {c1 - c0:.3f} s CPU, warm() {time.process_time() - c1:.3f} s CPU")
    with tempfile.TemporaryDirectory(prefix="qc_run_figures_") as out:
        for r in range(args.repeat):
            costs = []
            for name in plots.FIGURES:
                c = time.process_time()
                plots.figures(res.time, res.data, sm, Path(out), "paper", "AdaptiveUSDEController", only={name})
                costs.append(f"{name} {time.process_time() - c:.3f}")
            print(f"round {r + 1}: " + ", ".join(costs) + " s CPU")
    print(f"load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after")
    return 0


if __name__ == "__main__":
    sys.exit(main())
