"""`quadcosim robustness`: the study's robustness section on its own: the battery of the five built-in controllers at
their defaults (cached as for `compare`), the comparison at matched robustness (study.matched), and a report that
says which conclusions of the ideal loop hold at matched robustness (robustness.json, report.md, report.html,
figures/)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmu_src.control.controllers import CONTROLLERS, PAPER_METHOD

from ..cosim.results import check_out_dir
from ..sweeps.batch import Batches
from . import matched as MT
from . import robustness as R
from .compare import CACHE_DEFAULT, RULE, Cache, rank_key, write_set
from .format import fmt


@dataclass
class RobustnessStudy:
    out: Path
    batteries: list[dict[str, Any]]
    matched: dict[str, Any]
    wall: float


def run(
    out: Path,
    *,
    quick: bool = False,
    kind: str = "native-fmi2",
    workers: int | None = None,
    scheduler: str | None = None,
    cache_dir: Path | None = CACHE_DEFAULT,
    echo: Callable[[str], None] = print,
) -> RobustnessStudy:
    """The batteries, the matched comparison and the report into `out` (a quadcosim folder of kind "compare")."""
    t0 = time.perf_counter()
    check_out_dir(out, "--out", "compare")
    config = R.QUICK if quick else R.Config()
    subjects = [R.builtin(m, kind) for m in CONTROLLERS]
    keys = [s.identity(config) for s in subjects]
    cache = Cache(cache_dir) if cache_dir is not None else None
    results: list[dict[str, Any] | None] = [cache.get(k) if cache else None for k in keys]
    todo = [i for i, r in enumerate(results) if r is None]
    echo(f"robustness: {len(subjects) - len(todo)} batteries from the cache, {len(todo)} to run, then the matched comparison")
    with Batches(workers=workers, scheduler=scheduler, timeout=config.timeout) as batches:
        for i, res in zip(todo, R.run_batteries([subjects[i] for i in todo], config, batches), strict=True):
            results[i] = res
            if cache is not None and res.get("complete"):
                cache.put(keys[i], res)
        matched = MT.run_matched(kind, config, batches)
        runs = batches.runs
    batteries = sorted(
        ({**r, "label": s.label, "model": m, "builtin": True} for r, s, m in zip(results, subjects, CONTROLLERS, strict=True)),
        key=rank_key,
    )
    for place, r in enumerate(batteries, 1):
        r["rank"] = place
    wall = time.perf_counter() - t0
    _write(
        out,
        batteries,
        matched,
        {"battery": "quick" if quick else "full", "config": config.key(), "fmus": kind, "runs": runs, "wall_s": wall},
    )
    return RobustnessStudy(out, batteries, matched, wall)


def conclusions(batteries: list[dict[str, Any]], matched: dict[str, Any]) -> list[str]:
    """Which orderings of the ideal loop (nominal steady RMSE at the defaults) hold at matched robustness (worst draw
    at the tuned gains): one sentence per pair of the paper's method and each comparator."""
    nominal = {r["model"]: (r.get("nominal") or {}).get("steady_rmse_deg") for r in batteries}
    tuned = {m: _worst(c) for m, c in matched["controllers"].items()}
    paper = PAPER_METHOD.model_name
    out = []
    for m, kind in CONTROLLERS.items():
        if m == paper or nominal.get(m) is None or nominal.get(paper) is None:
            continue
        ideal = "better" if nominal[m] < nominal[paper] else "worse"
        if tuned.get(m) is None or tuned.get(paper) is None:
            holds = "cannot be judged at matched robustness (no eligible gain for " + (
                kind.label if tuned.get(m) is None else PAPER_METHOD.label
            )
            holds += ")"
        else:
            matched_word = "better" if tuned[m] < tuned[paper] else "worse"
            verdict = "holds" if matched_word == ideal else "does not hold"
            holds = (
                f"{verdict} at matched robustness ({fmt(tuned[m])} against {fmt(tuned[paper])} deg worst draw at the tuned gains)"
            )
        out.append(
            f"{kind.label} tracks {ideal} than the paper's method on the ideal loop ({fmt(nominal[m])} against "
            f"{fmt(nominal[paper])} deg nominal steady RMSE at the defaults): this {holds}."
        )
    return out


def _worst(c: dict[str, Any]) -> float | None:
    if c.get("best") is None:
        return None
    return (c["points"][str(c["best"])].get("monte_carlo") or {}).get("worst_rmse_deg")


def _write(out: Path, batteries: list[dict[str, Any]], matched: dict[str, Any], info: dict[str, Any]) -> None:
    """robustness.json, figures/, report.md and report.html into `out` (compare.write_set)."""
    from .compare_report import definitions, figure_lines, figures, probes_section, summary_rows
    from .format import table
    from .matched_report import pareto_figure, section

    def build(previews: dict[str, bytes]) -> tuple[dict[str, Any], str]:
        figs = figures(out / "figures", batteries, previews)
        figs |= pareto_figure(out / "figures", matched, previews)
        cfg = info["config"]
        parts = ["# Robustness of the five controllers", "## Summary"]
        parts.append(
            f"The {info['battery']} battery ({fmt(cfg['stop'])} s runs, {cfg['draws']} Monte Carlo draws) at the defaults, and "
            "each controller's free gain tuned under one constraint (matched robustness)."
        )
        parts.append("\n".join(f"- {c}" for c in conclusions(batteries, matched)))
        parts.append("## At the defaults")
        parts.append(f"Ranking: {RULE}.")
        header = ["rank", "controller", "nominal steady RMSE [deg]", "worst draw [deg]", "draws tracked"]
        header += ["delay margin [samples]", "inertia scale", "torque limit", "status"]
        parts.append(table(header, summary_rows(batteries)))
        parts.append("## At matched robustness")
        parts.extend(section(matched))
        parts.extend(figure_lines(figs))
        parts.append("## How each figure is found")
        parts.append(definitions(cfg))
        parts.append("## Probes")
        parts.append(probes_section(batteries))
        parts.append(f"FMUs: {info['fmus']}; {info['runs']} runs in {fmt(info['wall_s'])} s of wall time.")
        return {**info, "batteries": batteries, "matched": matched, "figures": figs}, "\n\n".join(parts) + "\n"

    write_set(out, "robustness.json", "Robustness of the five controllers", build)
