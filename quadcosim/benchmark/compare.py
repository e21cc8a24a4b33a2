"""`quadcosim compare`: a controller FMU of one's own through the robustness battery beside the five built-in
controllers, ranked, with a report like `reproduce`'s (compare.json, report.md, report.html, figures/).

The order of work: the FMU's interface is checked first (benchmark.interface: one message listing what is missing,
exit status 2); the output folder is checked (cosim.results.check_out_dir: never a file of the user's deleted);
the built-in controllers' batteries come from the cache when their FMUs, the loop's FMUs and the battery's
configuration have not changed (keyed by their sha256, robustness.Subject.identity); the others run together,
in lockstep, on Dask (robustness.run_batteries). A user FMU that crashes or stalls ends its own runs only: its
nominal run is recorded as failed (the child process's exit, or the timeout) and the others' results are kept.

Ranking (RULE): first the controllers that meet the constraint (every Monte Carlo draw completes and tracks, delay
margin at least MIN_DELAY_MS), then the others; within each group by the worst steady RMSE over the draws, then by
the nominal steady RMSE. Every controller runs at its defaults: this is a comparison at equal settings, not at
matched robustness (docs/benchmark.md).
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmu_src.control.controllers import CONTROLLERS

from ..cosim.results import (
    atomic_write_bytes,
    atomic_write_json,
    check_out_dir,
    folder_manifest,
    open_marked_folder,
    update_folder_manifest,
    write_folder_manifest,
)
from ..errors import UsageError, did_you_mean
from ..sweeps.batch import Batches, require_dask
from . import robustness as R
from .interface import Interface, check_interface

MIN_DELAY_MS = 2.0
RULE = (
    f"controllers that meet the constraint (every Monte Carlo draw completes and tracks, delay margin >= {MIN_DELAY_MS:g} ms) "
    "come first, then the others; within each group, by the worst steady RMSE over the draws, then by the nominal "
    "steady RMSE (every controller at its defaults)"
)
CACHE_DEFAULT = Path("results") / "battery_cache"


@dataclass
class Comparison:
    """What `compare` produced: the ranked results, where they are, how many batteries came from the cache."""

    out: Path
    results: list[dict[str, Any]]
    cached: int
    runs: int
    wall: float


class Cache:
    """Batteries by key, one JSON file each, in a folder quadcosim marks as its own (kind "cache")."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def get(self, key: str) -> dict[str, Any] | None:
        p = self.folder / f"{key}.json"
        man = folder_manifest(self.folder)
        if man is None or man.get("quadcosim") != "cache" or not p.is_file():
            return None
        try:
            return json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None

    def put(self, key: str, result: dict[str, Any]) -> None:
        check_out_dir(self.folder, "--cache", "cache")
        self.folder.mkdir(parents=True, exist_ok=True)
        man = folder_manifest(self.folder) or write_folder_manifest(self.folder, "cache", files=[])
        atomic_write_json(self.folder / f"{key}.json", result)
        update_folder_manifest(self.folder, files=sorted({*man.get("files", []), f"{key}.json"}))


@contextlib.contextmanager
def compare_folder(out: Path) -> Iterator[None]:
    """`out` checked (cosim.results.check_out_dir), created, marked as a folder of kind "compare" and locked for the
    whole block: a second `compare` or `robustness` into the same folder is refused (FolderBusy, naming this process)
    before its first run, not after its battery."""
    lock = open_marked_folder(out, "compare", folders=["figures"], files=[])
    try:
        yield
    finally:
        lock.release()


def rank_key(res: dict[str, Any]) -> tuple[int, float, float]:
    """The ranking's sort key (RULE)."""
    mc = res.get("monte_carlo") or {}
    worst = mc.get("worst_rmse_deg")
    nominal = (res.get("nominal") or {}).get("steady_rmse_deg")
    return (0 if meets(res) else 1, worst if worst is not None else math.inf, nominal if nominal is not None else math.inf)


def meets(res: dict[str, Any]) -> bool:
    """The constraint of RULE."""
    return not missed(res)


def missed(res: dict[str, Any]) -> list[str]:
    """What of the constraint of RULE a result misses, in words (empty: it meets it)."""
    if not res.get("complete"):
        return ["its nominal run did not complete and track"]
    mc = res.get("monte_carlo") or {}
    dm = res.get("delay_margin") or {}
    out = []
    if mc.get("tracked") != mc.get("draws"):
        out.append(f"{(mc.get('draws') or 0) - (mc.get('tracked') or 0)} of {mc.get('draws')} Monte Carlo draws do not track")
    if (dm.get("ms") or 0.0) < MIN_DELAY_MS:
        out.append(f"its delay margin, {dm.get('ms') or 0.0:g} ms, is below {MIN_DELAY_MS:g} ms")
    return out


def user_subject(fmu: Path, iface: Interface, kind: str) -> R.Subject:
    """The compared controller in the battery's loop of FMUs of `kind`, wired through its variable map (if any)."""
    return R.Subject(f"{iface.model} (compared)", Path(fmu).resolve(), **R.loop_fmus(kind), mapping=dict(iface.mapping))


def compare(
    fmu: Path,
    out: Path,
    *,
    quick: bool = False,
    kind: str = "native-fmi2",
    workers: int | None = None,
    scheduler: str | None = None,
    cache_dir: Path | None = CACHE_DEFAULT,
    timeout: float | None = None,
    against: list[str] | None = None,
    echo: Callable[[str], None] = print,
    progress: bool | None = None,
    mapping: dict[str, str] | None = None,
    loop: str = "ideal",
) -> Comparison:
    """Check, run (or reuse) and report; the folder `out` holds compare.json, report.md, report.html and figures/.
    `against`: the built-in controllers (model names) to compare with (default: all of the registry). Everything is
    checked before the first run (the FMU, the folders, Dask when the runs need it), and the folder is locked from
    then on (compare_folder). `progress`: the rounds' progress (sweeps.batch.RoundProgress; None: a live line on a
    terminal, a line per round otherwise; False: none). `mapping`: the FMU's own names of the interface's variables
    (interface.check_interface)."""
    t0 = time.perf_counter()
    iface = check_interface(Path(fmu), mapping)
    check_out_dir(out, "--out", "compare")
    if cache_dir is not None:
        check_out_dir(cache_dir, "--cache", "cache")
    config = battery_config(quick, timeout, loop)
    models = builtin_models(against)
    subjects = [user_subject(fmu, iface, kind), *(R.builtin(m, kind) for m in models)]
    builtin = [False] + [True] * len(models)
    keys = [s.identity(config) for s in subjects]
    cache = Cache(cache_dir) if cache_dir is not None else None
    results: list[dict[str, Any] | None] = [cache.get(k) if (cache and b) else None for k, b in zip(keys, builtin, strict=True)]
    todo = [i for i, r in enumerate(results) if r is None]
    cached = len(subjects) - len(todo)
    if todo and workers != 0:
        require_dask("quadcosim compare")
    with compare_folder(out):
        echo(
            f"compare: {iface.model} (FMI {iface.fmi_version}) against {len(models)} built-in controllers, "
            f"{'quick' if quick else 'full'} battery on the {loop} loop; {cached} batteries from the cache, {len(todo)} to run"
        )
        runs = 0
        if todo:
            with Batches(workers=workers, scheduler=scheduler, timeout=config.timeout, progress=progress, label="compare") as b:
                fresh = R.run_batteries([subjects[i] for i in todo], config, b)
                runs = b.runs
            for i, res in zip(todo, fresh, strict=True):
                results[i] = res
                if cache is not None and builtin[i] and res.get("complete") and R.reproducible(res):
                    cache.put(keys[i], res)
        ranked = _ranked(subjects, keys, builtin, results)
        wall = time.perf_counter() - t0
        write_report(out, ranked, iface, config, quick, kind, cached, runs, wall)
    return Comparison(out, ranked, cached, runs, wall)


def battery_config(quick: bool, timeout: float | None, loop: str = "ideal") -> R.Config:
    """The battery's configuration: the quick or the full one on `loop`, with the run timeout given (if any)."""
    config = R.QUICK if quick else R.Config()
    config = config if timeout is None else R.Config(**{**config.__dict__, "timeout": timeout})
    return R.Config(**{**config.__dict__, "loop": loop})


def builtin_models(against: list[str] | None) -> list[str]:
    """The built-in controllers to compare with (default: every one of the registry); UsageError for an unknown one,
    with the nearest name."""
    models = list(CONTROLLERS) if against is None else against
    unknown = [m for m in models if m not in CONTROLLERS]
    if unknown:
        raise UsageError(
            f"--against {', '.join(unknown)}: not a built-in controller; known: {', '.join(CONTROLLERS)}"
            f"{did_you_mean(unknown[0], CONTROLLERS)}"
        )
    return models


def _ranked(
    subjects: list[R.Subject], keys: list[str], builtin: list[bool], results: list[dict[str, Any] | None]
) -> list[dict[str, Any]]:
    """Every result with its label, whether it is a built-in, its keys, in the ranking's order (RULE) with its rank."""
    done: list[dict[str, Any]] = []
    for s, k, b, res in zip(subjects, keys, builtin, results, strict=True):
        assert res is not None
        done.append({**res, "label": s.label, "builtin": b, "identity": k, "sha256": R.sha256_file(s.controller)})
        done[-1]["constraint_missed"] = missed(done[-1])
    ranked = sorted(done, key=rank_key)
    for place, res in enumerate(ranked, 1):
        res["rank"] = place
    return ranked


def write_report(
    out: Path,
    ranked: list[dict[str, Any]],
    iface: Interface,
    config: R.Config,
    quick: bool,
    kind: str,
    cached: int,
    runs: int,
    wall: float,
) -> None:
    """compare.json, figures/, report.md and report.html into `out`, a quadcosim folder of kind "compare"."""
    from .compare_report import figures, markdown

    info = {
        "compared": iface.model,
        "fmi_version": iface.fmi_version,
        "unchecked_units": list(iface.unchecked_units),
        "mapping": dict(iface.mapping),
        "battery": "quick" if quick else "full",
        "loop": config.loop,
        "config": config.key(),
        "fmus": kind,
        "rule": RULE,
        "cached": cached,
        "runs": runs,
        "wall_s": wall,
    }

    def build(previews: dict[str, bytes]) -> tuple[dict[str, Any], str]:
        figs = figures(out / "figures", ranked, previews)
        return {**info, "results": ranked, "figures": figs}, markdown(ranked, info, figs)

    write_set(out, "compare.json", "Controller comparison", build)


def write_set(
    out: Path, json_name: str, title: str, build: Callable[[dict[str, bytes]], tuple[dict[str, Any], str]]
) -> dict[str, bytes]:
    """In the folder `out` the caller holds (compare_folder): `build(previews)` draws the figures into out/figures and
    returns (the numbers, the Markdown); then `json_name`, report.md and report.html are written, each atomically, and
    listed in the manifest of `out`. Returns the figures' screen previews (PNG bytes by file)."""
    from ..report.html import to_html

    previews: dict[str, bytes] = {}
    data, md = build(previews)
    atomic_write_json(out / json_name, data)
    atomic_write_bytes(out / "report.md", md.encode("utf-8"))
    atomic_write_bytes(out / "report.html", to_html(md, out, title=title, previews=previews).encode("utf-8"))
    update_folder_manifest(out, files=[json_name, "report.md", "report.html"])
    return previews
