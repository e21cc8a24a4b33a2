"""`quadcosim run SCENARIO.toml [--out DIR]`: one closed-loop run; time series, metrics and figures."""

from __future__ import annotations

import sys
from pathlib import Path

from ..cosim import scenario as S


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run one scenario file")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--out", help="results folder (default: results/<scenario name>)")
    p.add_argument("--fmu-dir", type=Path, help="folder of the built FMUs (default: build/fmus)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument(
        "--stream-only", action="store_true", help="do not keep the time series in memory (long runs; implies --no-plots)"
    )
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from ..cosim.runner import run

    sc = S.load(args.scenario, args.fmu_dir)
    out = Path(args.out) if args.out else Path("results") / sc.name
    summary = run(sc, out, plots=not (args.no_plots or args.stream_only), keep=not args.stream_only)
    tr = summary.metrics.get("tracking", {})
    lines = [
        f"{sc.name}: {sc.controller.model if sc.controller else ''}, {sc.algorithm}, {summary.result.rows} steps "
        f"in {summary.wall:.2f} s ({(summary.result.rows * sc.step) / max(summary.wall, 1e-9):.1f}x real time)"
    ]
    for w in ("2-40", "42-80"):
        if w in tr:
            lines.append(
                f"  RMSE {w} s [deg]: " + ", ".join(f"{ax} {tr[w][ax]['rmse_deg']:.3g}" for ax in ("roll", "pitch", "yaw"))
            )
    lines.append(
        f"  results in {out}/ (timeseries.csv, metrics.json{', figures' if not (args.no_plots or args.stream_only) else ''})"
    )
    print("\n".join(lines))
    if summary.result.error is not None:
        print(f"quadcosim run: simulation stopped: {summary.result.error}", file=sys.stderr)
        return 1
    return 0
