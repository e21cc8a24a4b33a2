"""`quadcosim bench [SCENARIO] [--json] [--set NAME=VALUE] [--stop SECONDS] [--repeat N] [-o FILE]`: the speed benchmark
(quadcosim.bench)."""

from __future__ import annotations

import json
from pathlib import Path

from ..cosim import scenario as S
from ..errors import UsageError
from ..fmus.catalog import PYTHON_KIND
from .build import add_fmus_option
from .options import add_out_option, add_override_options, apply_overrides, override_argv


def add_parser(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="speed benchmark: our master, the compiled engine, a naive FMPy loop, the Python and native floors, libcosim",
    )
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: scenarios/paper.toml)")
    p.add_argument("--fmu-dir", type=Path, help="folder of the FMUs of the Python engines (default: build/fmus)")
    add_fmus_option(p)
    add_override_options(p)
    p.add_argument("--repeat", type=int, default=3, help="interleaved rounds; medians are reported (default 3)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    add_out_option(p, "also write the results as JSON into this file", type=Path)
    p.add_argument("--no-libcosim", action="store_true", help="leave OSP libcosim out")
    p.add_argument("--no-process", action="store_true", help="leave out the whole-process `quadcosim run` measurement")
    p.add_argument("--build", action="store_true", help="also time python build_fmu.py --no-cross, fresh and unchanged")
    p.add_argument("--reproduce", action="store_true", help="also time quadcosim reproduce and measure its folder")
    p.add_argument("--robustness", action="store_true", help="also time quadcosim robustness --no-cache (about a minute)")
    p.add_argument("--targets", action="store_true", help="all three: every target of docs/performance.md measured")
    p.add_argument(
        "--memory",
        action="store_true",
        help="also the peak RSS of `quadcosim run --stream-only` for 80 s, 400 s, 1200 s and 3600 s runs (slow)",
    )
    p.set_defaults(handler=handle)


def _commands(args) -> tuple[bool, bool, bool] | None:
    """Which whole commands to time (build, reproduce, robustness), None for none."""
    asked = (args.build or args.targets, args.reproduce or args.targets, args.robustness or args.targets)
    return asked if any(asked) else None


def handle(args) -> int:
    from ..cosim.results import atomic_write_json
    from ..perf import bench as B
    from ..perf import sampler
    from ..perf.report import report

    if args.repeat < 1:
        raise UsageError(f"--repeat {args.repeat}: must be >= 1")
    if args.out is not None and (args.out.is_dir() or args.out.suffix != ".json"):
        raise UsageError(f"--out {args.out}: a file name ending in .json")
    path = Path(args.scenario) if args.scenario else sampler.PAPER
    # The Python engines' FMUs: the bench compares them with the native ones (always build/fmus-native/fmi2).
    sc = apply_overrides(S.load(path, args.fmu_dir, args.fmus or PYTHON_KIND), args)
    plant = sc.role("plant")
    fmu_dir = args.fmu_dir or (plant.fmu.parent if plant is not None else None)
    result = B.benchmark(
        sc,
        repeat=args.repeat,
        libcosim=not args.no_libcosim,
        process=not args.no_process,
        scenario_path=path,
        fmu_dir=fmu_dir,
        process_args=override_argv(args),
        commands=_commands(args),
    )
    if "compiled" in result.get("wall_s", {}):  # a sample of the battery's runs against the compiled engine's (perf/battery.py)
        from ..benchmark.speed import battery_row

        result["battery"] = battery_row(args.repeat)
        result["battery_vs_compiled"] = result["battery"]["ratio"]
    if args.memory:
        result["stream_only_memory"] = sampler.memory_growth(path, fmu_dir=fmu_dir)
    if args.out is not None:
        atomic_write_json(args.out, result)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(report(result))
        for m in result.get("stream_only_memory", []):
            print(
                f"  quadcosim run --stream-only, {m['stop_s']:g} s ({m['steps']} steps): {m['wall_s']:.1f} s, "
                f"peak memory {m['peak_mb']:.0f} MB (Pss of the run and its helpers; largest VmHWM {m['peak_main_mb']:.0f} MB)"
            )
    return 0
