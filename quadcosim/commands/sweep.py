"""`quadcosim sweep SWEEP.toml`: a parameter sweep or Monte Carlo study on Dask, recorded run by run, summarised."""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path

from ..errors import Interrupted, UsageError, shown
from .build import FMU_DIR_DEFAULT, add_fmus_option
from .options import add_out_option


def add_parser(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a sweep file (grid and/or Monte Carlo) on a local or remote Dask cluster",
        description="Run every run of a sweep file on Dask, append each finished run to DIR/runs.csv, "
        "then write DIR/summary.md, summary.json and figures.",
    )
    p.add_argument("sweep", help="sweep TOML file (see docs/sweeps.md), or the name of one of the project's (monte_carlo, ...)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="connect to this Dask scheduler (e.g. tcp://host:8786) instead of starting a local cluster",
    )
    p.add_argument("--workers", type=int, metavar="N", help="local cluster: worker processes (default: one per core)")
    add_out_option(p, "results folder (default: results/sweeps/<sweep name>)", metavar="DIR")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep recorded in DIR: skip the runs already there whose row matches its runs/<id>.json (any "
        "other is named and run again)",
    )
    p.add_argument("--retry-errors", action="store_true", help="with --resume: run again the runs recorded as errors too")
    p.add_argument(
        "--full-metrics",
        action="store_true",
        help="every run computes the full metrics into its runs/<id>.json (by default a sweep whose recorded metrics "
        "are all tracking errors and torque totals computes only those, the same numbers faster)",
    )
    p.add_argument(
        "--fmu-dir",
        type=Path,
        metavar="DIR",
        help=f"folder of the built FMUs (default: {FMU_DIR_DEFAULT}); on a cluster, a path every worker can read",
    )
    p.add_argument(
        "--upload-fmus",
        action="store_true",
        help="send the .fmu files to every worker's local directory (for workers without a shared filesystem)",
    )
    add_fmus_option(p)
    from .run import add_engine_option

    add_engine_option(p)
    p.add_argument("--dry-run", action="store_true", help="validate the file and list the runs; run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=handle)


# A dry run lists every run up to this many, else the count and the first ones (built lazily).
DRY_RUN_LIST = 1000


def _check_scheduler(url: str) -> None:
    """A Dask scheduler address: SCHEME://HOST:PORT with a scheme Dask knows."""
    from urllib.parse import urlsplit

    schemes = ("tcp", "tls", "ucx", "ws", "wss", "inproc")
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as exc:
        raise UsageError(f"--scheduler {shown(url)}: not an address ({exc}); expected e.g. tcp://host:8786") from None
    if (
        any(ord(ch) < 33 for ch in url)
        or parts.scheme not in schemes
        or not parts.hostname
        or (port is None and parts.scheme != "inproc")
    ):
        raise UsageError(
            f"--scheduler {shown(url)}: expected SCHEME://HOST:PORT with SCHEME one of {', '.join(schemes)} (e.g. tcp://host:8786)"
        )


def handle(args) -> int:
    from ..sweeps import parse as SW

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be at least 1")
    cores = os.cpu_count() or 1
    if args.workers is not None and args.workers > 4 * cores:
        raise UsageError(f"--workers {args.workers}: at most 4 x the {cores} cores of this machine = {4 * cores}")
    if args.scheduler is not None:
        _check_scheduler(args.scheduler)
    if args.retry_errors and not args.resume:
        raise UsageError("--retry-errors goes with --resume (it runs again the errors of a recorded sweep)")
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers sizes the local cluster only; with --scheduler the cluster's own workers run the sweep")
    from ..cosim.scenario import find_scenario

    sweep = SW.load(find_scenario(args.sweep, "scenarios/sweeps"), args.fmu_dir, args.fmus)
    if args.engine:
        sweep = dataclasses.replace(sweep, base=sweep.base.with_settings(engine=args.engine), _plan=None)
    if args.dry_run:
        return _dry_run(sweep)
    from ..sweeps.run import run_sweep

    out = Path(args.out) if args.out else Path("results") / "sweeps" / sweep.name
    try:
        res = run_sweep(
            sweep,
            out,
            scheduler=args.scheduler,
            workers=args.workers,
            resume=args.resume,
            upload=args.upload_fmus,
            progress=False if args.no_progress else None,
            echo=lambda s: print(s, file=sys.stderr, flush=True),
            retry_errors=args.retry_errors,
            full_metrics=args.full_metrics,
        )
    except Interrupted as exc:
        again = " ".join(["quadcosim sweep", args.sweep, *(["--out", str(args.out)] if args.out else []), "--resume"])
        raise Interrupted(f"{exc}; `{again}` runs the rest") from None
    c = res.counts
    print(
        f"{sweep.name}: ran {res.ran} run(s) in {res.wall:.1f} s; recorded {sum(c.values())} of {res.planned}: "
        f"{c.get('ok', 0)} completed, {c.get('failed', 0)} stopped, {c.get('error', 0)} could not run"
    )
    print(f"  results in {out}/ (runs.csv, runs/, summary.md, summary.json, figures)")
    return 0 if res.complete else 1


def _dry_run(sweep) -> int:
    """--dry-run: the runs listed (every one up to DRY_RUN_LIST, else the count and the first ones, built lazily)."""
    import itertools
    import math

    from ..sweeps.plan import iter_plan

    n = len(sweep.controllers) * math.prod(len(v) for v in sweep.grid.values()) * (sweep.draws or 1)
    varied = ", ".join(sweep.varied) or "nothing"
    shown = n if n <= DRY_RUN_LIST else DRY_RUN_LIST
    more = "" if n <= DRY_RUN_LIST else f"; the first {DRY_RUN_LIST} listed"
    lines = [f"{sweep.name}: {n} runs ({', '.join(sweep.controllers)}); varied: {varied}{more}"]
    plan = list(itertools.islice(iter_plan(sweep), shown)) if n > DRY_RUN_LIST else sweep.plan()
    for r in plan:
        vals = ", ".join(f"{k}={v:.6g}" for k, v in r.values.items())
        draw = f"  draw {r.draw}" if r.draw is not None else ""
        lines.append(f"  {r.id}  {r.controller}{draw}" + (f"  {vals}" if vals else ""))
    try:
        print("\n".join(lines), flush=True)
    except BrokenPipeError:  # `... --dry-run | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
