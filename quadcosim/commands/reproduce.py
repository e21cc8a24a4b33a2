"""`quadcosim reproduce [--out DIR] [--jobs N] [--fmu-dir DIR] [--sweeps DIR ...] [--full] [--robustness full|quick|off]`:
the paper's study and its report."""

from __future__ import annotations

from pathlib import Path

from fmu_src.control.controllers import CONTROLLERS

from ..errors import UsageError
from ..report.format import fmt

DEFAULT_OUT = Path("results") / "reproduce"


def add_parser(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="run every paper scenario in parallel and write the study report",
        description="Runs the study (scenarios/paper*.toml, the Jacobi and theta_min sets) in parallel, then "
        "writes DIR/report.md, DIR/report.html, DIR/tables.json, DIR/figures/*.png and "
        "DIR/runs/<scenario>/.",
    )
    from .build import FMU_DIR_DEFAULT, add_fmus_option
    from .options import add_figure_formats_option, add_out_option

    add_out_option(p, f"results folder (default: {DEFAULT_OUT})", type=Path, default=DEFAULT_OUT)
    add_figure_formats_option(p)
    p.add_argument("--jobs", type=int, help="worker processes (default: the cores this process may use)")
    p.add_argument("--fmu-dir", type=Path, help=f"folder of the built FMUs (default: {FMU_DIR_DEFAULT})")

    add_fmus_option(p)
    p.add_argument("--scenario-dir", type=Path, help="folder of the study's scenario files (default: scenarios/)")
    p.add_argument(
        "--sweeps",
        type=Path,
        nargs="+",
        metavar="DIR",
        help="sweep result folders to include (default: results/sweeps/*/ with a summary.md)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the runs already complete in DIR/runs (same scenario and FMU files) and run only the others",
    )
    p.add_argument(
        "--full",
        action="store_true",
        help="also tune the comparators' free gains (scenarios/sweeps/tune_*.toml), compare tuned and default "
        "controllers on 20 Monte Carlo draws, and run the sensitivity to the sampling (scenarios/sensitivity/); "
        "into DIR/full/, in the report (docs/reproduce.md gives its wall time)",
    )
    p.add_argument(
        "--robustness",
        choices=["full", "quick", "off"],
        default="full",
        help="the robustness section: the five controllers through the robustness battery at their defaults and at "
        "matched robustness, into DIR/robustness (full: 80 s runs, 20 draws, about 90 s on 2 idle cores; quick: 3 s "
        "runs, 2 draws; off: none); its batteries are cached (--cache)",
    )
    p.add_argument(
        "--run-figures",
        action="store_true",
        help="draw each run's own figures into DIR/runs/<scenario>/ too, as `quadcosim run` does (about 1 MB and "
        "2.5 s of CPU a run; the report's figures are drawn either way)",
    )
    p.add_argument("--cache", type=Path, help="folder of the cached batteries (default: results/battery_cache)")
    p.add_argument("--no-cache", action="store_true", help="run every battery of the robustness section again, cache none")
    from ..cosim.sink import STUDY_FORMAT
    from .run import add_engine_option, add_format_option

    add_format_option(p, STUDY_FORMAT)
    add_engine_option(p)
    p.set_defaults(handler=handle)


def summary_lines(t: dict, wall: float, out: Path) -> list[str]:
    """The console summary: where the report is, the ranking in the steady windows (worst-axis RMSE, the report's
    summary), the paper's whole-run sigma_e beside ours (which barely separates the methods), and early stops."""
    from ..study.findings import summary_ranking
    from ..study.reproduce import stop_span

    lines = [
        f"reproduce: {len(t['runs'])} runs, wall time {fmt(wall)} s; report in {out / 'report.md'} "
        f"(and report.html, tables.json, figures/)",
        "ranking in the steady windows, worst-axis RMSE [deg] (2-40 s / 42-80 s):",
    ]
    for k, row in enumerate(summary_ranking(t), 1):
        lines.append(f"  {k}. {row['label']:38s} {fmt(row['rmse_2-40'])} / {fmt(row['rmse_42-80'])}")
    lines.append("sigma_e over 0-80 s, ours [deg] (paper's printed value; the initial transient dominates it):")
    for row in t["comparison"]:
        ours, paper = row.get("sigma_e_deg") or {}, row.get("paper") or {}
        cells = "  ".join(
            f"{a} {ours.get(a, float('nan')):.4g} ({paper.get(a, float('nan')):.4g})" for a in ("roll", "pitch", "yaw")
        )
        lines.append(f"  {row['label']:38s} {cells}")
    stopped = [
        f"{n} ({stop_span(r['stop_time_s'], r.get('step_s'))})"
        for n, r in t["runs"].items()
        if not r.get("completed") and "crash" not in r
    ]
    if stopped:
        lines.append("stopped early (reported): " + ", ".join(stopped))
    rob = t.get("robustness") or {}
    if rob.get("run"):
        from ..benchmark.matched_report import ranked_tuned

        lines.append(
            f"at matched robustness ({rob['battery']} battery), worst steady RMSE over the draws at the tuned gain [deg]:"
        )
        for k, (model, gain, value, worst) in enumerate(ranked_tuned(rob["matched"]), 1):
            lines.append(f"  {k}. {CONTROLLERS[model].label:38s} {fmt(worst)} ({gain} = {fmt(value)})")
        lines += [f"  {c}" for c in rob["conclusions"]]
    return lines


def handle(args) -> int:
    from ..benchmark.compare import CACHE_DEFAULT
    from ..study.reproduce import run_study
    from .options import apply_figure_formats

    apply_figure_formats(args)

    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: must be at least 1")
    if args.fmu_dir is not None and not args.fmu_dir.is_dir():
        raise UsageError(
            f"--fmu-dir {args.fmu_dir}: not a folder; build the FMUs first: python build_fmu.py --out {args.fmu_dir}"
        )
    if args.fmus is not None and args.fmu_dir is None:  # the study's scenarios load their models from this folder
        from ..cosim.scenario import fmu_dir_default

        args.fmu_dir = fmu_dir_default(args.fmus)
    if args.scenario_dir is not None and not args.scenario_dir.is_dir():
        raise UsageError(f"--scenario-dir {args.scenario_dir}: not a folder")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out}: exists and is not a folder")
    full_wall = None
    if args.full:  # before the study: its report reads DIR/full/full.json
        from ..study.full import run_full
        from ..study.reproduce import scenario_dir_default

        full = run_full(args.out, args.scenario_dir or scenario_dir_default(), args.fmu_dir, args.jobs)
        full_wall = full["full_wall_time_s"]["total"]
    res = run_study(
        args.out,
        jobs=args.jobs,
        fmu_dir=args.fmu_dir,
        scenario_dir=args.scenario_dir,
        sweeps=args.sweeps,
        resume=args.resume,
        timeseries=args.timeseries,
        engine=args.engine,
        robustness=None if args.robustness == "off" else args.robustness,
        cache_dir=None if args.no_cache else (args.cache or CACHE_DEFAULT),
        run_figures=args.run_figures,
    )
    print("\n".join(summary_lines(res.tables, res.wall, args.out)))
    lines = []
    if full_wall is not None:
        lines.append(
            f"--full: tuning, Monte Carlo comparison and sensitivity runs, wall time {fmt(full_wall)} s (in {args.out / 'full'})"
        )
    print("\n".join(lines))
    if res.crashed:
        print(f"quadcosim reproduce: run(s) crashed: {', '.join(res.crashed)}; see the report", flush=True)
        return 1
    return 0
