"""Where a battery run's time goes beyond the compiled engine's, and the ratio, measured in one run (issue 28 item 2).

    python benchmarks/battery_split.py [--repeat 5] [--model AdaptiveUSDEController] [--workers 1] [--stop 80]

On the sample of the battery's runs that `quadcosim bench` times (benchmark/speed.py: nominal, delays on both sides,
heavier and lighter plants, a torque limit, noise, a Monte Carlo draw, an excited run) and the margins' unexcited
reference run, interleaved round by round in this process (medians of the rounds, summed over the sample):

- engine: the compiled engine's run alone (the master's run, nothing kept), the figure the others are against;
- record: what the lean run's loop with its record of the metrics' columns takes beyond the engine's;
- metrics: the lean metrics but the spectra (cosim.metrics_lean.compute less its spectra);
- spectra: the excited runs' spectra, with the process's memoised bases (cosim.spectra.BASES) and, beside them, with
  the basis built for every chunk as before the memo (not part of the sum);
- pickle / json: the scenario sent to the run process and the result sent back (encoded and decoded);
- process: what the run through the worker's long-lived run process (sweeps.run.run_task) costs beyond all of these
  (the pipe, the switch of process, the master built there);
- dispatch: a round of every run of the sample, `--repeat` times, through Dask as the battery sends it (sweeps.batch,
  `--workers` local workers): the round's wall time times the workers less the runs' own wall times, per run.

Prints each per run and as a fraction of the engine's time, the load average before and after, and the ratio of a
battery run's whole cost (run process and dispatch) to the engine's.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import sys
import time
from pathlib import Path

# A Dask worker runs with one BLAS thread (distributed's nanny sets these), and so do its run processes: the same here.
for _name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from quadcosim.benchmark import margins as MG  # noqa: E402
from quadcosim.benchmark import robustness as R  # noqa: E402
from quadcosim.benchmark import speed  # noqa: E402
from quadcosim.cosim import metrics_lean as ML  # noqa: E402
from quadcosim.cosim import spectra as SP  # noqa: E402
from quadcosim.sweeps.batch import Batches  # noqa: E402
from quadcosim.sweeps.child import run_one  # noqa: E402
from quadcosim.sweeps.isolation import close_run_processes  # noqa: E402
from quadcosim.sweeps.plan import run_id  # noqa: E402
from quadcosim.sweeps.run import resolved, run_task  # noqa: E402

PHASES = ("record", "metrics", "spectra", "pickle", "json", "process")


def _spectra(sc, res, names, memo: bool) -> float:
    """Seconds of the spectra of the lean record `res` (0 for a run without), memoised bases or built per chunk."""
    excitation = SP.excitation_of(sc)
    sm = ML.signal_map(sc, names)
    if excitation is None or sm.applied is None:
        return 0.0
    kept = SP.BASES
    SP.BASES = kept if memo else SP.BasisCache(limit=0)  # limit 0: every basis built, none stored
    try:
        t0 = time.perf_counter()
        acc = SP.SpectrumAccumulator(*excitation, sm.tau, sm.applied, sc.step, sc.start, ML.windows_for(sc.start, sc.stop))
        for k0 in range(0, len(res.time), ML.CHUNK):
            acc.update(res.time[k0 : k0 + ML.CHUNK], res.data[k0 : k0 + ML.CHUNK])
        acc.result()
        return time.perf_counter() - t0
    finally:
        SP.BASES = kept


def _one(sc, rid: str) -> dict[str, float]:
    """Every phase of one run, timed here (the run process does the same work)."""
    out: dict[str, float] = {}
    t0 = time.perf_counter()
    sc.master().run(sink=None, keep=False)
    out["engine"] = time.perf_counter() - t0
    names = ML.columns(sc)
    t0 = time.perf_counter()
    res = sc.master().run(sink=None, keep=True, record=names)
    out["record"] = time.perf_counter() - t0 - out["engine"]
    t0 = time.perf_counter()
    ML.compute(res.time, res.data, ML.signal_map(sc, names), sc)
    lean = time.perf_counter() - t0
    out["spectra"] = _spectra(sc, res, names, memo=True)
    out["spectra_per_chunk"] = _spectra(sc, res, names, memo=False)
    out["metrics"] = max(0.0, lean - out["spectra"])
    t0 = time.perf_counter()
    pickle.loads(pickle.dumps((sc, None, True)))
    out["pickle"] = time.perf_counter() - t0
    result = run_one(sc, None, True)
    t0 = time.perf_counter()
    json.loads(json.dumps(result, allow_nan=True).encode("utf-8"))
    out["json"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_task(rid, sc, None, None, True)
    out["run_task"] = time.perf_counter() - t0
    out["process"] = out["run_task"] - out["engine"] - sum(out[k] for k in PHASES[:-1])
    return out


def _dispatch(scs: list, repeat: int, workers: int) -> tuple[float, int]:
    """(seconds of dispatch per run, runs): rounds of the sample through Dask as the battery sends them."""
    with Batches(workers=workers, timeout=600.0) as b:
        b.run(scs)  # the workers' run processes started and their libraries loaded: not counted
        wall = run_s = 0.0
        for _ in range(repeat):
            before = b.run_s
            t0 = time.perf_counter()
            b.run(scs * 2)
            wall += time.perf_counter() - t0
            run_s += b.run_s - before
    n = repeat * 2 * len(scs)
    return max(0.0, (wall * workers - run_s) / n), n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds (medians)")
    ap.add_argument("--model", default="AdaptiveUSDEController")
    ap.add_argument("--kind", default="native-fmi2")
    ap.add_argument("--workers", type=int, default=1, help="local Dask workers of the dispatch measurement")
    ap.add_argument("--stop", type=float, default=80.0, help="the runs' length [s] (the battery's: 80)")
    args = ap.parse_args()
    load0 = os.getloadavg()
    subject = R.builtin(args.model, args.kind)
    config = R.Config(stop=args.stop)
    scs = [resolved(sc) for sc in [*speed.probes(subject, config), MG.excited_loop(subject, config, None)]]
    ids = [run_id(sc) for sc in scs]
    rounds: list[list[dict[str, float]]] = [[] for _ in scs]
    try:
        for n, sc in enumerate(scs):  # the first of each: the process's FMUs loaded and its bases stored
            _one(sc, ids[n])
        for _ in range(args.repeat):
            for n, sc in enumerate(scs):
                rounds[n].append(_one(sc, ids[n]))
    finally:
        close_run_processes()
    dispatch, runs = _dispatch(scs, max(1, args.repeat // 2), args.workers)
    _report(args, scs, rounds, dispatch, runs, load0)
    return 0


def _report(args, scs: list, rounds: list, dispatch: float, runs: int, load0: tuple) -> None:
    """The split, per run and against the engine's time, and the ratio."""
    keys = ("engine", *PHASES, "spectra_per_chunk", "run_task")
    med = {k: sum(float(np.median([r[k] for r in rs])) for rs in rounds) / len(scs) for k in keys}
    engine = med["engine"]
    print(f"{args.model}, {len(scs)} battery runs of {args.stop:g} s, {args.repeat} interleaved rounds (medians)")
    print(f"  load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    print(f"  compiled engine alone: {1e3 * engine:.1f} ms a run")
    for k in PHASES:
        print(f"  {k:8s} {1e3 * med[k]:7.1f} ms  {med[k] / engine:6.3f} of the engine's")
    share = dispatch / engine
    print(f"  dispatch {1e3 * dispatch:7.1f} ms  {share:6.3f} of the engine's ({runs} runs, {args.workers} worker(s))")
    excited = [n for n, sc in enumerate(scs) if SP.excitation_of(sc) is not None]
    if excited:
        mem = sum(float(np.median([r["spectra"] for r in rounds[n]])) for n in excited) / len(excited)
        per = sum(float(np.median([r["spectra_per_chunk"] for r in rounds[n]])) for n in excited) / len(excited)
        print(f"  spectra of an excited run: {1e3 * mem:.1f} ms memoised, {1e3 * per:.1f} ms with the basis built per chunk")
    whole = med["run_task"] + dispatch
    alone = med["run_task"] / engine
    print(f"  a battery run (run process + dispatch) / the engine's: {whole / engine:.3f}x (run process alone {alone:.3f}x)")


if __name__ == "__main__":
    sys.exit(main())
