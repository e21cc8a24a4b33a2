"""`quadcosim bench [SCENARIO] [--json] [--stop SECONDS] [--repeat N]`: the speed benchmark (quadcosim.bench)."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from ..cosim import scenario as S
from ..errors import UsageError
from .build import add_fmus_option


def add_parser(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="speed benchmark: our master, the compiled engine, a naive FMPy loop, the Python and native floors, libcosim",
    )
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: scenarios/paper.toml)")
    p.add_argument("--fmu-dir", type=Path, help="folder of the built FMUs (default: build/fmus)")
    add_fmus_option(p)
    p.add_argument("--stop", type=float, help="simulate only up to this time (s), for a quick look")
    p.add_argument("--repeat", type=int, default=3, help="interleaved rounds; medians are reported (default 3)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--no-libcosim", action="store_true", help="leave OSP libcosim out")
    p.add_argument("--no-process", action="store_true", help="leave out the whole-process `quadcosim run` measurement")
    p.add_argument(
        "--memory",
        action="store_true",
        help="also the peak RSS of `quadcosim run --stream-only` for 80 s, 400 s, 1200 s and 3600 s runs (slow)",
    )
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from ..bench import bench as B
    from ..bench import sampler
    from ..bench.report import report

    if args.repeat < 1:
        raise UsageError(f"--repeat {args.repeat}: must be >= 1")
    path = Path(args.scenario) if args.scenario else sampler.PAPER
    sc = S.load(path, args.fmu_dir, args.fmus)
    plant = sc.role("plant")
    fmu_dir = args.fmu_dir or (plant.fmu.parent if plant is not None else None)
    with tempfile.TemporaryDirectory(prefix="qc_bench_sc_") as tmp:
        process_path = path
        if args.stop is not None:
            if not sc.start < args.stop:
                raise UsageError(f"--stop {args.stop}: must be after the start time {sc.start}")
            sc = sc.with_settings(stop=args.stop)
            process_path = Path(tmp) / path.name
            process_path.write_text(sampler.with_stop(path.read_text(encoding="utf-8"), args.stop), encoding="utf-8")
        result = B.benchmark(
            sc,
            repeat=args.repeat,
            libcosim=not args.no_libcosim,
            process=not args.no_process,
            scenario_path=process_path,
            fmu_dir=fmu_dir,
        )
        if args.memory:
            result["stream_only_memory"] = sampler.memory_growth(path, fmu_dir=fmu_dir)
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
