"""`quadcosim robustness [--quick] [-o DIR]`: the five built-in controllers through the robustness battery at their
defaults and at matched robustness, with a report (docs/benchmark.md)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..errors import UsageError
from .options import add_figure_formats_option, apply_figure_formats
from .sweep import _check_scheduler

FLIGHT_DEFAULT_BOUNDS = {"min_delay_ms": 2.0, "min_gain_db": 6.0, "min_phase_deg": 45.0, "min_disk": 0.67}


class _Bounds:
    """The flight constraint's default bounds for the help text, without importing the benchmark at start-up."""

    def __getattr__(self, name: str) -> float:
        return FLIGHT_DEFAULT_BOUNDS[name]


FLIGHT_DEFAULT = _Bounds()
DEFAULT_OUT = Path("results") / "robustness"


def _add_loop_option(p) -> None:
    p.add_argument(
        "--loop",
        default="ideal",
        choices=["ideal", "realistic", "both"],
        help="the paper's ideal loop, the realistic loop (rotors, IMU, estimator: docs/realistic.md; at the grid only, "
        "no continuous tuning), or both side by side",
    )


def add_parser(sub) -> None:
    p = sub.add_parser(
        "robustness",
        help="the five controllers' robustness at their defaults and at matched robustness",
        description="Run the five built-in controllers through the robustness battery (delay, gain and torque margins, "
        "noise, Monte Carlo draws, transient) at their defaults, tune each one's free gain under one constraint "
        "(matched robustness), and write DIR/report.md, report.html, robustness.json and figures/ (docs/benchmark.md). "
        "Needs Dask (pip install 'quadcosim[dist]') unless --workers 0.",
        epilog="examples:\n  quadcosim robustness --quick          # a first look, a few minutes\n"
        "  quadcosim robustness -o results/rob    # the full battery",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--quick", action="store_true", help="the reduced battery: 3 s runs, 2 draws, coarse grids (a first look)")
    p.add_argument("-o", "--out", type=Path, default=DEFAULT_OUT, help=f"results folder (default: {DEFAULT_OUT})")
    p.add_argument(
        "--fmus",
        default="native-fmi2",
        choices=["python", "native-fmi2", "native-fmi3"],
        help="the controllers and the loop's FMUs (a model without a native FMU yet runs its Python one; default: native-fmi2)",
    )
    p.add_argument("--fmu-dir", type=Path, help="a folder holding every FMU of the loops instead (default: that of --fmus)")
    _add_loop_option(p)
    p.add_argument("--cache", type=Path, help="folder of the cached batteries (default: results/battery_cache)")
    p.add_argument("--no-cache", action="store_true", help="run every battery again, and cache none")
    p.add_argument(
        "--constraint",
        default="flight",
        choices=["flight", "delay-samples", "grid"],
        help="the constraint of the comparison at matched robustness in robustness.json (default flight: delay, gain, "
        "phase and disk margins on every draw; delay-samples: today's, tuned continuously; both are tuned and ranked "
        "side by side beside the grid's; grid: the grid comparison alone, no continuous tuning)",
    )
    for flag, field, unit in (
        ("--min-delay-ms", "min_delay_ms", "ms"),
        ("--min-gain-db", "min_gain_db", "dB"),
        ("--min-phase-deg", "min_phase_deg", "deg"),
        ("--min-disk", "min_disk", ""),
    ):
        default = getattr(FLIGHT_DEFAULT, field)
        p.add_argument(flag, type=float, default=default, help=f"the flight constraint's bound (default {default:g} {unit})")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local Dask cluster: worker processes (default: one per core; 0: in this process, without Dask)",
    )
    p.add_argument("--scheduler", help="connect to this Dask scheduler (e.g. tcp://host:8786) instead")
    p.add_argument(
        "--timeout",
        type=float,
        metavar="S",
        help="wall time of one run before it is stopped and counts as stalled (default: 900 s, 60 s with --quick)",
    )
    _add_rates_option(p)
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    add_figure_formats_option(p)
    p.set_defaults(handler=handle)


def _add_rates_option(p) -> None:
    """--controller-rates: the rate dimension (benchmark/rates.py)."""
    p.add_argument(
        "--controller-rates",
        metavar="HZ,...",
        help="run the battery, the grid and the tunings again with the controller at each of these rates (Hz, e.g. "
        "1000,500,250) while the plant, sensor and actuator keep 1 kHz, and rank side by side (default: 1 kHz only)",
    )


def handle(args) -> int:
    from ..benchmark.compare import CACHE_DEFAULT
    from ..study.robustness_study import conclusions, run

    apply_figure_formats(args)

    t0 = time.perf_counter()
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers {args.workers}: must be 0 (in this process) or more")
    if args.timeout is not None and not args.timeout > 0:
        raise UsageError(f"--timeout {args.timeout:g}: must be > 0 s")
    if args.scheduler:
        _check_scheduler(args.scheduler)
    cache = None if args.no_cache else (args.cache or CACHE_DEFAULT)
    if args.fmu_dir is not None and not args.fmu_dir.is_dir():
        raise UsageError(f"--fmu-dir {args.fmu_dir}: not a folder")
    rates = ()
    if args.controller_rates is not None:
        from ..benchmark.compare import battery_config
        from ..benchmark.rates import parse_rates

        rates = parse_rates(args.controller_rates, battery_config(args.quick, args.timeout))
    res = run(
        args.out,
        quick=args.quick,
        kind=args.fmus,
        fmu_dir=args.fmu_dir,
        workers=args.workers,
        scheduler=args.scheduler,
        cache_dir=cache,
        constraint=None if args.constraint == "grid" else args.constraint,
        flight=_flight(args),
        timeout=args.timeout,
        progress=False if args.no_progress else None,
        loop=args.loop,
        rates=rates,
    )
    print(f"report in {args.out}/report.md and report.html ({time.perf_counter() - t0:.0f} s of wall time)")
    for line in conclusions(res.batteries, res.matched, "realistic" if args.loop == "realistic" else "ideal"):
        print(f"  {line}")
    if res.tuned:
        from ..benchmark.tuning_report import rankings

        for r in rankings(res.matched, res.tuned)["rankings"]:
            print(f"  {r['name']}: {r['order']}")
    for r in res.rates.get("rankings", []):
        print(f"  {r['title']}: " + "; ".join(f"{hz} Hz: {at['order']}" for hz, at in r["by_rate"].items()))
    return 0


def _flight(args):
    """The flight constraint with the command line's bounds (each > 0)."""
    from ..benchmark.tuning import Constraint

    bounds = {f: getattr(args, f) for f in FLIGHT_DEFAULT_BOUNDS}
    for f, v in bounds.items():
        if not v > 0:
            raise UsageError(f"--{f.replace('_', '-')} {v:g}: must be > 0")
    return Constraint("flight", **bounds)
