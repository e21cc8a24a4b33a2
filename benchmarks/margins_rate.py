"""The margins of a tuning point on every draw, with the margins computed by the cluster's workers against by the client
between two rounds, in one run (issue 28 item 2).

    python benchmarks/margins_rate.py [--model AdaptiveUSDEController] [--workers 2] [--draws 20] [--multiloop]

`tuning.draw_margins` (what the flight constraint measures at every point of the continuous tuning: the nominal plant
and every Monte Carlo draw, 4 runs each) driven on a local cluster two ways, alternated: each measurement's margins as
the Call margins.measure hands over (computed by a worker), and the same Calls computed by the client after the
round's runs (as before: the workers wait meanwhile). Prints, for each (the best of `--repeat`), the wall time, the
runs' loops' own time (`engine_s`) and workers x wall / engine_s, the load average before and after, and whether both
gave the same margins (as JSON, bit for bit).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from quadcosim.benchmark import robustness as R  # noqa: E402
from quadcosim.benchmark import tuning as T  # noqa: E402
from quadcosim.sweeps.batch import Batches  # noqa: E402


class ClientBatches(Batches):
    """Batches whose Calls are computed by the client after the round's runs (the margins before they went to the
    workers)."""

    def _submit(self, calls: list[Any]) -> list[Any]:
        return list(calls)


def _import_control() -> None:
    import control  # noqa: F401


def _once(cls: type[Batches], subject: R.Subject, config: R.Config, workers: int, multiloop: bool) -> tuple[float, float, str]:
    """(wall time, engine_s, the margins as JSON) of one draw_margins on a fresh cluster (its start not counted)."""
    with cls(workers=workers, timeout=config.timeout) as b:
        b.run([R.loop(subject, config, name="nominal")])  # the workers' run processes up: not counted
        if b.client is not None:  # python-control imported by every worker once (a battery's first seconds): not counted
            b.client.run(_import_control)
        engine0 = b.engine_s
        t0 = time.perf_counter()
        got = R.drive(T.draw_margins(subject, config, multiloop), b)
        wall = time.perf_counter() - t0
        return wall, b.engine_s - engine0, json.dumps(got, sort_keys=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="AdaptiveUSDEController")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--draws", type=int, default=20, help="Monte Carlo draws (the battery's: 20)")
    ap.add_argument("--multiloop", action="store_true", help="with the multi-loop disk margin (the final measurement's)")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    load0 = os.getloadavg()
    subject, config = R.builtin(args.model, "native-fmi2"), R.Config(draws=args.draws)
    ways = {"on the workers": Batches, "on the client": ClientBatches}
    got: dict[str, list[tuple[float, float, str]]] = {k: [] for k in ways}
    for _ in range(args.repeat):
        for name, cls in ways.items():
            got[name].append(_once(cls, subject, config, args.workers, args.multiloop))
    print(f"{args.model}: draw_margins, {args.draws + 1} measurements of 4 runs, {args.workers} workers")
    print(f"  load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    for name, rows in got.items():
        wall, engine = min(r[0] for r in rows), min(r[1] for r in rows)
        print(f"  margins {name}: {wall:.2f} s (engine_s {engine:.2f} s): {args.workers * wall / engine:.2f}x the engine's")
    texts = {r[2] for rows in got.values() for r in rows}
    print(f"  the same margins every way: {len(texts) == 1}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
