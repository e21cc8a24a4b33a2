"""The figures of docs/embedded.md, generated: every size, instruction count and stack figure there is a table
rendered from docs/embedded-figures.json, the record of the build's own measurements (no table is kept by hand).

    python build_fmu.py --target T                 # each target: the test firmware's sizes, the libraries' stack.json
    python -m quadcosim.perf.bounds                # the instruction counts and memory of every step (long: hours)
    python -m quadcosim.fmus.embedded cortex-m4f --float32   # the float32 build against the double loop
    python -m quadcosim.fmus.embedded.figures --record       # those outputs into docs/embedded-figures.json, then:
    python -m quadcosim.fmus.embedded.figures      # the tables of docs/embedded.md from the record (--check: compare)
    python -m quadcosim.fmus.embedded.figures --record sizes stack   # only these sections; the others kept as they are

The record says, per section (`sections`), the commit it was last measured at, the controllers it holds and the
commit that measured each (`commits`); a table of a section that lacks a controller names it as not measured, and one
whose controllers were measured at different commits says which at which. The emulated runs may measure only some
controllers (`python -m quadcosim.perf.bounds --controller MODEL`, `python -m quadcosim.fmus.embedded cortex-m4f
--float32 MODEL ...`): recording them replaces those controllers' figures and keeps the others' with their commit.
A table stands between `<!-- figures: NAME -->` and `<!-- /figures -->`; tests/test_docs_figures.py checks that every
one is the record's rendering and that the record holds every controller and target in every section, each
controller's figures with the commit that measured them.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

from fmu_src.control.controllers import CONTROLLERS

from ..catalog import PROJECT
from .build import TARGET_DIR, _sizes
from .flight import api_name
from .targets import TARGETS, target

RECORD = PROJECT / "docs" / "embedded-figures.json"
PAGE = PROJECT / "docs" / "embedded.md"
DEVIATIONS = PROJECT / "native" / "deviations.toml"
REGION = re.compile(r"(<!-- figures: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /figures -->)", re.S)
SHORT = {"cortex-m7": "M7", "cortex-m4f": "M4F", "aarch64-linux": "aarch64"}


def _version(cmd: str) -> str:
    try:
        return subprocess.run([cmd, "--version"], capture_output=True, text=True, timeout=60).stdout.splitlines()[0]
    except (OSError, IndexError, subprocess.SubprocessError):
        return "?"


def _read(path: Path, what: str) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SystemExit(
            f"figures: {path} ({what}) cannot be read: {exc}; run its command first (this module's docstring)"
        ) from None


def library_sizes(name: str) -> dict[str, dict[str, int]]:
    """{key: {controller, library}}: flash of a bare-metal library image (every entry point kept), from its map."""
    tgt, out = target(name), {}
    for real, prefix in (("double", TARGET_DIR / name), ("float32", TARGET_DIR / name / "float32")):
        for kind in CONTROLLERS.values():
            elf = prefix / "image" / f"{api_name(kind)}.elf"
            size = subprocess.run([tgt.size_tool, str(elf)], capture_output=True, text=True, check=True).stdout
            # (the map names an archive's members "libqc_<key>.a(qc_usde.o)": the archive is the controller's part)
            z = _sizes(elf.with_suffix(".map").read_text(), size, {f"lib{api_name(kind)}.a"}, set())
            out.setdefault(real, {})[kind.key] = {"controller": z.controller_flash, "library": z.library_flash}
    return out


SECTIONS = ("tools", "sizes", "stack", "library_sizes", "bounds", "float32")


def _builds(record: dict) -> None:
    """The sections of `python build_fmu.py --target` of every target: tools, sizes, stack, library sizes."""
    record.update(tools={}, sizes={}, stack={}, library_sizes={})
    for name, tgt in TARGETS.items():
        record["tools"][name] = {"compiler": _version(tgt.cc), "emulator": _version(tgt.emulator[0])}
        record["sizes"][name] = _read(TARGET_DIR / name / "sizes.json", "python build_fmu.py --target")
        record["stack"][name] = {
            real: _read(prefix / "stack.json", "python build_fmu.py --target")
            for real, prefix in (("double", TARGET_DIR / name), ("float32", TARGET_DIR / name / "float32"))
        }
        if tgt.bare_metal:
            record["library_sizes"][name] = library_sizes(name)


def _runs(record: dict, sections: set[str], old: dict, head: str) -> dict[str, tuple[list[str], str]]:
    """The sections of the emulated runs among `sections` (the instruction bounds, the float32 runs on the
    Cortex-M4F), each merged into its section of `old` (the controllers measured replace theirs, the others are kept);
    returns the controllers measured per section and the commit measured (bounds.json's, else `head`)."""
    measured = {}
    if "bounds" in sections:
        bounds = _read(TARGET_DIR / "bounds.json", "python -m quadcosim.perf.bounds")
        before = old.get("bounds") or {"source": bounds["source"], "targets": {}}
        models = bounds.get("controllers") or list(CONTROLLERS)
        if before["source"] != bounds["source"] and set(models) != set(CONTROLLERS):
            raise SystemExit(
                f"figures: bounds.json measured other runs ({bounds['source']}) than the record's ({before['source']}); "
                "measure every controller (python -m quadcosim.perf.bounds without --controller) or the record's runs"
            )
        targets = {t: {real: dict(per) for real, per in v.items()} for t, v in before["targets"].items()}
        for t, per_real in bounds["targets"].items():
            for real, per_model in per_real.items():
                targets.setdefault(t, {}).setdefault(real, {}).update(per_model)
        record["bounds"] = {"source": bounds["source"], "targets": targets}
        measured["bounds"] = (models, bounds.get("commit") or head)
    if "float32" in sections:
        runs = _read(TARGET_DIR / "cortex-m4f" / "float32.json", "python -m quadcosim.fmus.embedded cortex-m4f --float32")
        record["float32"], measured["float32"] = {**old.get("float32", {}), **runs}, (list(runs), head)
    return measured


def covered(record: dict, section: str) -> list[str]:
    """The controllers (model names, in the registry's order) that `section` of `record` holds on every target and
    real type (sizes and bounds by model, stack and library sizes by key)."""
    if section == "tools":
        return list(CONTROLLERS)
    data = record[section]
    if section == "float32":
        tables = [data]
    elif section == "sizes":
        tables = list(data.values())
    else:
        per_target = data["targets"] if section == "bounds" else data
        tables = [t for per_real in per_target.values() for t in per_real.values()]
    return [m for m, k in CONTROLLERS.items() if all(m in t or k.key in t for t in tables)]


def collect(sections: list[str] | None = None, old: dict | None = None) -> dict:
    """The record: the measurements of every target from build/target/ (see the module's docstring); with `sections`,
    only those measured again, the others taken from `old` (the record as it is)."""
    sections = list(SECTIONS) if not sections else sections
    old = old or {}
    fresh: dict = {}
    if {"tools", "sizes", "stack", "library_sizes"} & set(sections):
        _builds(fresh)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=PROJECT).stdout.strip()
    measured = {k: (list(CONTROLLERS), commit) for k in sections} | _runs(fresh, set(sections), old, commit)
    record = dict(old)
    record.update({k: fresh[k] for k in sections})
    before = record.get("sections") or {k: {"commit": record.get("commit", "?")} for k in SECTIONS}
    record["sections"] = {}
    for k in SECTIONS:
        commits = before[k].get("commits") or dict.fromkeys(before[k].get("controllers", ()), before[k]["commit"])
        models, when = measured.get(k, ((), before[k]["commit"]))
        commits |= dict.fromkeys(models, when)
        held = covered(record, k)
        record["sections"][k] = {
            "commit": when,
            "controllers": held,
            "commits": {m: commits[m] for m in held},
        }
    record.pop("commit", None)
    record["controllers"] = [{"model": m, "key": k.key} for m, k in CONTROLLERS.items()]
    return record


# -- the tables ---------------------------------------------------------------------------------------------------


def _controllers(r: dict, section: str | None = None) -> list[tuple[str, str]]:
    """(model, key) of every controller the record lists (of those its `section` holds), in the registry's order when
    it was recorded."""
    held = r["sections"][section]["controllers"] if section else None
    return [(c["model"], c["key"]) for c in r["controllers"] if held is None or c["model"] in held]


def _missing(r: dict, section: str) -> str:
    """The line under a table of `section` naming the controllers it does not hold yet (none: nothing)."""
    left = [m for m, _ in _controllers(r) if m not in r["sections"][section]["controllers"]]
    when = r["sections"][section]["commit"][:7]
    return _commits(r, section) + (
        f"\nNot measured yet (the record's {section}, of commit {when}): {', '.join(left)}.\n" if left else ""
    )


def _commits(r: dict, section: str) -> str:
    """The line under a table of `section` whose controllers were measured at different commits: which at which."""
    commits = r["sections"][section].get("commits", {})
    by: dict[str, list[str]] = {}
    for m, _ in _controllers(r, section):  # the registry's order (the record's keys are sorted)
        by.setdefault(commits[m], []).append(m)
    if len(by) < 2:
        return ""
    return (
        f"\nMeasured (the record's {section}) " + "; ".join(f"at commit {c[:7]}: {', '.join(ms)}" for c, ms in by.items()) + ".\n"
    )


def n(x: float) -> str:
    """An integer with a space between thousands (10 472), as the project's docs write them."""
    return f"{round(x):,}".replace(",", " ")


def _table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return "\n".join([*lines, *("| " + " | ".join(r) + " |" for r in rows)]) + "\n"


def sizes(r: dict) -> str:
    """The test firmware's images (the controller through its generated API): flash of the cores and of the C library."""
    rows = []
    for m, _ in _controllers(r):
        s = {t: r["sizes"][t] for t in TARGETS}
        msg = s["cortex-m7"][f"{m}-messages"]
        rows.append([
            m, n(s["cortex-m7"][m]["controller_flash"]), n(s["cortex-m7"][m]["library_flash"]),
            f"{n(msg['controller_flash'])} + {n(msg['library_flash'])}", n(s["cortex-m4f"][m]["controller_flash"]),
            n(s["cortex-m4f"][m]["library_flash"]), n(s["aarch64-linux"][m]["controller_flash"]),
        ])  # fmt: skip
    head = ["controller", "M7 controller", "M7 library", "M7 with messages (controller + library)", "M4F controller"]
    return _table([*head, "M4F library", "aarch64 controller"], rows)


def library(r: dict) -> str:
    """The delivered library linked with every entry point of its flight API: flash, controller + C library."""
    heads, rows = ["controller"], []
    pairs = [(t, real) for real in ("double", "float32") for t in TARGETS if t in r["library_sizes"]]
    heads += [f"{SHORT[t]}{' float32' if real == 'float32' else ''}" for t, real in pairs]
    for _, key in _controllers(r):
        cells = [r["library_sizes"][t][real][key] for t, real in pairs]
        rows.append([f"`libqc_{key}.a`", *(f"{n(c['controller'])} + {n(c['library'])}" for c in cells)])
    return _table(heads, rows)


def ram(r: dict) -> str:
    """sizeof the flight instance and of its parameters, and the deepest stack painted during the runs."""
    b = r["bounds"]["targets"]
    rows = []
    for m, key in _controllers(r, "bounds"):
        inst = " / ".join(n(b[t]["double"][m]["instance_bytes"]) for t in TARGETS)
        par = " / ".join(n(b[t]["double"][m]["params_bytes"]) for t in TARGETS)
        painted = " / ".join(n(b[t]["double"][m]["stack_painted_bytes"]) for t in TARGETS if TARGETS[t].bare_metal)
        f32 = " / ".join(n(b[t]["float32"][m]["instance_bytes"]) for t in TARGETS)
        rows.append([f"`qc_{key}`", inst, par, f32, painted])
    head = ["instance", "sizeof, M7 / M4F / aarch64", "parameters", "float32 instance", "deepest stack painted, M7 / M4F"]
    return _table(head, rows) + _missing(r, "bounds")


def stack(r: dict) -> str:
    """The worst-case stack of each entry point (stack.json of every library), bytes."""
    entries = ("step", "init", "reset", "configure", "validate", "param_set")
    rows = []
    for _, key in _controllers(r):
        for t in TARGETS:
            d, f = r["stack"][t]["double"][key], r["stack"][t]["float32"][key]
            rows.append([key, SHORT[t], *(n(d[e]["bytes"]) for e in entries), n(f["step"]["bytes"])])
    return _table(["controller", "target", *entries, "float32 step"], rows)


def chains(r: dict) -> str:
    """The call chain that needs the step's bound, per target (the same for every controller: the portable math)."""
    out = []
    for t in TARGETS:
        paths = {" -> ".join(r["stack"][t]["double"][key]["step"]["path"][2:]) for _, key in _controllers(r)}
        out.append(f"- {SHORT[t]}: the step's law then " + "; or ".join(f"`{p}`" for p in sorted(paths)))
    return "\n".join(out) + "\n"


def instructions(r: dict) -> str:
    """The largest, first and mean instruction count of the flight API's step over the runs (perf/bounds.py)."""
    b = r["bounds"]["targets"]
    rows = []
    for m, _ in _controllers(r, "bounds"):
        for t in TARGETS:
            d, f = b[t]["double"][m], b[t]["float32"][m]
            rows.append([
                m, SHORT[t], n(d["max"]), d["max_at"], n(d["first_step"]), n(d["mean"]),
                n(f["max"]), n(f["first_step"]), n(f["mean"]),
            ])  # fmt: skip
    head = ["controller", "target", "largest", "at", "first step", "mean", "float32 largest", "float32 first", "float32 mean"]
    return _table(head, rows) + _missing(r, "bounds")


def aim(r: dict) -> str:
    """The budget of the paper's controller on the Cortex-M7 without messages: 16 KB of flash, 2 KB of RAM."""
    m, key = "AdaptiveUSDEController", dict(_controllers(r))["AdaptiveUSDEController"]
    lib = r["library_sizes"]["cortex-m7"]["double"][key]
    flash = lib["controller"] + lib["library"]
    inst = r["bounds"]["targets"]["cortex-m7"]["double"][m]["instance_bytes"]
    st = r["stack"]["cortex-m7"]["double"][key]["step"]["bytes"]
    met = flash <= 16 * 1024 and inst + st <= 2048
    return (
        f"The aim, adaptive-USDE on the M7 without messages in at most 16 KB of flash and 2 KB of RAM, "
        f"{'is met' if met else 'is not met'}: the library with every entry point takes {n(flash)} B of flash "
        f"({n(lib['controller'])} + {n(lib['library'])}) and {n(inst + st)} B of RAM ({n(inst)} B instance + "
        f"{n(st)} B worst-case stack of the step).\n"
    )


def doubles(r: dict) -> str:
    """Bit for bit on every target: the steps compared, and every step that differs, where, by how much."""
    b = r["bounds"]["targets"]
    rows = []
    for t, tgt in TARGETS.items():
        per = {m: b[t]["double"][m] for m, _ in _controllers(r, "bounds")}
        steps = sum(a["bit_identical_steps"] + a["differing_steps"] for a in per.values())
        odd = [
            f"{a['differing_steps']} of {m} (the first in {a['first_difference']}; at most {a['largest_difference']:.1e})"
            for m, a in per.items()
            if a["differing_steps"]
        ]
        verdict = f"of {n(steps)} steps ({len(per)} controllers), " + (
            "all but " + "; ".join(odd) + " equal bit for bit" if odd else "every one equal bit for bit"
        )
        rows.append([tgt.title, r["tools"][t]["emulator"], verdict])
    head = ["target", "emulator", "the outputs of the flight API's step against the host's closed loop"]
    return _table(head, rows) + _missing(r, "bounds")


def claim(r: dict) -> str:
    """The paper's cost claim (the USDE cheaper than the ESO and the RBF network) on the mean counts."""
    b, out = r["bounds"]["targets"], []
    for t in TARGETS:
        u, e, f = (b[t]["double"][m]["mean"] for m in ("USDEController", "ESOController", "RBFNNController"))
        verdict = "holds" if u < e and u < f else "holds against the RBF network only" if u < f else "does not hold"
        out.append(f"on the {SHORT[t]} it {verdict} ({n(u)} vs {n(e)} and {n(f)} instructions)")
    return "The paper's cost claim, on the mean counts of the double step: " + "; ".join(out) + ".\n"


def flying(r: dict) -> str:
    """The mean counts of the double step of the laws that are not backstepping (the controllers that fly, whose laws
    are their own) beside the paper's method, per target."""
    b = r["bounds"]["targets"]
    held = [m for m, _ in _controllers(r, "bounds")]
    own = [m for m in held if CONTROLLERS[m].law is not CONTROLLERS["AdaptiveUSDEController"].law]
    if not own:
        return _missing(r, "bounds")
    out = []
    for t in TARGETS:
        paper = b[t]["double"]["AdaptiveUSDEController"]["mean"]
        cells = [f"{m} {n(b[t]['double'][m]['mean'])} ({b[t]['double'][m]['mean'] / paper:.2f}x)" for m in own]
        out.append(f"on the {SHORT[t]} the paper's method {n(paper)}, " + ", ".join(cells))
    head = "The controllers that fly beside the paper's method, mean instructions of the double step (and their ratio to "
    return head + "the paper's method's): " + "; ".join(out) + ".\n" + _missing(r, "bounds")


def float32(r: dict) -> str:
    """The float32 build on the Cortex-M4F against the double loop (python -m quadcosim.fmus.embedded --float32)."""
    rows = []
    lib = r["library_sizes"]["cortex-m4f"]["float32"]
    for m, key in _controllers(r, "float32"):
        e = r["float32"][m]
        p = e["paper"]
        rel = [p["float32"][k] / p["double"][k] - 1.0 for k in ("rmse_2_40_deg", "rmse_42_80_deg")]
        draws = [d["float32"]["rmse_2_10_deg"] / d["double"]["rmse_2_10_deg"] - 1.0 for d in e["draws"]]
        rows.append([
            m, n(p["instructions_per_step"]["mean"]), f"{n(lib[key]['controller'])} + {n(lib[key]['library'])}",
            ", ".join(f"{x:+.1e}" for x in rel), ", ".join(f"{x:+.1e}" for x in draws),
            f"{p['max_abs_tau_difference_Nm']:.1e} N.m",
        ])  # fmt: skip
    head = ["controller", "instructions per step (mean, core step)", "library flash, float32"]
    head += ["RMSE 2-40 s, 42-80 s: relative change", "draws, RMSE 2-10 s", "largest torque difference"]
    return _table(head, rows) + _missing(r, "float32")


def analysis(_: dict) -> str:
    """The static-analysis record (native/deviations.toml): findings by rule."""
    data = tomllib.loads(DEVIATIONS.read_text(encoding="utf-8"))["rules"]
    rows = []
    for rule, e in data.items():
        places = e.get("places", [])
        rows.append([f"`{rule}`", e["category"], e["headline"], n(len(places)), n(sum(p["count"] for p in places))])
    total = sum(int(row[4].replace(" ", "")) for row in rows)
    return _table(["rule", "category", "what it asks", "places", "findings"], rows) + f"\n{n(total)} findings in all.\n"


RENDER = {
    "sizes": sizes, "library": library, "ram": ram, "stack": stack, "chains": chains, "instructions": instructions,
    "aim": aim, "doubles": doubles, "claim": claim, "flying": flying, "float32": float32, "analysis": analysis,
}  # fmt: skip


def render(page: str, record: dict) -> str:
    """`page` with every figures region replaced by its rendering of `record` (an unknown region name: SystemExit)."""

    def one(m: re.Match) -> str:
        if m["name"] not in RENDER:
            raise SystemExit(f"figures: {PAGE.name} has a region {m['name']!r}; known: {', '.join(RENDER)}")
        return m.group(1) + RENDER[m["name"]](record) + m.group(4)

    return REGION.sub(one, page)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m quadcosim.fmus.embedded.figures", description=__doc__)
    ap.add_argument(
        "--record",
        nargs="*",
        choices=SECTIONS,
        metavar="SECTION",
        help=f"collect build/target/'s measurements into the record first (only these of {', '.join(SECTIONS)}; default all)",
    )
    ap.add_argument("--check", action="store_true", help="only compare docs/embedded.md with the record (exit 1 if not)")
    args = ap.parse_args(argv)
    if args.record is not None:
        old = json.loads(RECORD.read_text(encoding="utf-8")) if args.record and RECORD.is_file() else None
        RECORD.write_text(json.dumps(collect(args.record, old), indent=1, sort_keys=True) + "\n", encoding="utf-8")
    record = _read(RECORD, "python -m quadcosim.fmus.embedded.figures --record")
    page = PAGE.read_text(encoding="utf-8")
    new = render(page, record)
    if args.check:
        if new != page:
            print(f"figures: {PAGE.relative_to(PROJECT)} is not the rendering of {RECORD.name}: run "
                  "python -m quadcosim.fmus.embedded.figures", file=sys.stderr)  # fmt: skip
            return 1
        return 0
    PAGE.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
