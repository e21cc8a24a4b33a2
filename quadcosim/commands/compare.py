"""`quadcosim compare MyController.fmu [--quick] [--out DIR]`: a controller FMU through the robustness battery beside
the five built-in controllers, ranked, with a report (docs/benchmark.md)."""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

from ..errors import UsageError
from .options import add_figure_formats_option, apply_figure_formats
from .sweep import _check_scheduler

TIMEOUTS = "900 s, 60 s with --quick"  # benchmark.robustness.Config().timeout and QUICK.timeout


def add_parser(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="a controller FMU through the robustness battery beside the built-in controllers",
        description="Run a controller FMU (FMI 2.0 or 3.0 Co-Simulation, the controllers' interface: docs/benchmark.md) "
        "through the robustness battery beside the built-in controllers, rank them, and write DIR/report.md, "
        "report.html, compare.json and figures/. Needs Dask (pip install 'quadcosim[dist]') unless --workers 0.",
        epilog="examples:\n"
        "  quadcosim compare build/examples/MyController.fmu --quick\n"
        "  quadcosim compare Exported.fmu --map roll=phi,pitch=theta,yaw=psi --quick\n"
        "  quadcosim compare Exported.fmu --map names.toml --against USDEController ESOController",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("fmu", type=Path, help="the controller FMU (FMI 2.0 or 3.0 Co-Simulation, the controllers' interface)")
    p.add_argument("--quick", action="store_true", help="the reduced battery: 3 s runs, 2 draws, coarse grids (a first look)")
    p.add_argument("-o", "--out", type=Path, help="results folder (default: results/compare_<model>)")
    p.add_argument(
        "--fmus",
        default="native-fmi2",
        choices=["python", "native-fmi2", "native-fmi3"],
        help="the built-in controllers and the loop's FMUs: python (build/fmus), native-fmi2 or native-fmi3 "
        "(build/fmus-native/fmi2 or fmi3; a model without a native FMU yet runs its Python one) (default: native-fmi2)",
    )
    p.add_argument("--against", nargs="+", metavar="MODEL", help="the built-in controllers to compare with (default: all five)")
    p.add_argument(
        "--map",
        metavar="NAME=VAR,...|FILE",
        help="the FMU's own names of the interface's variables, e.g. roll=phi,pitch=theta,yaw=psi,tau_x=Mx (or a TOML "
        'file of name = "VAR" lines, or a [map] table); units are checked on the mapped variables',
    )
    p.add_argument("--cache", type=Path, help="folder of the cached batteries of the built-ins (default: results/battery_cache)")
    p.add_argument("--no-cache", action="store_true", help="run every battery again, and cache none")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local Dask cluster: worker processes (default: one per core; 0: in this process, without Dask)",
    )
    p.add_argument("--scheduler", help="connect to this Dask scheduler (e.g. tcp://host:8786) instead")
    add_figure_formats_option(p)
    p.add_argument(
        "--timeout",
        type=float,
        metavar="S",
        help=f"wall time of one run before it is stopped and counts as stalled (default: {TIMEOUTS})",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    p.add_argument(
        "--loop",
        default="ideal",
        choices=["ideal", "realistic"],
        help="the paper's ideal loop or the realistic loop (rotors, IMU, estimator: docs/realistic.md)",
    )
    p.set_defaults(handler=handle)


def parse_map(text: str | None) -> dict[str, str]:
    """--map: `NAME=VAR,NAME=VAR` or a TOML file (NAME = "VAR" lines, or a [map] table); UsageError naming the item."""
    if not text:
        return {}
    path = Path(text)
    if path.suffix == ".toml" or ("=" not in text and path.exists()):
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise UsageError(f"--map {text}: cannot be read as a TOML file ({exc})") from None
        table = data["map"] if isinstance(data.get("map"), dict) else data
        if not all(isinstance(v, str) for v in table.values()):
            raise UsageError(f'--map {text}: expected lines NAME = "VAR" (or a [map] table of them)')
        return {str(k): v for k, v in table.items()}
    out: dict[str, str] = {}
    for item in text.split(","):
        ours, sep, theirs = (s.strip() for s in item.partition("="))
        if not sep or not ours or not theirs:
            raise UsageError(f"--map {text}: {item.strip()!r} is not NAME=VAR (e.g. roll=phi)")
        out[ours] = theirs
    return out


def handle(args) -> int:
    from ..benchmark.compare import CACHE_DEFAULT, compare
    from ..benchmark.compare_report import RANKING_HEADER, console_table, ranking_rows, ranking_sentence
    from ..benchmark.interface import check_interface

    apply_figure_formats(args)

    t0 = time.perf_counter()
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers {args.workers}: must be 0 (in this process) or more")
    if args.timeout is not None and not args.timeout > 0:
        raise UsageError(f"--timeout {args.timeout:g}: must be > 0 s")
    if args.scheduler:
        _check_scheduler(args.scheduler)
    mapping = parse_map(args.map)
    iface = check_interface(args.fmu, mapping)
    out = args.out or Path("results") / f"compare_{iface.model}"
    cache = None if args.no_cache else (args.cache or CACHE_DEFAULT)
    result = compare(
        args.fmu,
        out,
        quick=args.quick,
        kind=args.fmus,
        workers=args.workers,
        scheduler=args.scheduler,
        cache_dir=cache,
        timeout=args.timeout,
        against=args.against,
        progress=False if args.no_progress else None,
        mapping=mapping,
        loop=args.loop,
    )
    mine = next(r for r in result.results if not r["builtin"])
    print(f"{mine['label']}: rank {mine['rank']} of {len(result.results)}; report in {out}/report.md and report.html")
    for line in console_table(RANKING_HEADER, ranking_rows(result.results, bold=False)):
        print(f"  {line}")
    print(f"  {ranking_sentence(result.results)}")
    print(f"  ({time.perf_counter() - t0:.0f} s of wall time)")
    return 0
