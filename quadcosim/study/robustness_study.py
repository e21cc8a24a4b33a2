"""`quadcosim robustness`: the study's robustness section on its own: the battery of the five built-in controllers at
their defaults (cached as for `compare`), the comparison at matched robustness (benchmark.matched), and a report that
says which conclusions of the ideal loop hold at matched robustness (robustness.json, report.md, report.html,
figures/)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmu_src.control.controllers import CONTROLLERS, PAPER_METHOD

from ..benchmark import loops as L
from ..benchmark import matched as MT
from ..benchmark import rates as RT
from ..benchmark import robustness as R
from ..benchmark import tuning as T
from ..benchmark.compare import CACHE_DEFAULT, RULE, Cache, battery_config, compare_folder, missed, rank_key, write_set
from ..cosim.results import check_out_dir
from ..report.format import fmt
from ..sweeps.batch import Batches, Spent, require_dask


@dataclass
class RobustnessStudy:
    out: Path
    batteries: list[dict[str, Any]]
    matched: dict[str, Any]
    wall: float
    info: dict[str, Any]  # battery, config, fmus, runs, run_s, engine_s, wall_s, cached, matched_cached
    figures: dict[str, dict]  # {key: {file, caption}}, files relative to `out`
    previews: dict[str, bytes]  # the figures' screen previews by file
    tuned: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)  # constraint -> {Model: record}
    constraint: str = "flight"  # the one robustness.json's matched.<Model> holds
    rates: dict[str, Any] = dataclasses.field(default_factory=dict)  # benchmark.rates.summary, with --controller-rates
    other: dict[str, Any] | None = None  # with loop "both": the realistic loop's {batteries, matched}


def subjects(kind: str, fmu_dir: Path | None = None) -> list[R.Subject]:
    """The five built-in controllers at their defaults, each in its loop (UsageError naming a missing FMU)."""
    return [R.builtin(m, kind, fmu_dir) for m in CONTROLLERS]


def run(
    out: Path,
    *,
    quick: bool = False,
    kind: str = "native-fmi2",
    fmu_dir: Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    cache_dir: Path | None = CACHE_DEFAULT,
    echo: Callable[[str], None] = print,
    constraint: str | None = None,
    flight: T.Constraint | None = None,
    timeout: float | None = None,
    progress: bool | None = None,
    command: str = "robustness",
    loop: str = L.IDEAL,
    rates: tuple[float, ...] = (),
) -> RobustnessStudy:
    """The batteries, the matched comparison and the report into a locked "compare" folder `out`, on the ideal loop,
    the realistic loop (benchmark/loops.py) or "both"; FMUs of `kind` or all from `fmu_dir`; cached batteries reused.
    `constraint` ("flight", "delay-samples"; None: the grid alone): every controller also tuned continuously under
    both on the ideal loop, the named one in matched.<Model>; `flight`: its bounds; `timeout` of one run; `progress`
    lines labelled `command`; `rates`: the controller's rates in Hz (at_rates, on the first loop of `loop`)."""
    t0 = time.perf_counter()
    _check_folders(out, cache_dir)
    names = [L.IDEAL, L.REALISTIC] if loop == "both" else [loop]
    configs = {n: battery_config(quick, timeout, n) for n in names}
    subs = subjects(kind, fmu_dir)
    cache = Cache(cache_dir) if cache_dir is not None else None

    def batches() -> Batches:
        if workers != 0:
            require_dask(f"quadcosim {command}", " or --workers 0 (in this process, one run after the other)")
        return Batches(workers, scheduler, configs[names[0]].timeout, progress=progress, label=command)

    constraint = _constraint_on(names, constraint, echo)
    with compare_folder(out):
        got = {n: _batteries_and_grid(subs, configs[n], kind, fmu_dir, cache, batches, echo) for n in names}
        runs = sum((g[4] for g in got.values()), Spent())
        tuned, constraints = {}, _constraints(constraint, flight)
        if constraints is not None:
            tuned = tunings(subs, configs[L.IDEAL], kind, fmu_dir, cache, batches, echo, constraints)
            runs += tuned.pop("runs")
        batteries, matched = ranked_batteries(got[names[0]][0], subs), got[names[0]][1]
        args = (subs, configs[names[0]], kind, fmu_dir, cache, batches, echo)
        by_rates, more = at_rates(rates, (batteries, matched, tuned), args, constraints)
        info = {
            "battery": "quick" if quick else "full",
            "loop": loop,
            "config": configs[names[0]].key(),
            "fmus": str(fmu_dir) if fmu_dir is not None else kind,
            **_counts(runs + more, t0, got),
            "constraint": constraint,
        }
        other = _other(got, subs) if loop == "both" else None
        figs, previews = _write(out, batteries, matched, info, tuned, other, by_rates)
    return RobustnessStudy(
        out, batteries, matched, info["wall_s"], info, figs, previews, tuned, constraint or "grid", by_rates, other
    )


def _constraint_on(names: list[str], constraint: str | None, echo: Callable[[str], None]) -> str | None:
    """The constraint of the continuous tuning, said to apply to the ideal loop alone (None: the realistic loop alone,
    at the grid only)."""
    if constraint is None or L.REALISTIC not in names:
        return constraint
    echo(f"robustness: {GRID_ONLY}")
    return constraint if L.IDEAL in names else None


def _other(got: dict[str, tuple], subs: list[R.Subject]) -> dict[str, Any]:
    """The realistic loop's batteries (ranked) and matched comparison, beside the ideal loop's (loop "both")."""
    real = got[L.REALISTIC]
    return {"batteries": ranked_batteries(real[0], subs), "matched": real[1]}


def _check_folders(out: Path, cache_dir: Path | None) -> None:
    """UsageError unless `out` can be a "compare" folder and `cache_dir` (if any) a cache folder."""
    check_out_dir(out, "--out", "compare")
    if cache_dir is not None:
        check_out_dir(cache_dir, "--cache", "cache")


def _constraints(constraint: str | None, flight: T.Constraint | None) -> dict[str, T.Constraint] | None:
    """The constraints every controller is tuned under (None: the grid alone), the flight one with `flight`'s bounds."""
    return {**T.CONSTRAINTS, **({"flight": flight} if flight is not None else {})} if constraint else None


def _counts(spent: Spent, t0: float, got: dict[str, tuple]) -> dict[str, Any]:
    """The runs made, their wall times summed (in the workers, `run_s`) and their co-simulation loops' own
    (`engine_s`), the command's wall time since `t0` (`wall_s`) and what came from the cache (_from_cache)."""
    return {
        "runs": spent.runs,
        "run_s": spent.run_s,
        "engine_s": spent.engine_s,
        "wall_s": time.perf_counter() - t0,
        **_from_cache(got),
    }


def _from_cache(got: dict[str, tuple]) -> dict[str, Any]:
    """How many batteries of every loop came from the cache, and whether every matched comparison did."""
    return {"cached": sum(g[2] for g in got.values()), "matched_cached": all(g[3] for g in got.values())}


GRID_ONLY = (
    "the realistic loop is compared at the grid only: continuous tuning and the frequency-domain margins excite the ideal "
    "loop's ActuatorModel, which the realistic loop has not"
)


def _batteries_and_grid(
    subs: list[R.Subject],
    config: R.Config,
    kind: str,
    fmu_dir: Path | None,
    cache: Cache | None,
    batches_of: Callable[[], Batches],
    echo: Callable[[str], None],
) -> tuple[list[dict[str, Any]], dict[str, Any], int, bool, Spent]:
    """The batteries and the grid's matched comparison, from the cache or run in `batches_of()` (only when something
    is to run): (batteries, matched, how many batteries came from the cache, whether the matched comparison did, what
    the runs made cost)."""
    keys = [s.identity(config) for s in subs]
    matched_key = MT.identity(subs, config)
    results: list[dict[str, Any] | None] = [cache.get(k) if cache else None for k in keys]
    matched = cache.get(matched_key) if cache else None
    matched_cached = matched is not None
    todo = [i for i, r in enumerate(results) if r is None]
    pending = batches_of() if todo or matched is None else None  # a missing Dask is named before anything is said
    echo(
        f"robustness ({config.loop} loop): {len(subs) - len(todo)} of {len(subs)} batteries from the cache, {len(todo)} to "
        f"run; the matched comparison {'from the cache' if matched_cached else 'to run'}"
    )
    runs = Spent()
    if pending is not None:
        with pending as batches:
            parts: dict[str, Any] = {str(i): R.battery(subs[i], config) for i in todo}
            if matched is None:  # in lockstep with the batteries: their rounds and the grid's are one (fewer, fuller)
                parts["matched"] = MT.matched(kind, config, fmu_dir)
            got = R.drive(R.lockstep(parts), batches)
            for i in todo:
                results[i] = got[str(i)]
                if cache is not None and results[i].get("complete") and R.reproducible(results[i]):
                    cache.put(keys[i], results[i])
            if matched is None:
                matched = got["matched"]
                if cache is not None and R.reproducible(matched):
                    cache.put(matched_key, matched)
            runs = Spent.of(batches)
    return results, matched, len(subs) - len(todo), matched_cached, runs  # type: ignore[return-value]


def at_rates(
    rates: tuple[float, ...], base: tuple, args: tuple, constraints: dict[str, T.Constraint] | None
) -> tuple[dict[str, Any], Spent]:
    """The battery, the grid and the tunings again with the controller at each rate in Hz (benchmark.rates), their
    rankings side by side (benchmark.rates.summary: the report's and robustness.json's `rates`; {} without rates).
    The plant's rate takes `base` (its batteries, grid comparison and tunings), every other rate its own batteries,
    grid and (with `constraints`) tunings, cached as those are; `args`: (subjects, config, kind, fmu_dir, cache,
    batches_of, echo). Returns them and what the runs made cost."""
    if not rates:
        return {}, Spent()
    subs, config, kind, fmu_dir, cache, batches_of, echo = args
    by_rate, gains, runs = {}, {}, Spent()
    for hz in rates:
        cfg = RT.at_rate(config, hz)
        if cfg == config:
            by_rate[hz], gains[hz] = RT.rankings_at(*base), RT.tuned_gains(*base[1:])
            continue
        echo(f"robustness: the controller at {hz:g} Hz")
        results, matched, _, _, n = _batteries_and_grid(subs, cfg, kind, fmu_dir, cache, batches_of, echo)
        tuned = tunings(subs, cfg, kind, fmu_dir, cache, batches_of, echo, constraints) if constraints else {}
        runs += n + (tuned.pop("runs") if tuned else Spent())
        by_rate[hz] = RT.rankings_at(ranked_batteries(results, subs), matched, tuned)
        gains[hz] = RT.tuned_gains(matched, tuned)
    return RT.summary(by_rate, gains), runs


def ranked_batteries(results: list[dict[str, Any] | None], subs: list[R.Subject]) -> list[dict[str, Any]]:
    """The batteries labelled, with the constraints each missed (compare.missed), and ranked (compare.rank_key)."""
    batteries = sorted(
        (
            {**r, "label": s.label, "model": m, "builtin": True, "constraint_missed": missed(r)}
            for r, s, m in zip(results, subs, CONTROLLERS, strict=True)
        ),
        key=rank_key,
    )
    for place, r in enumerate(batteries, 1):
        r["rank"] = place
    return batteries


def tunings(
    subs: list[R.Subject],
    config: R.Config,
    kind: str,
    fmu_dir: Path | None,
    cache: Cache | None,
    batches_of: Callable[[], Batches],
    echo: Callable[[str], None],
    constraints: dict[str, T.Constraint],
) -> dict[str, Any]:
    """Both constraints' continuous tunings, each controller's from the cache when its FMUs and the definitions are
    unchanged (and into it as soon as it is done, so that a stopped run resumes), and what their runs cost ("runs", a
    Spent); `batches_of()` is entered only when a tuning is to run."""
    out: dict[str, Any] = {"runs": Spent()}
    todo = []
    for name in ("delay-samples", "flight"):
        out[name] = {}
        for model in CONTROLLERS:
            key = tuning_identity(subs, config, constraints[name], model)
            got = cache.get(key) if cache else None
            echo(f"robustness: {model} tuned under {name} {'from the cache' if got else 'now'}")
            if got is None:
                todo.append((name, model, key))
            out[name][model] = got
    if not todo:
        return out
    with batches_of() as batches:
        budget = None
        for name, model, key in todo:
            if budget is None and name == "delay-samples":
                budget = T.reference_budget(kind, config, batches, fmu_dir)
            budget_here = budget if name == "delay-samples" else None  # the flight constraint takes no chatter budget
            got = T.run_tuning(kind, config, constraints[name], batches, fmu_dir, [model], budget_here)[model]
            if cache is not None and R.reproducible(got):
                cache.put(key, got)
            out[name][model] = got
        out["runs"] = Spent.of(batches)
    return out


def tuning_identity(subs: list[R.Subject], config: R.Config, constraint: T.Constraint, model: str) -> str:
    """The cache key of one controller's tuning under one constraint: the loops' battery keys (the budget's reference
    is one of them) and every definition of benchmark.tuning."""
    h = hashlib.sha256()
    for s in subs:
        h.update(s.identity(config).encode())
    gains = {m: [dataclasses.astuple(g) for g in gs] for m, gs in T.TUNED_GAINS.items()}
    what = [T.VERSION, T.BUDGET, T.TOLERANCE, dataclasses.asdict(constraint), gains, model]
    h.update(json.dumps(what, sort_keys=True, default=str).encode())
    return f"tuning-{constraint.name}-{model}-" + h.hexdigest()[:24]


TIE = 0.01  # two steady errors within 1 % of each other are a tie (USDE at k = 2/omega0 and the ESO differ by less)


def relation(a: float, b: float) -> str:
    """How a steady error `a` compares with `b` (lower is better): "better than", "worse than" or "as well as"."""
    if abs(a - b) <= TIE * min(a, b):
        return "as well as"
    return "better than" if a < b else "worse than"


def errors(batteries: list[dict[str, Any]], matched: dict[str, Any]) -> tuple[dict[str, float], dict[str, float]]:
    """Per controller, the ideal loop's figure (nominal steady RMSE at the defaults) and the matched one (worst draw at
    the tuned gain), for the controllers that have it."""
    nominal = {r["model"]: (r.get("nominal") or {}).get("steady_rmse_deg") for r in batteries}
    tuned = {m: _worst(c) for m, c in matched["controllers"].items()}
    return {m: v for m, v in nominal.items() if v is not None}, {m: v for m, v in tuned.items() if v is not None}


def against_paper(batteries: list[dict[str, Any]], matched: dict[str, Any]) -> list[tuple[str, str, str | None]]:
    """Each comparator against the paper's method: (model, its relation on the ideal loop, its relation at matched
    robustness, None when either has no eligible gain), in the registry's order."""
    nominal, tuned = errors(batteries, matched)
    paper = PAPER_METHOD.model_name
    out = []
    for m in CONTROLLERS:
        if m == paper or m not in nominal or paper not in nominal:
            continue
        now = relation(tuned[m], tuned[paper]) if m in tuned and paper in tuned else None
        out.append((m, relation(nominal[m], nominal[paper]), now))
    return out


def conclusions(batteries: list[dict[str, Any]], matched: dict[str, Any], loop: str = L.IDEAL) -> list[str]:
    """Which orderings at the defaults (nominal steady RMSE on the batteries' `loop`) hold at matched robustness (worst
    draw at the tuned gains): one sentence per comparator against the paper's method (against_paper), then the two
    rankings and every pairwise ordering that changes (ranking_change)."""
    nominal, tuned = errors(batteries, matched)
    paper = PAPER_METHOD.model_name
    out = []
    for m, ideal, now in against_paper(batteries, matched):
        kind = CONTROLLERS[m]
        if now is None:
            holds = "cannot be judged at matched robustness (no eligible gain for " + (
                kind.label if m not in tuned else PAPER_METHOD.label
            )
            holds += ")"
        else:
            verdict = (
                "holds at matched robustness"
                if now == ideal
                else f"does not hold at matched robustness, where it tracks {now} it"
            )
            holds = f"{verdict} ({fmt(tuned[m])} against {fmt(tuned[paper])} deg worst draw at the tuned gains)"
        out.append(
            f"{kind.label} tracks {ideal} the paper's method on the {loop} loop ({fmt(nominal[m])} against "
            f"{fmt(nominal[paper])} deg nominal steady RMSE at the defaults): this {holds}."
        )
    change = ranking_change(batteries, matched, loop)
    if change is not None:
        out.append(change["sentence"])
    return out


def ranking_change(batteries: list[dict[str, Any]], matched: dict[str, Any], loop: str = L.IDEAL) -> dict[str, Any] | None:
    """The ranking at the defaults on the batteries' `loop` beside the ranking at matched robustness (ties within TIE
    joined by "="), over the controllers that have both figures: {pairs, held, changed: [(a, b, relation at the
    defaults, matched relation)], sentence}; None with fewer than two such controllers."""
    nominal, tuned = errors(batteries, matched)
    both = [m for m in CONTROLLERS if m in nominal and m in tuned]
    if len(both) < 2:
        return None
    pairs, changed = pairwise(both, nominal, tuned)

    held = pairs - len(changed)
    sentence = (
        f"Ranking on the {loop} loop (nominal steady RMSE at the defaults): {_ranked(both, nominal)}; at matched "
        f"robustness (worst draw at the tuned gains): {_ranked(both, tuned)}. {held} of {pairs} pairwise orderings hold"
    )
    if changed:
        sentence += "; these change: " + "; ".join(
            f"{CONTROLLERS[a].label} tracked {x} {CONTROLLERS[b].label}, now {y} it" for a, b, x, y in changed
        )
    sentence += f" (a tie: within {fmt(100 * TIE)} %)."
    return {"pairs": pairs, "held": held, "changed": changed, "sentence": sentence}


def pairwise(both: list[str], before_vals: dict[str, float], after_vals: dict[str, float]) -> tuple[int, list[tuple]]:
    """Every pair of `both` by two figures (lower is better, ties within TIE): the number of pairs and those whose
    relation changes, as (a, b, relation before, after) stated from the side of the one ahead before (or ahead after)."""
    changed, pairs = [], 0
    for i, a in enumerate(both):
        for b in both[i + 1 :]:
            pairs += 1
            before, after = relation(before_vals[a], before_vals[b]), relation(after_vals[a], after_vals[b])
            if before != after:
                if before == "worse than" or (before == "as well as" and after == "worse than"):
                    a, b = b, a
                    before, after = relation(before_vals[a], before_vals[b]), relation(after_vals[a], after_vals[b])
                changed.append((a, b, before, after))
    return pairs, changed


def loop_change(ideal: dict[str, float], realistic: dict[str, float], what: str) -> dict[str, Any] | None:
    """The ranking on the ideal loop beside the ranking on the realistic loop by the same figure (`what` names it; lower
    is better, ties within TIE), over the controllers that have both: {pairs, held, changed, sentence} or None."""
    both = [m for m in CONTROLLERS if ideal.get(m) is not None and realistic.get(m) is not None]
    if len(both) < 2:
        return None
    pairs, changed = pairwise(both, ideal, realistic)
    held = pairs - len(changed)
    sentence = (
        f"By {what}: on the ideal loop {_ranked(both, ideal)}; on the realistic loop {_ranked(both, realistic)}. {held} of "
        f"{pairs} pairwise orderings hold"
    )
    if changed:
        sentence += "; these change: " + "; ".join(
            f"{CONTROLLERS[a].label} tracked {x} {CONTROLLERS[b].label}, on the realistic loop {y} it" for a, b, x, y in changed
        )
    return {"pairs": pairs, "held": held, "changed": changed, "sentence": sentence + f" (a tie: within {fmt(100 * TIE)} %)."}


def _ranked(both: list[str], values: dict[str, float]) -> str:
    order = sorted(both, key=lambda m: values[m])
    text = CONTROLLERS[order[0]].label
    for prev, m in zip(order, order[1:], strict=False):
        text += (" = " if relation(values[m], values[prev]) == "as well as" else ", ") + CONTROLLERS[m].label
    return text


def loops_section(ideal: tuple[list, dict], realistic: tuple[list, dict]) -> list[str]:
    """The two loops side by side: the rankings at the defaults (nominal steady RMSE) and at matched robustness (worst
    draw at the tuned gains), every ordering that changes, and which of the study's verdicts survive."""
    (bi, mi), (br, mr) = ideal, realistic
    ni, ti = errors(bi, mi)
    nr, tr = errors(br, mr)
    lines = []
    for what, a, b in (("nominal steady RMSE at the defaults", ni, nr), ("the worst draw at matched robustness", ti, tr)):
        change = loop_change(a, b, what)
        if change is not None:
            lines.append(f"- {change['sentence']}")
    lines += [f"- {v}" for v in verdicts(ni, ti, nr, tr)]
    return lines


def verdicts(ni: dict[str, float], ti: dict[str, float], nr: dict[str, float], tr: dict[str, float]) -> list[str]:
    """The study's two verdicts on both loops: the USDE alone against the paper's method at the defaults, and which
    controller is first at matched robustness."""
    paper, usde = PAPER_METHOD.model_name, "USDEController"
    out = []
    if all(m in d for d in (ni, nr) for m in (paper, usde)):
        before, after = relation(ni[usde], ni[paper]), relation(nr[usde], nr[paper])
        out.append(
            f"Verdict 'the USDE alone tracks better than the paper's method' (defaults): on the ideal loop it tracks {before} "
            f"it, on the realistic loop {after} it ({fmt(nr[usde])} against {fmt(nr[paper])} deg): "
            + ("it survives." if before == after else "it does not survive.")
        )
    if ti and tr:
        first_i, first_r = min(ti, key=lambda m: ti[m]), min(tr, key=lambda m: tr[m])
        out.append(
            f"Verdict 'first at matched robustness': on the ideal loop {CONTROLLERS[first_i].label}, on the realistic loop "
            f"{CONTROLLERS[first_r].label}: " + ("it survives." if first_i == first_r else "it does not survive.")
        )
    return out


def _worst(c: dict[str, Any]) -> float | None:
    if c.get("best") is None:
        return None
    return (c["points"][str(c["best"])].get("monte_carlo") or {}).get("worst_rmse_deg")


def body(
    batteries: list[dict[str, Any]],
    matched: dict[str, Any],
    info: dict[str, Any],
    figs: dict[str, dict],
    level: int = 2,
    probes: str = "below",
) -> list[str]:
    """The Markdown of the robustness results below a summary, headings at `level`: the five at their defaults (ranking,
    noise, transient), at matched robustness, the figures and how each figure is found; the report of `quadcosim
    robustness` and the robustness section of `reproduce`'s report."""
    from ..benchmark.compare_report import SUMMARY_HEADER, definitions, figure_lines, noise_table, summary_rows, transient_table
    from ..benchmark.matched_report import section
    from ..report.format import table

    h = "#" * level
    return [
        f"{h} At the defaults",
        f"Ranking: {RULE}.",
        table(SUMMARY_HEADER, summary_rows(batteries)),
        f"{h}# Noise sensitivity",
        noise_table(batteries),
        f"{h}# Transient",
        transient_table(batteries),
        f"{h} At matched robustness",
        *section(matched),
        *figure_lines(figs, level, "Figures" if level == 2 else "Robustness figures"),
        f"{h} How each figure is found",
        definitions(info["config"], probes),
    ]


def lead(info: dict[str, Any]) -> str:
    """What was run, in one sentence."""
    cfg = info["config"]
    return (
        f"The {info['battery']} robustness battery ({fmt(cfg['stop'])} s runs of the paper scenario, {cfg['draws']} Monte "
        f"Carlo draws, {_loop_words(info)}) on each controller at its defaults, and each controller's free gain tuned "
        "under one constraint (matched robustness)."
    )


def _loop_words(info: dict[str, Any]) -> str:
    """The loop of a battery, in words."""
    if info.get("loop") == L.REALISTIC:
        return "on the realistic loop: rotors and motors, mixer, IMU and attitude estimator"
    return "on the ideal loop: a sensor and an actuator model"


def _write(
    out: Path,
    batteries: list[dict[str, Any]],
    matched: dict[str, Any],
    info: dict[str, Any],
    tuned: dict | None = None,
    other: dict | None = None,
    rates: dict[str, Any] | None = None,
) -> tuple[dict[str, dict], dict[str, bytes]]:
    """robustness.json, figures/, report.md and report.html into `out` (compare.write_set); the figures and their
    previews."""
    from ..benchmark import tuning_report as TR
    from ..benchmark.compare_report import figures, probes_section
    from ..benchmark.matched_report import pareto_figure

    figs: dict[str, dict] = {}

    def build(previews: dict[str, bytes]) -> tuple[dict[str, Any], str]:
        figs.update(figures(out / "figures", batteries, previews))
        figs.update(pareto_figure(out / "figures", matched, previews))
        if tuned:
            figs.update(TR.pareto_figure(out / "figures", tuned["flight"], T.constraint_of(tuned["flight"]), previews))
        parts = ["# Robustness of the controllers", "## Summary", lead(info)]
        parts.append("\n".join(f"- {c}" for c in conclusions(batteries, matched, info.get("loop", L.IDEAL))))
        if tuned:
            parts += ["## Three rankings", *TR.rankings_section(matched, tuned)]
        if rates:
            parts += ["## The controller's sampling rate", *RT.section(rates)]
        parts.extend(body(batteries, matched, info, figs))
        if tuned:
            for name in ("flight", "delay-samples"):
                c = T.constraint_of(tuned[name])
                parts += [f"## Continuous tuning under `{name}`", *TR.tuned_section(tuned[name], c)]
            parts += ["## Noise over the seeds", *TR.noise_section(batteries)]
        elif info.get("loop") == L.REALISTIC:
            parts += ["## Noise over the seeds (the ImuModel's seed)", *TR.noise_section(batteries)]
        if batteries and "delay_margins" in batteries[0]:
            parts += ["## Delay margins on both sides, and the transient", *TR.battery_section(batteries)]
        if other is not None:
            parts += realistic_parts((batteries, matched), other)
        parts.append("## Probes")
        parts.append(probes_section(batteries))
        parts.append(
            f"FMUs: {info['fmus']}; {info['cached']} batteries"
            + (" and the matched comparison" if info["matched_cached"] else "")
            + f" from the cache; {info['runs']} runs in {fmt(info['wall_s'])} s of wall time."
        )
        numbers: dict[str, Any] = {**info, "batteries": batteries, "matched": matched, "figures": figs}
        if rates:
            numbers["rates"] = rates
        if tuned:
            chosen = info.get("constraint") or "flight"
            numbers |= {"grid": matched, "matched": tuned[chosen], "tuning": tuned, "rankings": TR.rankings(matched, tuned)}
        if other is not None:
            numbers["realistic"] = {"batteries": other["batteries"], "matched": other["matched"]}
        return numbers, "\n\n".join(parts) + "\n"

    previews = write_set(out, "robustness.json", "Robustness of the controllers", build)
    return figs, previews


def realistic_parts(ideal: tuple[list, dict], other: dict[str, Any]) -> list[str]:
    """The report's sections of loop "both": the two loops side by side, then the realistic loop's batteries at the
    defaults, its noise over the IMU's seeds and its delay margins (the sensor side not applicable)."""
    from ..benchmark import tuning_report as TR
    from ..benchmark.compare_report import SUMMARY_HEADER, summary_rows
    from ..report.format import table

    real = other["batteries"]
    return [
        "## The two loops side by side",
        "\n".join(loops_section(ideal, (real, other["matched"]))),
        f"The realistic loop is compared at the grid only ({GRID_ONLY.split(': ', 1)[1]}).",
        "### The realistic loop at the defaults",
        table(SUMMARY_HEADER, summary_rows(real)),
        "### The realistic loop's noise over the seeds (the ImuModel's seed)",
        *TR.noise_section(real),
        "### The realistic loop's delay margins, and the transient",
        *TR.battery_section(real),
    ]
