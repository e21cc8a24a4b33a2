"""How a battery's round is cut into tasks, measured alone: rounds of made-up runs (sleeps of known lengths, so that the
machine's load hardly matters) on a local Dask cluster, each dealt the way the batteries did before (four equal tasks
per worker thread, the runs dealt in turn) and as they do now (sweeps.batch.guided: tasks of decreasing size), in one
run (issue 28 item 2).

    python benchmarks/round_tails.py [--seed 1] [--rounds 12] [--workers 2]

Each round has 20, 40, 72 or 120 runs of 20 to 120 ms (a fifth of them 0.3 times as long: the runs a probe stops
early); the same rounds both ways. Prints each way's summed round wall times against the ideal (the runs' time over
the workers) and its share over it: what the round's tail and the tasks' dispatch cost.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from quadcosim.sweeps.batch import guided  # noqa: E402

BEFORE_TASKS_PER_THREAD = 4


def equal(n: int, threads: int) -> list[list[int]]:
    """The dealing of the batteries before guided: TASKS_PER_THREAD tasks per thread, the runs dealt in turn."""
    tasks = max(1, min(n, threads * BEFORE_TASKS_PER_THREAD))
    return [list(range(t, n, tasks)) for t in range(tasks)]


def work(durations: list[float]) -> int:
    """A task of made-up runs: each a sleep of its length."""
    for d in durations:
        time.sleep(d)
    return len(durations)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    from distributed import Client, LocalCluster, as_completed

    rng = random.Random(args.seed)
    ways = {"equal tasks (before)": equal, "guided (now)": guided}
    spent = dict.fromkeys(ways, 0.0)
    ideal = 0.0
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=":0") as cluster, Client(cluster) as c:
        for rnd in range(args.rounds):
            n = rng.choice([20, 40, 72, 120])
            runs = [rng.uniform(0.02, 0.12) * (0.3 if rng.random() < 0.2 else 1.0) for _ in range(n)]
            ideal += sum(runs) / args.workers
            for k, (name, deal) in enumerate(ways.items()):
                t0 = time.perf_counter()
                futures = [
                    c.submit(work, [runs[i] for i in g], key=f"tails-{rnd}-{k}-{t}") for t, g in enumerate(deal(n, args.workers))
                ]
                for f in as_completed(futures):
                    f.result()
                spent[name] += time.perf_counter() - t0
    print(f"{args.rounds} rounds on {args.workers} workers (seed {args.seed}): ideal {ideal:.2f} s")
    for name, s in spent.items():
        print(f"  {name}: {s:.2f} s, {100 * (s / ideal - 1):.1f} % over the ideal")
    return 0


if __name__ == "__main__":
    sys.exit(main())
